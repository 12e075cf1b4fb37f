"""What the commands share: help texts, scenario loading with the command line's changes, a run's report.

Imported when a command is parsed or its help shown, so its top imports only light modules; the run-time ones sit
in the functions (see :mod:`weldcosim.commands` for the cost measured).
"""
from __future__ import annotations

import argparse
import hashlib
import logging
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING, Callable

from .. import paths

if TYPE_CHECKING:
    from ..runner import ScenarioResult
    from ..scenario import Scenario

logger = logging.getLogger(__name__)

__all__ = ["fmu_help", "fmu_dir_default", "load_scenario", "out_dir_for",
           "RUN_OPTIONS", "step_timeout", "run_and_report", "quiet"]

def quiet(args: argparse.Namespace) -> bool:
    """``weldcosim -q``: no progress.

    Parameters
    ----------
    args : argparse.Namespace

    Returns
    -------
    bool
    """
    return getattr(args, "log_level", logging.INFO) > logging.INFO


def fmu_dir_default() -> str:
    """Where the built-in FMUs go unless ``--fmu-dir`` says otherwise, as the help texts say it.

    Returns
    -------
    str
        With ``%`` doubled (argparse formats help texts).
    """
    return (f"(default: ${paths.FMU_DIR_ENV} if set, else the checkout's fmus/ when running from a "
            f"source checkout, else $XDG_CACHE_HOME/weldcosim/fmus-<version>, ~/.cache if unset; "
            f"here: {paths.default_fmu_dir()})").replace("%", "%%")


def fmu_help() -> str:
    """The help text of ``--fmu-dir``.

    Returns
    -------
    str
    """
    return f"directory of the built-in FMUs: missing or stale ones are built there first {fmu_dir_default()}"


def out_dir_for(s: Scenario) -> Path:
    """runs/<name>/ under the current directory, with a suffix when --fmu or --set changed the scenario.

    Never over another scenario's results: the suffix is six hex digits of the changes.

    Parameters
    ----------
    s : Scenario

    Returns
    -------
    Path
    """
    changed = sorted((k, repr(v)) for k, v in s.overrides.items() if k not in RUN_OPTIONS)
    if not changed:
        return Path.cwd() / "runs" / s.name
    return Path.cwd() / "runs" / f"{s.name}-{hashlib.sha256(repr(changed).encode()).hexdigest()[:6]}"


# what --step, --stop and --scheme set: the same scenario, run differently (no suffix)
RUN_OPTIONS = ("run.step", "run.stop", "run.scheme", "run.output_interval")


def load_scenario(path: str, args: argparse.Namespace | None = None) -> Scenario:
    """The scenario with the command line's overrides applied (checked like the file).

    Parameters
    ----------
    path : str
        A scenario file or a shipped scenario's name.
    args : argparse.Namespace, optional
        ``--set``, ``--fmu``, ``--step``, ``--scheme``, ``--stop`` where the command has them.

    Returns
    -------
    Scenario

    Raises
    ------
    ScenarioError
        For a wrong file or override.
    """
    # the scenario package imports fmpy, pandas and numpy (0.5 s CPU): not for --help
    from ..observers import interval_steps
    from ..scenario import load
    from ..scenario.overrides import fmu_changes, parse_set
    s = load(path)
    if args is None:
        return s
    changes: dict[str, object] = dict(parse_set(t) for t in (getattr(args, "set", None) or []))
    changes.update(fmu_changes(getattr(args, "fmu", None) or [], s))
    if getattr(args, "step", None) is not None:
        changes["run.step"] = args.step
        interval = s.output_interval
        if interval is not None and "run.output_interval" not in changes:
            try:
                interval_steps(interval, args.step)
            except ValueError:      # the file's interval does not fit the new step: the default applies
                changes["run.output_interval"] = None
    if getattr(args, "scheme", None) is not None:
        changes["run.scheme"] = args.scheme
    if getattr(args, "stop", None) is not None:
        changes["run.stop"] = args.stop
    if changes:
        logger.debug(f"{s.path}: the command line changes {changes}")
    return s.with_overrides(changes) if changes else s


def step_timeout(args: argparse.Namespace) -> float | None:
    """``--step-timeout``, checked (None: no timeout).

    Parameters
    ----------
    args : argparse.Namespace
        With ``step_timeout`` (seconds; 0 turns it off).

    Returns
    -------
    float or None

    Raises
    ------
    ScenarioError
        For a negative, infinite or NaN value.
    """
    from ..interrupts import check_step_timeout  # pandas via the observers: 0.6 s CPU, not for --help
    from ..scenario import ScenarioError
    try:
        return check_step_timeout(getattr(args, "step_timeout", None))
    except ValueError as exc:
        raise ScenarioError(str(exc)) from None


def run_and_report(args: argparse.Namespace, name: str, out: Path,
                   go: "Callable[[list], ScenarioResult]") -> int:
    """Run with the progress bar and the signal watchdog, then print the summary, verdict and status.

    The one way a command line run is run and reported, whatever it runs (a scenario, an
    SSP archive).

    Parameters
    ----------
    args : argparse.Namespace
        ``started`` (the command's start), ``step_timeout``.
    name : str
        The run's name (the summary's heading).
    out : Path
        The output directory (named in the messages).
    go : callable(observers) -> ScenarioResult
        Runs it with these observers attached.

    Returns
    -------
    int
        The exit status (:data:`weldcosim.commands.EPILOG`).
    """
    from ..interrupts import StopOnSignal  # the run's modules: pandas, fmpy, numpy (0.6 s CPU)
    from ..results import format_summary
    from ..runner import ProgressBar
    from ..verdict import format_verdict
    t0 = args.started
    with StopOnSignal("stopping after this macro step; the results are kept (again to quit at once)",
                      step_timeout=step_timeout(args)) as stop:
        res = go([ProgressBar(name, quiet=quiet(args)), stop])
        total = time.perf_counter() - t0
        loop = res.run.timings.loop
        timing = (f"wall time        {total:.2f} s in all (the co-simulation loop {loop:.2f} s, "
                  f"{res.run.steps} macro steps, {res.run.steps / loop if loop > 0 else 0:.0f} steps/s)")
        for e in res.write_errors:
            print(f"error: {e}", file=sys.stderr)
        if not res.completed:
            print(f"{'stopped' if res.run.status == 'interrupted' else 'error: the run stopped early'}: "
                  f"{res.run.reason}", file=sys.stderr)
            print(f"results until then are in {out} (summary.json: completed false)", file=sys.stderr)
            print(timing, file=sys.stderr)
            return 1
        print(format_summary(name, {k: v for k, v in res.summary.items() if k != "wall_time_s"}))
        print(timing)
        if "verdict" in res.summary:
            print(format_verdict(res.summary["verdict"]))
        elif "verdict_not_judged" in res.summary:
            print(f"verdict          not judged: {res.summary['verdict_not_judged']}")
        if res.write_errors:
            print(f"some files could not be written in {out}: see above", file=sys.stderr)
            return 1
        print(f"results, summary and figures: {out}")
        return res.exit_status


