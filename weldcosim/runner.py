"""Run a scenario: build what is missing, co-simulate, summarize, write files."""
from __future__ import annotations

import fcntl
import json
import logging
import os
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Sequence, TextIO

import pandas as pd
from tqdm import tqdm

from .assembly import assemble
from .checkpoint import CHECKPOINT_FILE, Checkpointer
from .events import Events
from .interrupts import StopOnSignal
from .master import Execution, ExecutionState, LogFunction, Master, RunResult
from .observers import Manipulator, Observer, interval_steps
from .plots import FIGURE_FILES, make_figures
from .results import ReportContext, column_units, summarize
from .safeio import UnsafePathError, open_nofollow, output_dir, refuse_symlink, write_json
from .scenario import ScenarioError
from .verdict import judge
from .writers import CSVWriter

if TYPE_CHECKING:
    from .scenario import Scenario
    from .system import System
    from .writers import CSVWriter

__all__ = ["run_scenario", "run_system", "ScenarioResult", "ProgressBar", "record_interval", "SUMMARY_COLUMNS",
           "DEFAULT_RECORD_INTERVAL", "OutputDir", "RUN_FILES", "LOCK_FILE", "check_scale", "MAX_SCALE",
           "REFERENCE_STEP", "PROGRESS_EVERY_S"]

logger = logging.getLogger(__name__)

DEFAULT_RECORD_INTERVAL = 0.01     # s
"""Recording interval [s] when the scenario sets none (see :func:`record_interval`)."""
SUMMARY_COLUMNS = ("plant.x_E", "plant.y_E", "plant.x_P", "plant.y_P", "plant.phi_P", "plant.theta_1", "plant.theta_2", "plant.theta_3",
                   "plant.det_J", "sensor.x_R", "sensor.y_R", "sensor.s_R",
                   "platform_controller.omega_rW", "platform_controller.omega_lW")
