"""Run a scenario: build what is missing, co-simulate, summarize, write files."""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from .build import build_all
from .master import Master, SimulationError
from .paths import default_fmu_dir
from .results import summarize

DEFAULT_RECORD_INTERVAL = 0.01     # s
SUMMARY_COLUMNS = ("plant.x_E", "plant.y_E", "plant.x_P", "plant.y_P", "plant.phi_P", "plant.theta_2",
                   "plant.det_J", "sensor.x_R", "sensor.y_R", "sensor.s_R",
                   "platform_controller.omega_rW", "platform_controller.omega_lW")


def _make_dir(path):
    from .scenario import ScenarioError
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise ScenarioError(f"output directory {path}: exists and is not a directory")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ScenarioError(f"output directory {path}: cannot create it ({exc})") from None


def record_interval(scenario):
    """The scenario's output interval, else 10 ms (or every step if the step is longer)."""
    if scenario.output_interval is not None:
        return scenario.output_interval
    every = max(1, round(DEFAULT_RECORD_INTERVAL / scenario.step))
    return every * scenario.step


def run_scenario(scenario, out_dir=None, fmu_dir=None, figures=True, progress=None, log=None):
    """Co-simulate ``scenario``; returns (results DataFrame, summary dict).

    With ``out_dir``, writes ``results.csv``, ``summary.json`` and the figures
    there — also when the run stops early (then the summary says why, and
    :class:`~weldcosim.master.SimulationError` is raised after writing).
    The built-in FMUs are built (if stale) and looked up in ``fmu_dir``, by default
    :func:`weldcosim.paths.default_fmu_dir`.
    """
    fmu_dir = Path(fmu_dir or default_fmu_dir())
    roles = [r for r, c in scenario.components.items() if c.fmu is None]
    build_all(fmu_dir, roles=roles, log=None)
    system = scenario.system(fmu_dir)
    outputs = scenario.outputs
    if outputs is not None:      # the summary needs these, whatever else is recorded
        outputs = list(dict.fromkeys(outputs + [f"{i}.{v}" for i, v in (r.split(".") for r in SUMMARY_COLUMNS)
                                                if i in system.instances and v in system.instances[i].variables]))
    if out_dir is not None:
        _make_dir(out_dir)
    master = Master(system, scenario.step, scheme=scenario.scheme, outputs=outputs,
                    output_interval=record_interval(scenario), log=log)
    t0 = time.perf_counter()
    error = None
    try:
        df = master.run(scenario.stop, progress=progress)
    except SimulationError as exc:
        error, df = exc, exc.results
    wall = time.perf_counter() - t0
    steps = master.steps if error is None else int(round((error.time or 0.0) / scenario.step))
    summary = {"scenario": scenario.name, "file": str(scenario.path), "step_s": scenario.step,
               "scheme": scenario.scheme, "stop_s": scenario.stop}
    if df is not None and len(df):
        summary.update(summarize(df, scenario.seam, scenario.robot["b"], wall, steps,
                                 scenario.curvature_jump_times()))
    if scenario.seam_fit:
        summary["seam_fit"] = scenario.seam_fit
    summary["completed"] = error is None
    if error is not None:
        summary["stopped"] = {"time_s": error.time, "instance": error.instance, "reason": str(error)}
    warnings = [f"{i}: {m}" for (i, s, _, m) in master.messages if s in ("warning", "discard", "error", "fatal")]
    if warnings:
        summary["fmu_messages"] = warnings[:50]
    if out_dir is not None:
        out = Path(out_dir)
        if df is not None:
            df.to_csv(out / "results.csv", index=False, float_format="%.10g")
        (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
        if figures and df is not None and len(df) > 1:
            from .plots import make_figures
            summary["figures"] = [str(p) for p in make_figures(
                df, out, seam=scenario.seam, l=(scenario.robot["l_1"], scenario.robot["l_2"], scenario.robot["l_3"]),
                b=scenario.robot["b"], title=f"{scenario.name}  (H = {1e3 * scenario.step:g} ms, {scenario.scheme})")]
            (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    if error is not None:
        raise error
    return df, summary


class ProgressBar:
    """Progress on stderr: a one-line bar on a terminal, a line per quarter otherwise."""

    def __init__(self, label, stream=None, width=30):
        self.label, self.stream, self.width = label, stream or sys.stderr, width
        self.tty = self.stream.isatty()
        self.t0 = time.perf_counter()
        self.quarter = 0

    def __call__(self, t, stop):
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

    def close(self):
        if self.tty:
            self.stream.write("\n")
