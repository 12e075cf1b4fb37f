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

_IMPORTED: float | None = time.perf_counter()       # the command's wall time counts its imports too

import argparse
import math
import sys
from pathlib import Path
from typing import Sequence

from . import __version__, paths
from . import scenario as sc
from .master import MasterError
from .interrupts import DEFAULT_STEP_TIMEOUT
from .options import (Parser, fmu_changes, load_scenario, out_dir_for, parse_fmu, parse_set, run_and_report,
                      step_timeout)
from .safeio import UnsafePathError
from .schemes import SCHEMES

__all__ = ["main", "entry", "parse_set", "parse_fmu", "fmu_changes", "parser", "cmd_run", "cmd_validate",
           "cmd_build", "EPILOG", "Parser", "run_and_report", "step_timeout"]

EPILOG = ("Exit status: 0 done and within the scenario's [quality] tolerances (verdict PASS), or stopped on "
          "purpose before the seam end (--stop, run.stop: verdict NOT JUDGED, no pass); 1 the run stopped early "
          "(a failure, a NaN output, Ctrl-C, SIGTERM; results until then are written, marked completed: false) "
          "or a file could not be written; 2 a wrong scenario file, option or FMU; 3 done but out of tolerance "
          "(the weld verdict failed).")
"""The exit statuses, as ``--help`` prints them."""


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
    s = load_scenario(args.scenario, args)
    check_scale(s, args.force)
    out = Path(args.out) if args.out else out_dir_for(s)
    print(f"{s.name}: {s.stop:g} s at H = {1e3 * s.step:g} ms ({s.scheme}), seam {s.seam.length:.3f} m -> {out}",
          flush=True)
    return run_and_report(args, s.name, out, lambda observers: run_scenario(
        s, out, fmu_dir=args.fmu_dir, observers=observers, checkpoint_every=args.checkpoint_every, fmi_c=args.fmi_c))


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
    s = load_scenario(args.scenario, args)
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
    modules: dict[str | None, str] = {}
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
