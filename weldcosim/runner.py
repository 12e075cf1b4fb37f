"""Run a scenario: build what is missing, co-simulate, summarize, write files."""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Sequence, TextIO

import pandas as pd

from .build import build_all
from .contract import ROLES
from .master import Execution, LogFunction, Master, RunResult
from .observers import Observer
from .paths import default_fmu_dir
from .results import column_units, summarize

if TYPE_CHECKING:
    from .scenario import Scenario

__all__ = ["run_scenario", "ScenarioResult", "ProgressBar", "record_interval", "SUMMARY_COLUMNS",
           "DEFAULT_RECORD_INTERVAL"]

DEFAULT_RECORD_INTERVAL = 0.01     # s
"""Recording interval [s] when the scenario sets none (see :func:`record_interval`)."""
SUMMARY_COLUMNS = ("plant.x_E", "plant.y_E", "plant.x_P", "plant.y_P", "plant.phi_P", "plant.theta_1", "plant.theta_2", "plant.theta_3",
                   "plant.det_J", "sensor.x_R", "sensor.y_R", "sensor.s_R",
                   "platform_controller.omega_rW", "platform_controller.omega_lW")
"""Outputs the summary needs: always recorded, whatever the scenario's ``run.outputs``."""


def _make_dir(path):
    from .scenario import ScenarioError
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise ScenarioError(f"output directory {path}: exists and is not a directory")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ScenarioError(f"output directory {path}: cannot create it ({exc})") from None


def record_interval(scenario: Scenario) -> float:
    """The scenario's output interval, else 10 ms (or every step if the step is longer).

    Parameters
    ----------
    scenario : Scenario
        Its ``output_interval`` and ``step`` are used.

    Returns
    -------
    float
        [s], a multiple of the step.
    """
    if scenario.output_interval is not None:
        return scenario.output_interval
    every = max(1, round(DEFAULT_RECORD_INTERVAL / scenario.step))
    return every * scenario.step


@dataclass
class ScenarioResult:
    """What :func:`run_scenario` produced.

    Attributes
    ----------
    run : RunResult
        The master's result: status, data, stop reason, timings, FMU messages.
    summary : dict
        The key figures (``summary.json``).
    out_dir : Path or None
        Where the files were written.
    """
    run: RunResult
    summary: dict
    out_dir: Path | None = None

    @property
    def data(self) -> pd.DataFrame | None:
        """The recorded results (columns ``time`` and ``<instance>.<variable>``).

        Returns
        -------
        pandas.DataFrame or None
        """
        return self.run.data

    @property
    def completed(self) -> bool:
        """True if the run reached its stop time.

        Returns
        -------
        bool
        """
        return self.run.completed


def _platform_side(scenario) -> str:
    # the side the built-in platform controller keeps; a replacement's, or Case 1/2: the right (§1.1)
    side = scenario.parameters("platform_controller").get("side", "right")
    return side if side in ("right", "left") else "right"