"""Outputs the summary needs: always recorded, whatever the scenario's ``run.outputs``."""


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
    write_errors : list of str
        Files that could not be written, each with why (the run's data is still in ``run.data``).
    """
    run: RunResult
    summary: dict
    out_dir: Path | None = None
    write_errors: list = field(default_factory=list)

    @property
    def passed(self) -> bool | None:
        """The verdict as the scenario expects it (None without a verdict).

        Returns
        -------
        bool or None
            True when the run met its tolerances, or failed them where the
            scenario says it demonstrates a failure.
        """
        v = self.summary.get("verdict")
        return None if v is None or v.get("as_expected") is None else bool(v["as_expected"])

    @property
    def exit_status(self) -> int:
        """The command line's status for a completed run: 3 when out of tolerance, else 0.

        Returns
        -------
        int
            3 when the verdict failed where the scenario expects it to pass (an unfinished seam
            included); 0 otherwise: a pass, a run deliberately stopped before the seam end (not
            judged), a scenario that demonstrates a failure and fails, and an unexpected pass
            (printed as such, no defective weld).
        """
        v = self.summary.get("verdict")
        return 3 if v is not None and v.get("judged", True) and not v["passed"] and v["expected"] == "pass" else 0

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


MAX_SCALE = 10.0
"""A run of more than this many times the macro steps at :data:`REFERENCE_STEP` needs ``force``."""
REFERENCE_STEP = 0.001             # s: the paper's H, the finest step the scenarios need
"""The step [s] a run's scale is measured against (:func:`check_scale`)."""
MAX_RECORD_GIB = 1.0               # GiB of recorded rows in memory without ``force``
PROGRESS_EVERY_S = 10.0            # s: at least one progress line this often when stderr is not a terminal
"""Without a terminal, :class:`ProgressBar` logs a line at least this often [s]."""


def check_scale(scenario: Scenario, force: bool = False) -> None:
    """Refuse a run far beyond the scenario's scale (a units typo in the step) unless forced.

    Parameters
    ----------
    scenario : Scenario
        Its step, stop time and recording interval.
    force : bool
        Run anyway.

    Raises
    ------
    ScenarioError
        When the run would take more than :data:`MAX_SCALE` times the macro
        steps at H = :data:`REFERENCE_STEP`, or its recorded rows more than
        1 GiB of memory, naming the step and what to do.
    """
    if force:
        return
    n = scenario.stop / scenario.step
    ref = scenario.stop / REFERENCE_STEP
    if n > MAX_SCALE * ref:
        raise ScenarioError(
            f"{scenario.label}: run.step = {scenario.step:g} s gives {n:.3g} macro steps for {scenario.stop:g} s, "
            f"more than {MAX_SCALE:g} times the {ref:.3g} of H = {1e3 * REFERENCE_STEP:g} ms (about "
            f"{n / 15000 / 60:.0f} min at 15,000 steps/s): a units typo? Use --force to run it anyway")
    rows = n / max(1.0, record_interval(scenario) / scenario.step)
    gib = rows * 40 * 8 / 2**30
    if gib > MAX_RECORD_GIB:
        raise ScenarioError(f"{scenario.label}: recording {rows:.3g} rows would take about {gib:.1f} GiB of "
                            f"memory: raise run.output_interval, or use --force")


RUN_FILES = ("results.csv", "results.units.json", "summary.json")
"""The files a run writes besides the figures (:data:`weldcosim.plots.FIGURE_FILES`)."""
LOCK_FILE = ".weldcosim.lock"
"""Held (``flock``) by the run writing into an output directory."""


class OutputDir:
    """An output directory held by one run: locked, cleared of an earlier run's files.

    Parameters
    ----------
    path : str or Path
        The directory (created if needed).
    holder : str
        What holds it, as the refusal names it (``"run"``, ``"sweep"``).

    Raises
    ------
    ScenarioError
        When it cannot be created, is not a directory, or another run holds it (naming the
        lock file and the process holding it).
    """

    def __init__(self, path: str | Path, holder: str = "run") -> None:
        self.path = Path(path)
        self._fd: int | None = None
        output_dir(self.path)
        lock = self.path / LOCK_FILE
        try:
            self._fd = open_nofollow(lock, os.O_RDWR | os.O_CREAT, 0o644)
        except UnsafePathError as exc:
            raise ScenarioError(f"output directory {self.path}: {exc}") from None
        except OSError as exc:
            raise ScenarioError(f"output directory {self.path}: cannot create {LOCK_FILE} "
                                f"({exc.strerror or exc})") from None
        try:
            fcntl.flock(self._fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            other = os.pread(self._fd, 32, 0).decode(errors="replace").strip() or "?"
            os.close(self._fd)
            raise ScenarioError(f"output directory {self.path}: another {holder} (pid {other}) is writing there "
                                f"(it holds {lock}); wait for it or choose another --out") from None
        os.ftruncate(self._fd, 0)
        os.pwrite(self._fd, f"{os.getpid()}\n".encode(), 0)

    def clear(self) -> list[str]:
        """Remove the files an earlier run wrote here (only those; a directory in the way stays).

        Returns
        -------
        list of str
            What could not be removed, with why.
        """
        problems = []
        for name in (*RUN_FILES, *FIGURE_FILES):
            p = self.path / name
            try:
                refuse_symlink(p)     # planted where a run writes: refused, not followed
            except OSError as exc:
                raise ScenarioError(f"output directory {self.path}: {exc}") from None
            if p.is_file():
                try:
                    p.unlink()
                except OSError as exc:
                    problems.append(f"{p}: cannot remove the earlier run's file ({exc.strerror or exc})")
        return problems

    def release(self) -> None:
        """Release the lock (the lock file stays; it is empty then)."""
        if self._fd is not None:
            try:
                os.ftruncate(self._fd, 0)
            except OSError:
                pass
            os.close(self._fd)
            self._fd = None


def _write_json(path: Path, data: dict, errors: list[str]) -> None:
    try:
        write_json(path, data)
    except OSError as exc:
        msg = f"{path}: cannot write ({exc.strerror or exc})"
        if msg not in errors:
            errors.append(msg)


def run_scenario(scenario: Scenario, out_dir: str | Path | None = None, fmu_dir: str | Path | None = None,
                 figures: bool = True, observers: Sequence[Observer] = (),
                 log: LogFunction | None = None, checkpoint_every: float | None = None,
                 checkpoint: str | Path | None = None, fmi_c: bool = False, fmi: int = 2,
                 initial_state: ExecutionState | None = None) -> ScenarioResult:
    """Co-simulate ``scenario``, summarize it, judge it and (with ``out_dir``) write its files.

    The built-in FMUs it needs are built first; the run itself is :func:`run_system`'s.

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
        Attached to the run after the recorder and the writer (a progress bar, a stop on signals).
    log : callable(instance, status, category, message), optional
        Receives the FMUs' log messages.
    checkpoint_every : float, optional
        Save a checkpoint every this many seconds of simulated time [s]
        (:mod:`weldcosim.checkpoint`; to ``checkpoint``, else ``checkpoint.wcp`` in ``out_dir``).
    checkpoint : str or Path, optional
        The checkpoint file.
    fmi_c : bool
        Drive every FMU through its C interface, not the in-process fast
        path for pythonfmu FMUs (:class:`~weldcosim.master.Master`); events and
        checkpoints run either way, with the same results.
    fmi : int
        2, or 3: the built-in FMUs as FMI 3.0 FMUs (built into ``<fmu_dir>/fmi3/``,
        :func:`weldcosim.build.fmi_dir`), run through fmpy's FMI 3.0 interface.
    initial_state : ExecutionState, optional
        Continue from it (a checkpoint's: :func:`weldcosim.checkpoint.checkpoint_state`).

    Returns
    -------
    ScenarioResult
        Check ``.completed``, ``.passed`` and ``.write_errors``; ``.run.reason``
        says why a run stopped early.

    Raises
    ------
    ScenarioError
        When the output directory cannot be created or another run holds it,
        or an FMU or connection is wrong.
    MasterError
        When the master refuses the run before any FMU steps.
    BuildError
        When a built-in FMU cannot be built.
    """
    system = assemble(scenario, fmu_dir, fmi)
    return run_system(system, scenario.step, scenario.stop, out_dir, scenario=scenario, scheme=scenario.scheme,
                      figures=figures, observers=observers, log=log, checkpoint_every=checkpoint_every,
                      checkpoint=checkpoint, fmi_c=fmi_c, initial_state=initial_state)


def run_system(system: "System", step: float, stop: float, out_dir: str | Path | None = None, *,
               scenario: Scenario | None = None, scheme: str = "gauss-seidel", start: float = 0.0,
               name: str | None = None, source: str | Path | None = None, not_judged: str | None = None,
               figures: bool = True, observers: Sequence[Observer] = (), log: LogFunction | None = None,
               checkpoint_every: float | None = None, checkpoint: str | Path | None = None,
               fmi_c: bool = False, initial_state: ExecutionState | None = None) -> ScenarioResult:
    """The one run pipeline: co-simulate ``system``, summarize, judge, write the files as the run goes.

    With ``out_dir``, the directory is locked against a second run, an
    earlier run's files are removed, ``summary.json`` says
    ``"completed": false`` from the start, and ``results.csv`` is streamed in
    chunks as the run goes (:class:`~weldcosim.writers.CSVWriter`), so a
    run killed at any point leaves a readable partial file marked incomplete.
    A scenario run (:func:`run_scenario`) and an SSP archive's run (``weldcosim run
    system.ssp``) both come here, so they write the same files in the same format.

    Parameters
    ----------
    system : System
        The connected FMUs.
    step, stop : float
        Communication step H and stop time [s].
    out_dir : str or Path, optional
        Where the files go.
    scenario : Scenario, optional
        The scenario the system comes from: its seam, robot, tolerances, events and output
        settings give the summary, the verdict and the figures. Without it the summary has the
        figures the recorded columns give, and the verdict is not judged.
    scheme : str
        The coupling scheme.
    start : float
        Start time [s].
    name, source : str, optional
        The run's name and the file it comes from (default: the scenario's).
    not_judged : str, optional
        Why there is no verdict (without a scenario; ``summary.json`` → ``verdict_not_judged``).
    figures, observers, log, checkpoint_every, checkpoint, fmi_c, initial_state
        As for :func:`run_scenario` (``checkpoint_every`` needs a scenario).

    Returns
    -------
    ScenarioResult

    Raises
    ------
    ScenarioError
        When the output directory cannot be created or another run holds it.
    MasterError
        When the master refuses the run before any FMU steps.
    """
    interval = _interval(scenario, step)
    outputs = scenario.outputs if scenario is not None else None
    if outputs is not None:      # the summary needs these, whatever else is recorded
        outputs = list(dict.fromkeys(outputs + [f"{i}.{v}" for i, v in (r.split(".") for r in SUMMARY_COLUMNS)
                                                if i in system.instances and v in system.instances[i].variables]))
    events_of = scenario.events if scenario is not None else []
    master = Master(system, step, scheme=scheme, outputs=outputs, output_interval=interval, log=log, fmi_c=fmi_c)
    summary: dict = {"scenario": name or (scenario.name if scenario is not None else "system"),
                     "file": str(source if source is not None else scenario.path if scenario is not None else ""),
                     "step_s": step, "scheme": scheme, "stop_s": stop}
    errors: list[str] = []
    held = OutputDir(out_dir) if out_dir is not None else None
    writer = None
    try:
        watchers: list[Observer] = list(observers)
        manipulators: list[Manipulator] = []
        if checkpoint_every is not None:
            where = checkpoint or (held.path / CHECKPOINT_FILE if held is not None else None)
            if where is None or scenario is None:
                raise ValueError("checkpoint_every needs a scenario and a checkpoint file or an output directory")
            watchers.append(Checkpointer(where, checkpoint_every, {"data": scenario.data, "path": str(scenario.path),
                                                                   "overrides": scenario.overrides}))
        events = None
        if events_of:
            events = Events(events_of)
            manipulators.append(events)
        if held is not None:
            errors += held.clear()
            # the start marker: a run killed where no code runs any more (SIGKILL, a power cut) never gets to
            # the final summary, and this one is then what says its results.csv is partial (tests/test_stops.py)
            _write_json(held.path / "summary.json", {**summary, "completed": False, "status": "running",
                                                     "pid": os.getpid()}, errors)
            writer = CSVWriter(held.path / "results.csv", outputs, interval)
            watchers.insert(0, writer)
            for o in watchers:
                if isinstance(o, StopOnSignal):       # a run that must quit at once keeps its rows and says why
                    o.last_words = lambda why, status, t: _last_words(held.path, writer, summary, why, status, t)
        result = master.run(stop, start, observers=watchers, manipulators=manipulators,
                            initial_state=initial_state)
        if writer is not None and writer.error:
            errors.append(writer.error)
        df = result.data
        if held is not None and df is not None:       # the column names stay instance.variable
            _write_json(held.path / "results.units.json", column_units(system.instances, list(df.columns)), errors)
        context = ReportContext.from_scenario(scenario) if scenario is not None else ReportContext()
        if df is not None and len(df):
            summary.update(summarize(df, context, result.timings.loop, result.steps))
        if scenario is not None and scenario.seam_fit:
            summary["seam_fit"] = {k: v for k, v in scenario.seam_fit.items() if k != "points_xy"}
        if events is not None:
            summary["events"] = [{"event": ev.describe(), "first_step_at_s": (step * steps[0] if steps else None),
                                  "steps": len(steps)} for ev, steps in zip(events.events, events.applied.values())]
        summary["completed"] = result.completed
        if not result.completed:
            summary["stopped"] = {"status": result.status, "time_s": result.time, "instance": result.instance,
                                  "reason": result.reason}
        if df is not None and len(df) and scenario is not None and scenario.quality is not None:
            summary["verdict"] = judge(df, scenario.quality, context, result.completed)
            summary["verdict"]["tolerances"] = scenario.quality.as_dict()
            if not result.completed:
                summary["verdict"]["note"] = ("the run stopped early: an incomplete weld fails; the items cover "
                                              "only the part that ran")
        elif scenario is None:
            summary["verdict_not_judged"] = not_judged or "no scenario: the seam and the tolerances are unknown"
        summary["timings_s"] = {k: round(v, 4) for k, v in asdict(result.timings).items()}
        warnings = [f"{i}: {m}" for (i, s, _, m) in result.messages if s in ("warning", "discard", "error", "fatal")]
        if warnings:
            summary["fmu_messages"] = warnings[:50]
        if held is not None:
            out = held.path
            if figures and df is not None and len(df) > 1:
                for o in watchers:
                    if isinstance(o, StopOnSignal):   # a signal now quits at once: the finished run's summary
                        o.after_run = lambda name: _write_json(out / "summary.json", {
                            **summary, "figures_not_drawn": f"{name} while the figures were drawn",
                            **({"write_errors": list(errors)} if errors else {})}, [])
                t_fig = time.perf_counter()
                try:
                    summary["figures"] = [str(p) for p in make_figures(
                        df, out, context,
                        events=[(ev.at, ev.describe()) for ev in events_of],
                        title=f"{summary['scenario']}  (H = {1e3 * step:g} ms, {scheme})"
                        + ("" if result.completed else f"  STOPPED EARLY at {result.time:g} s"))]
                except OSError as exc:
                    errors.append(f"{out}: cannot write the figures ({exc.strerror or exc})")
                summary["timings_s"]["figures"] = round(time.perf_counter() - t_fig, 4)
            if errors:
                summary["write_errors"] = list(errors)
            _write_json(out / "summary.json", summary, errors)      # the final summary: one atomic write
    finally:
        if held is not None:
            held.release()
    return ScenarioResult(result, summary, held.path if held is not None else None, errors)


def _interval(scenario: Scenario | None, step: float) -> float:
    # the scenario's recording interval at its own step, or at another (an archive run with --step) where it
    # fits; else record_interval's default rule for this step
    if scenario is not None and scenario.step == step:
        return record_interval(scenario)
    if scenario is not None and scenario.output_interval is not None:
        try:
            interval_steps(scenario.output_interval, step)
            return scenario.output_interval
        except ValueError:
            pass
    return max(1, round(DEFAULT_RECORD_INTERVAL / step)) * step


def _last_words(out: Path, writer: "CSVWriter | None", summary: dict, reason: str, status: str,
                time_s: float) -> str:
    """A run that must end now (a hung step, a second signal): its rows and a summary saying why.

    Called from the watchdog thread while the main thread may be stuck inside an FMU.
    """
    rows = writer.flush_now() if writer is not None else 0
    errors: list[str] = []
    _write_json(out / "summary.json", {**summary, "completed": False, "status": status, "rows": rows,
                                       "stopped": {"status": status, "time_s": time_s, "instance": None,
                                                   "reason": reason}}, errors)
    kept = f"{rows} rows in {out / 'results.csv'}, summary.json: completed false"
    return kept + (f" ({'; '.join(errors)})" if errors else "")


class ProgressBar(Observer):
    """Progress of a run: a tqdm bar on a terminal, otherwise log lines (each quarter, at least every 10 s).

    An observer only: it watches the steps and changes nothing.  The log lines go to the
    ``weldcosim.runner`` logger at INFO (the command line shows them on stderr unless ``-q``).

    Parameters
    ----------
    label : str
        Printed before the bar (the scenario name).
    stream : file, optional
        Where the bar goes; default ``sys.stderr``.  No bar when it is not a terminal.
    width : int
        Characters of the bar.
    quiet : bool
        No bar and no lines (``weldcosim -q``).
    """

    def __init__(self, label: str, stream: TextIO | None = None, width: int = 30, quiet: bool = False) -> None:
        self.label, self.stream, self.width, self.quiet = label, stream or sys.stderr, width, quiet
        self.tty = self.stream.isatty() and not quiet
        self.bar: tqdm | None = None
        self.t0 = time.perf_counter()
        self.quarter = 0
        self.every = 1
        self.last = self.t0

    def started(self, execution: Execution) -> None:
        """Start the clock; the bar is updated about 200 times in the run.

        Parameters
        ----------
        execution : Execution
            The run.
        """
        self.t0 = self.last = time.perf_counter()
        self.every = self.stepped_every = max(1, min(execution.n_steps // 200, 500))
        if self.tty:
            # counted in macro steps (integers: no float sum past the total), shown as simulated seconds
            self.bar = tqdm(total=execution.n_steps, unit_scale=execution.stop_time / max(execution.n_steps, 1),
                            desc=self.label, file=self.stream, leave=True, mininterval=0.1,
                            bar_format="{desc} [{bar:%d}] {n:7.2f}/{total:.2f} s  {elapsed} elapsed, {remaining} "
                                       "left" % self.width)

    def stepped(self, execution: Execution, step: int, time_s: float) -> None:
        """Update the bar every few steps.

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
            if self.bar is not None:
                self.bar.update(min(step, execution.n_steps) - self.bar.n)
            else:
                self.show(time_s, execution.stop_time)

    def finished(self, execution: Execution, result: RunResult) -> None:
        """End the bar.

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
        if self.bar is not None:
            assert self.bar.total is not None         # created with the run's number of steps
            self.bar.update(min(round(t / stop * self.bar.total), self.bar.total) - self.bar.n)
            return
        if self.quiet:
            return
        frac = min(1.0, t / stop) if stop else 1.0
        if (frac >= (self.quarter + 1) / 4 or time.perf_counter() - self.last >= PROGRESS_EVERY_S) and frac < 1.0:
            self.quarter = int(frac * 4)
            self.last = time.perf_counter()
            logger.info(f"{self.label}: {100 * frac:3.0f}%  ({t:.2f} of {stop:.2f} s, "
                     f"{self.last - self.t0:.1f} s elapsed)")

    def close(self) -> None:
        """End the bar's line (on a terminal)."""
        if self.bar is not None:
            self.bar.close()
            self.bar = None
