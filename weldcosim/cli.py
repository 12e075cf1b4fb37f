"""``weldcosim``: run and check scenarios of the welding mobile manipulator.

    weldcosim run [SCENARIO] [--out DIR] [--fmu-dir DIR] [--step H] [--scheme S] [--stop T] [--set KEY=VALUE ...]
    weldcosim validate SCENARIO [--fmu-dir DIR]
    weldcosim build [--out DIR] [--force]
    weldcosim export SCENARIO --format ssp|osp -o PATH      (weldcosim/export/command.py)
    weldcosim doctor [--fmu-dir DIR]                        (weldcosim/doctor.py)
    weldcosim check-fmu ROLE FMU | new-component ROLE DIR | build-component FILE.py | compare RUN_DIR ...

Where the FMUs go by default: :func:`weldcosim.paths.default_fmu_dir`.

Exit status: 0 done and within the scenario's tolerances (or stopped on purpose
before the seam end: not judged), 1 the run stopped early (a failure, Ctrl-C,
SIGTERM; results until then are written) or a file could not be written, 2 a
wrong scenario, option or FMU, 3 done but out of tolerance (the weld verdict
failed).
"""
from __future__ import annotations

import time

_IMPORTED = time.perf_counter()       # the command's wall time counts its imports too

import argparse
import math
import sys
import tomllib
from pathlib import Path
from typing import TYPE_CHECKING, Callable, Sequence

from . import __version__, paths
from . import scenario as sc
from .master import MasterError
from .observers import interval_steps
from .interrupts import DEFAULT_STEP_TIMEOUT
from .safeio import UnsafePathError
from .schemes import SCHEMES

if TYPE_CHECKING:
    from .runner import ScenarioResult

__all__ = ["main", "entry", "parse_set", "parse_fmu", "fmu_changes", "parser", "cmd_run", "cmd_validate",
           "cmd_build", "EPILOG", "Parser", "run_and_report", "step_timeout"]

EPILOG = ("Exit status: 0 done and within the scenario's [quality] tolerances (verdict PASS), or stopped on "
          "purpose before the seam end (--stop, run.stop: verdict NOT JUDGED, no pass); 1 the run stopped early "
          "(a failure, a NaN output, Ctrl-C, SIGTERM; results until then are written, marked completed: false) "
          "or a file could not be written; 2 a wrong scenario file, option or FMU; 3 done but out of tolerance "
          "(the weld verdict failed).")
"""The exit statuses, as ``--help`` prints them."""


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


def _out_dir(s: sc.Scenario) -> Path:
    """runs/<name>/, with a suffix when --fmu or --set changed the scenario (never over another's results)."""
    changed = sorted((k, repr(v)) for k, v in s.overrides.items() if k not in _RUN_OPTIONS)
    if not changed:
        return Path.cwd() / "runs" / s.name
    import hashlib
    return Path.cwd() / "runs" / f"{s.name}-{hashlib.sha256(repr(changed).encode()).hexdigest()[:6]}"


# what --step, --stop and --scheme set: the same scenario, run differently (no suffix)
_RUN_OPTIONS = ("run.step", "run.stop", "run.scheme", "run.output_interval")


def _load(path: str, args: argparse.Namespace | None = None) -> sc.Scenario:
    """The scenario with the command line's overrides applied (checked like the file)."""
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


def cmd_run(args: argparse.Namespace) -> int:
    """``weldcosim run``: co-simulate a scenario, print the summary and the verdict, write the files.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed ``run`` options.

    Returns
    -------
    int
        0 done and within tolerance (or failing where the scenario expects it); 1 the run
        stopped early (a failure, Ctrl-C, SIGTERM, a hung step) or a file could not be written;
        3 done but out of tolerance.

    Raises
    ------
    ScenarioError, MasterError
        For a wrong scenario, option or FMU (:func:`main` prints them).
    """
    from .runner import check_scale, run_scenario
    step_timeout(args)
    if args.scenario.endswith(".ssp"):
        from .export.command import run_ssp
        return run_ssp(args)
    s = _load(args.scenario, args)
    check_scale(s, args.force)
    out = Path(args.out) if args.out else _out_dir(s)
    print(f"{s.name}: {s.stop:g} s at H = {1e3 * s.step:g} ms ({s.scheme}), seam {s.seam.length:.3f} m -> {out}",
          flush=True)
    return run_and_report(args, s.name, out, lambda observers: run_scenario(
        s, out, fmu_dir=args.fmu_dir, observers=observers, checkpoint_every=args.checkpoint_every, fmi_c=args.fmi_c))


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
        The exit status (:data:`EPILOG`).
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