def run_scenario(scenario: Scenario, out_dir: str | Path | None = None, fmu_dir: str | Path | None = None,
                 figures: bool = True, observers: Sequence[Observer] = (),
                 log: LogFunction | None = None, fmi_c: bool = False) -> ScenarioResult:
    """Co-simulate ``scenario``, summarize it and (with ``out_dir``) write its files.

    Parameters
    ----------
    scenario : Scenario
        The checked scenario.
    out_dir : str or Path, optional
        Where ``results.csv``, ``summary.json`` and the figures go — also
        when the run stops early (then the summary says why).
    fmu_dir : str or Path, optional
        Where the built-in FMUs are built and looked up (default:
        :func:`weldcosim.paths.default_fmu_dir`).
    figures : bool
        Draw the figures (with ``out_dir``).
    observers : sequence of Observer
        Attached to the run besides the recorder (a progress bar, a writer).
    log : callable(instance, status, category, message), optional
        Receives the FMUs' log messages.
    fmi_c : bool
        Drive every FMU through its C interface, not the in-process fast
        path for pythonfmu FMUs (:class:`~weldcosim.master.Master`).

    Returns
    -------
    ScenarioResult
        Check ``.completed``; ``.run.reason`` says why a run stopped early.

    Raises
    ------
    ScenarioError
        When the output directory cannot be created, or an FMU or connection is wrong.
    MasterError
        When the master refuses the run before any FMU steps.
    BuildError
        When a built-in FMU cannot be built.
    """
    fmu_dir = Path(fmu_dir or default_fmu_dir())
    roles = [c.shipped for c in scenario.components.values() if c.shipped]
    build_all(fmu_dir, roles=roles, log=None)
    system = scenario.system(fmu_dir)
    outputs = scenario.outputs
    if outputs is not None:      # the summary needs these, whatever else is recorded
        outputs = list(dict.fromkeys(outputs + [f"{i}.{v}" for i, v in (r.split(".") for r in SUMMARY_COLUMNS)
                                                if i in system.instances and v in system.instances[i].variables]))
    if out_dir is not None:
        _make_dir(out_dir)
    master = Master(system, scenario.step, scheme=scenario.scheme, outputs=outputs,
                    output_interval=record_interval(scenario), log=log, fmi_c=fmi_c)
    result = master.run(scenario.stop, observers=observers)
    df = result.data
    summary = {"scenario": scenario.name, "file": str(scenario.path), "step_s": scenario.step,
               "scheme": scenario.scheme, "stop_s": scenario.stop}
    if df is not None and len(df):
        plant = {**ROLES["plant"].defaults(), **scenario.parameters("plant")}
        limits = {f"theta_{i}": (plant[f"theta_{i}_min"], plant[f"theta_{i}_max"]) for i in (1, 2, 3)}
        summary.update(summarize(df, scenario.seam, scenario.robot["b"], result.timings.loop, result.steps,
                                 scenario.curvature_jump_times(), limits, _platform_side(scenario)))
    if scenario.seam_fit:
        summary["seam_fit"] = scenario.seam_fit
    summary["completed"] = result.completed
    if not result.completed:
        summary["stopped"] = {"status": result.status, "time_s": result.time, "instance": result.instance,
                              "reason": result.reason}
    summary["timings_s"] = {k: round(v, 4) for k, v in asdict(result.timings).items()}
    warnings = [f"{i}: {m}" for (i, s, _, m) in result.messages if s in ("warning", "discard", "error", "fatal")]
    if warnings:
        summary["fmu_messages"] = warnings[:50]
    if out_dir is not None:
        out = Path(out_dir)
        if df is not None:
            df.to_csv(out / "results.csv", index=False, float_format="%.10g")
            units = column_units(system.instances, list(df.columns))      # the column names stay instance.variable
            (out / "results.units.json").write_text(json.dumps(units, indent=1) + "\n")
        (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
        if figures and df is not None and len(df) > 1:
            from .plots import make_figures
            t_fig = time.perf_counter()
            summary["figures"] = [str(p) for p in make_figures(
                df, out, seam=scenario.seam, l=(scenario.robot["l_1"], scenario.robot["l_2"], scenario.robot["l_3"]),
                b=scenario.robot["b"], title=f"{scenario.name}  (H = {1e3 * scenario.step:g} ms, {scenario.scheme})"
                + ("" if result.completed else f"  STOPPED EARLY at {result.time:g} s"))]
            summary["timings_s"]["figures"] = round(time.perf_counter() - t_fig, 4)
            (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    return ScenarioResult(result, summary, Path(out_dir) if out_dir is not None else None)


class ProgressBar(Observer):
    """Progress on stderr: a one-line bar on a terminal, a line per quarter otherwise.

    Parameters
    ----------
    label : str
        Printed before the bar (the scenario name).
    stream : file, optional
        Default: ``sys.stderr``.
    width : int
        Characters of the bar.
    """

    def __init__(self, label: str, stream: TextIO | None = None, width: int = 30) -> None:
        self.label, self.stream, self.width = label, stream or sys.stderr, width
        self.tty = self.stream.isatty()
        self.t0 = time.perf_counter()
        self.quarter = 0
        self.every = 1

    def started(self, execution: Execution) -> None:
        """Start the clock; the bar is redrawn about 200 times in the run.

        Parameters
        ----------
        execution : Execution
            The run.
        """
        self.t0 = time.perf_counter()
        self.every = max(1, execution.n_steps // 200)

    def stepped(self, execution: Execution, step: int, time_s: float) -> None:
        """Redraw the bar every few steps.

        Parameters
        ----------
        execution : Execution
            The run.
        step : int
            Macro steps completed.
        time_s : float
            Simulated time reached [s].
        """
        if step % self.every == 0:
            self.show(time_s, execution.stop_time)

    def finished(self, execution: Execution, result: RunResult) -> None:
        """End the bar's line.

        Parameters
        ----------
        execution : Execution
            The run.
        result : RunResult
            Not used.
        """
        self.close()

    def show(self, t: float, stop: float) -> None:
        """Show simulated time ``t`` of ``stop``.

        Parameters
        ----------
        t : float
            Simulated time reached [s].
        stop : float
            Stop time [s].
        """
        frac = min(1.0, t / stop) if stop else 1.0
        el = time.perf_counter() - self.t0
        if self.tty:
            n = int(frac * self.width)
            eta = el / frac - el if frac > 0 else 0.0
            self.stream.write(f"\r{self.label} [{'#' * n}{'.' * (self.width - n)}] {t:7.2f}/{stop:.2f} s  "
                              f"{el:5.1f} s elapsed, {eta:5.1f} s left ")
        elif frac >= (self.quarter + 1) / 4 and frac < 1.0:
            self.quarter = int(frac * 4)
            self.stream.write(f"{self.label}: {100 * frac:3.0f}%  ({t:.2f} of {stop:.2f} s, {el:.1f} s elapsed)\n")
        self.stream.flush()

    def close(self) -> None:
        """End the bar's line (on a terminal)."""
        if self.tty and self.stream is not None:
            self.stream.write("\n")
