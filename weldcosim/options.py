"""What the commands share: their option parsing, scenario loading and the way a run is reported.

Below :mod:`weldcosim.cli` (the main parser) and the command modules that register
themselves on it (export, sweep, ...), so none of them imports the command line itself.
"""
from __future__ import annotations

import argparse
import sys
import time
import tomllib
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Sequence

from . import scenario as sc
from .observers import interval_steps

if TYPE_CHECKING:
    from .runner import ScenarioResult

__all__ = ["Parser", "parse_set", "parse_fmu", "fmu_changes", "load_scenario", "out_dir_for", "RUN_OPTIONS",
           "step_timeout", "run_and_report"]

class Parser(argparse.ArgumentParser):
    """An argument parser that takes no abbreviated options (``--fmu`` is never ``--fmu-dir``).

    Its subparsers are of the same class, so every subcommand refuses abbreviations too.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs["allow_abbrev"] = False
        super().__init__(*args, **kwargs)



def parse_set(text: str) -> tuple[str, object]:
    """``KEY=VALUE`` of ``--set``: the value is read as a TOML value, else taken as a string.

    Parameters
    ----------
    text : str
        ``"run.step=0.001"``, ``"components.platform_controller.parameters.mode=singularity_avoidance"``;
        ``"KEY="`` removes the key.

    Returns
    -------
    (key, value) : tuple of (str, object)
        The dotted key and the value (a string when VALUE is not TOML; None: remove the key).

    Raises
    ------
    ScenarioError
        When there is no ``=`` or no key.
    """
    key, eq, value = text.partition("=")
    key = key.strip()
    if not eq or not key:
        raise sc.ScenarioError(f"--set {text!r}: expected KEY=VALUE, e.g. run.step=0.001 (KEY= removes the key)")
    if not value.strip():          # KEY=: remove the key (its default applies, or a replacement lacks it)
        return key, None
    try:
        return key, tomllib.loads(f"v = {value.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        return key, value.strip()
    except RecursionError:
        raise sc.ScenarioError(f"--set {text[:60]!r}...: the value nests arrays or tables too deep") from None


def parse_fmu(text: str) -> tuple[str, str]:
    """``ROLE=PATH`` of ``--fmu``: the override ``components.<role>.fmu`` (the path made absolute).

    Parameters
    ----------
    text : str
        ``"sensor=my_fmus/RollerSensor.fmu"``.

    Returns
    -------
    (key, path) : tuple of str
        ``"components.sensor.fmu"`` and the absolute path (checked by the scenario loader).

    Raises
    ------
    ScenarioError
        When there is no ``=``, no role or no path.
    """
    role, eq, path = text.partition("=")
    if not eq or not role.strip() or not path.strip():
        raise sc.ScenarioError(f"--fmu {text!r}: expected ROLE=PATH, e.g. sensor=RollerSensor.fmu")
    return f"components.{role.strip()}.fmu", str(Path(path.strip()).resolve())


def fmu_changes(texts: Sequence[str], scenario: sc.Scenario | None = None) -> dict[str, object]:
    """The overrides of ``--fmu ROLE=PATH ...``: ``components.<role>.fmu``, the shipped component removed.

    Parameters
    ----------
    texts : sequence of str
        The ``--fmu`` values.
    scenario : Scenario, optional
        Without it (a sweep, whose runs load their base later), ``components.<role>.component``
        is removed whether it is set or not.

    Returns
    -------
    dict
        Dotted keys and values for :meth:`Scenario.with_overrides`.

    Raises
    ------
    ScenarioError
        For a value that is not ``ROLE=PATH``.
    """
    changes: dict[str, object] = {}
    for key, fmu in map(parse_fmu, texts):
        comp = scenario.components.get(key.split(".")[1]) if scenario is not None else None
        if scenario is None or (comp is not None and comp.component is not None):   # a file replaces a shipped one
            changes[key.rsplit(".", 1)[0] + ".component"] = None
        changes[key] = fmu
    return changes


def out_dir_for(s: sc.Scenario) -> Path:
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
    import hashlib
    return Path.cwd() / "runs" / f"{s.name}-{hashlib.sha256(repr(changed).encode()).hexdigest()[:6]}"


# what --step, --stop and --scheme set: the same scenario, run differently (no suffix)
RUN_OPTIONS = ("run.step", "run.stop", "run.scheme", "run.output_interval")


def load_scenario(path: str, args: argparse.Namespace | None = None) -> sc.Scenario:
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
    s = sc.load(path)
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
    from .interrupts import check_step_timeout
    try:
        return check_step_timeout(getattr(args, "step_timeout", None))
    except ValueError as exc:
        raise sc.ScenarioError(str(exc)) from None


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
        The exit status (:data:`weldcosim.cli.EPILOG`).
    """
    from .interrupts import StopOnSignal
    from .results import format_summary
    from .runner import ProgressBar
    from .verdict import format_verdict
    t0 = args.started
    with StopOnSignal("stopping after this macro step; the results are kept (again to quit at once)",
                      step_timeout=step_timeout(args)) as stop:
        res = go([ProgressBar(name), stop])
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