def cmd_validate(args: argparse.Namespace) -> int:
    """``weldcosim validate``: check a scenario and validate its FMUs without running.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed ``validate`` options.

    Returns
    -------
    int
        0 valid, 1 an FMU has FMI problems.

    Raises
    ------
    ScenarioError, MasterError
        For a wrong scenario or FMU (:func:`main` prints them).
    """
    from .build import build_all, validate
    s = _load(args.scenario, args)
    fmu_dir = Path(args.fmu_dir or paths.default_fmu_dir())
    roles = [c.shipped for c in s.components.values() if c.shipped]
    build_all(fmu_dir, roles=roles, log=None)
    system = s.system(fmu_dir)
    problems = 0
    from .scenario.wiring import contract_problems
    for name, inst in system.instances.items():
        found = validate(inst.path)
        if not s.components[name].builtin:
            for w in contract_problems(inst, name)[1]:
                print(f"warning: {name}: {w}")
        problems += len(found)
        print(f"{name:24s} {inst.path}  {'ok' if not found else 'FMI problems:'}")
        for p in found:
            print(f"    {p}")
    problems += _validate_live(system, s)
    print(f"order: {' -> '.join(system.order())}; {len(system.connections)} connections, "
          f"{sum(c.delayed for c in system.connections)} delayed")
    print(f"seam: {s.seam.length:.4f} m in {len(s.seam.segments)} segments; stop {s.stop:g} s; step {s.step:g} s")
    th = s.start["theta"]
    print(f"start: platform ({s.start['x_P']:.4f}, {s.start['y_P']:.4f}) m, heading "
          f"{math.degrees(s.start['phi_P']):.2f} deg; joints "
          + ", ".join(f"{math.degrees(a):.2f}" for a in th) + " deg")
    print("valid" if not problems else f"{problems} problem(s)")
    return 0 if not problems else 1


def _validate_live(system, s: sc.Scenario) -> int:
    """Module collisions between the FMUs, then instantiate them side by side for one step."""
    from .build import built_module
    from .master import Master
    modules: dict[str, str] = {}
    problems = 0
    for name, inst in system.instances.items():
        m = built_module(inst.path)
        if m is not None and m in modules:
            print(f"{name}: its Python module '{m}' is also {modules[m]}'s: in one process the second FMU "
                  f"silently runs the first one's code (docs/replacing.md)")
            problems += 1
        modules.setdefault(m, name)
    if problems:
        return problems
    res = Master(system, s.step, scheme=s.scheme).run(s.step)
    if not res.completed:
        print(f"the FMUs do not take one step side by side: {res.reason}")
        return 1
    print(f"instantiated, initialized and stepped once side by side: ok")
    return 0


def cmd_build(args: argparse.Namespace) -> int:
    """``weldcosim build``: build the component FMUs that are missing or stale.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed ``build`` options.

    Returns
    -------
    int
        0.
    """
    from .build import build_all
    build_all(args.fmu_dir or paths.default_fmu_dir(), force=args.force)
    return 0


class Parser(argparse.ArgumentParser):
    """An argument parser that takes no abbreviated options (``--fmu`` is never ``--fmu-dir``).

    Its subparsers are of the same class, so every subcommand refuses abbreviations too.
    """

    def __init__(self, *args: object, **kwargs: object) -> None:
        kwargs["allow_abbrev"] = False
        super().__init__(*args, **kwargs)


def parser() -> argparse.ArgumentParser:
    """The command line's argument parser.

    Returns
    -------
    argparse.ArgumentParser
        With the subcommands ``run``, ``validate``, ``build``, ``export``, ``doctor`` and those of
        :mod:`weldcosim.checkfmu`, :mod:`weldcosim.kit` and :mod:`weldcosim.compare`.
    """
    ap = Parser(
        prog="weldcosim",
        description="Co-simulation of the decentralized control of a welding mobile manipulator "
                    "(four FMI 2.0 FMUs: plant, sensor, manipulator controller, platform controller).",
        epilog=EPILOG)
    ap.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = ap.add_subparsers(dest="command", required=True, metavar="COMMAND")
    default = sc.DEFAULT_SCENARIO
    default_fmus = (f"(default: ${paths.FMU_DIR_ENV} if set, else the checkout's fmus/ when running from a "
                    f"source checkout, else $XDG_CACHE_HOME/weldcosim/fmus-<version>, ~/.cache if unset; "
                    f"here: {paths.default_fmu_dir()})").replace("%", "%%")
    fmu_help = f"directory of the built-in FMUs: missing or stale ones are built there first {default_fmus}"
    r = sub.add_parser("run", help="run a scenario (default: the paper's Case 1)", epilog=EPILOG,
                       description="Co-simulate a scenario and write results.csv, summary.json and the "
                                   "figures. FMUs that are missing or older than their sources are built first.")
    r.add_argument("scenario", nargs="?", default=str(default),
                   help=f"scenario TOML file or a shipped scenario's name (weldcosim scenarios; default: the "
                        f"paper's Case 1, {default.name}), or an SSP archive written by weldcosim export")
    r.add_argument("--out", metavar="DIR", help="output directory (default: runs/<scenario name>/ under the "
                                                "current directory)")
    r.add_argument("--step", type=float, metavar="H", help="communication step H [s] (run.step)")
    r.add_argument("--scheme", choices=list(SCHEMES), help="coupling scheme (run.scheme; default gauss-seidel)")
    r.add_argument("--stop", type=float, metavar="T", help="stop time [s] (run.stop; default: seam length / "
                                                           "welding speed)")
    r.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="override a key of the scenario, e.g. --set components.platform_controller.parameters."
                        "k_phi=0.4 (VALUE is read as a TOML value; KEY= removes the key; repeatable)")
    r.add_argument("--fmu", action="append", metavar="ROLE=PATH",
                   help="play ROLE with the FMU at PATH (components.<role>.fmu; checked against the role's "
                        "contract; repeatable). With --fmu or --set the default output directory gets a suffix")
    r.add_argument("--fmu-dir", metavar="DIR", help=fmu_help)
    r.add_argument("--fmi-c", action="store_true", help="drive every FMU through its C interface (default: "
                   "pythonfmu FMUs run in-process, same results, about 2.5x faster)")
    r.add_argument("--force", action="store_true", help="run even when the step count or the memory is far "
                                                         "beyond the scenario's scale (more than 10x the steps "
                                                         "of H = 1 ms)")
    r.add_argument("--allow-external-fmus", action="store_true", help="with an SSP archive: load components whose "
                   "source lies outside the archive (absolute, or with ..); refused by default")
    r.add_argument("--checkpoint-every", type=float, metavar="T", help="save every FMU's state and the "
                   "master's to DIR/checkpoint.wcp every T s of simulated time (weldcosim resume continues)")
    r.add_argument("--step-timeout", type=float, metavar="SECONDS", default=DEFAULT_STEP_TIMEOUT,
                   help=f"end the run as hung when a macro step takes longer than this wall time, keeping the "
                        f"rows simulated until then (default {DEFAULT_STEP_TIMEOUT:g} s; 0: no limit)")
    r.set_defaults(func=cmd_run)
    from .resume import add_resume_parser
    add_resume_parser(sub, fmu_help)
    v = sub.add_parser("validate", help="check a scenario and its FMUs without running",
                       description="Check the scenario file and validate every FMU with fmpy; print the step "
                                   "order, the connections and the start pose.")
    v.add_argument("scenario", help="scenario TOML file, or a shipped scenario's name (weldcosim scenarios)")
    v.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a key of the scenario, as for run")
    v.add_argument("--fmu", action="append", metavar="ROLE=PATH", help="play ROLE with the FMU at PATH, as for run")
    v.add_argument("--fmu-dir", metavar="DIR", help=fmu_help)
    v.set_defaults(func=cmd_validate)
    b = sub.add_parser("build", help="build the component FMUs",
                       description="Build the four component FMUs from components/ with pythonfmu "
                                   "(those up to date are skipped).")
    b.add_argument("--fmu-dir", "--out", dest="fmu_dir", metavar="DIR",
                   help=f"where the FMUs go, as --fmu-dir of the other commands {default_fmus}; --out is its "
                        f"old name (deprecated)")
    b.add_argument("--force", action="store_true", help="rebuild even the FMUs that are up to date")
    b.set_defaults(func=cmd_build)
    from .export.command import add_parser as add_export
    from .doctor import add_parser as add_doctor
    from .sweep import add_parser as add_sweep
    add_export(sub, fmu_help)
    add_doctor(sub, fmu_help)
    add_sweep(sub)
    from . import catalog, checkfmu, compare, kit      # subcommands with their own modules
    for module in (checkfmu, kit, compare, catalog):
        module.register(sub)
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        0 done; 1 the run stopped early; 2 a wrong scenario file, option or FMU; 3 out of tolerance.
    """
    global _IMPORTED
    started, _IMPORTED = (_IMPORTED if _IMPORTED is not None else time.perf_counter()), None
    args = parser().parse_args(argv)
    args.started = started
    from .build import BuildError
    from .safeio import clean_stale_temp_dirs
    clean_stale_temp_dirs()          # what a killed run (SIGKILL) left in the temporary directory
    try:
        return args.func(args)
    except (sc.ScenarioError, MasterError, UnsafePathError, BuildError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:          # `weldcosim run | head -1`: the reader left; say nothing, as Unix tools
        _stdout_gone()
        return 128 + 13               # as if killed by SIGPIPE


def _stdout_gone() -> None:
    """The reader of stdout has left: later writes and the final flush go nowhere, quietly."""
    import os
    try:
        fd = os.open(os.devnull, os.O_WRONLY)
        os.dup2(fd, sys.stdout.fileno())
        os.close(fd)
    except (OSError, ValueError):
        pass


def entry() -> None:
    """The console script: :func:`main`, then leave without the interpreter's teardown.

    The FMUs' native code (pythonfmu in this process) can corrupt the heap while the
    interpreter shuts down after a run whose results are already written; ending the process
    here gives the command's exit status instead of a crash.
    """
    import os
    status = main()
    try:
        sys.stdout.flush()
    except BrokenPipeError:        # the reader left (| head): quietly, as if killed by SIGPIPE
        _stdout_gone()
        status = 128 + 13
    try:
        sys.stderr.flush()
    except OSError:
        pass
    os._exit(status)


if __name__ == "__main__":
    entry()
