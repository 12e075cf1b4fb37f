"""``weldcosim run [SCENARIO | system.ssp]``: co-simulate, print the summary and the verdict, write the files."""
from __future__ import annotations

import argparse
import hashlib
from pathlib import Path
from typing import TYPE_CHECKING

from .. import paths
from ..choices import SCHEME_NAMES
from ..limits import DEFAULT_STEP_TIMEOUT
from .common import fmu_help, load_scenario, out_dir_for, run_and_report, step_timeout

if TYPE_CHECKING:
    from ..scenario import Scenario

__all__ = ["cmd_run", "run_ssp", "add_run_arguments"]


def add_run_arguments(r: argparse.ArgumentParser) -> None:
    """The options of ``weldcosim run``.

    Parameters
    ----------
    r : argparse.ArgumentParser
    """
    default = paths.DEFAULT_SCENARIO
    r.add_argument("scenario", nargs="?", default=str(default),
                   help=f"scenario TOML file or a shipped scenario's name (weldcosim scenarios; default: the "
                        f"paper's Case 1, {default.name}), or an SSP archive written by weldcosim export")
    r.add_argument("--out", metavar="DIR", help="output directory (default: runs/<scenario name>/ under the "
                                                "current directory)")
    r.add_argument("--step", type=float, metavar="H", help="communication step H [s] (run.step)")
    r.add_argument("--scheme", choices=list(SCHEME_NAMES), help="coupling scheme (run.scheme; default gauss-seidel)")
    r.add_argument("--stop", type=float, metavar="T", help="stop time [s] (run.stop; default: seam length / "
                                                           "welding speed)")
    r.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="override a key of the scenario, e.g. --set components.platform_controller.parameters."
                        "k_phi=0.4 (VALUE is read as a TOML value; KEY= removes the key; repeatable)")
    r.add_argument("--fmu", action="append", metavar="ROLE=PATH",
                   help="play ROLE with the FMU at PATH (components.<role>.fmu; checked against the role's "
                        "contract; repeatable). With --fmu or --set the default output directory gets a suffix")
    r.add_argument("--fmu-dir", metavar="DIR", help=fmu_help())
    r.add_argument("--fmi-c", action="store_true", help="drive every FMU through its C interface (default: "
                   "pythonfmu FMUs run in-process, same results, about 2.5x faster)")
    r.add_argument("--fmi", type=int, choices=[2, 3], default=2, help="the built-in FMUs' FMI version (default 2; "
                   "3: FMI 3.0 FMUs from <fmu-dir>/fmi3/, through fmpy's FMI 3.0 interface, same results)")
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
        For a wrong scenario, option or FMU (:func:`weldcosim.cli.main` prints them).
    """
    from ..runner import check_scale, run_scenario  # pandas, fmpy, numpy: 0.6 s CPU, not for --help
    step_timeout(args)
    if args.scenario.endswith(".ssp"):
        if args.fmi != 2:
            from ..system import MasterError  # fmpy: 0.2 s CPU (benchmarks/bench_imports.py), not for --help
            raise MasterError(f"{args.scenario}: --fmi {args.fmi} chooses the built-in FMUs' version; an SSP "
                              f"archive runs the FMUs it holds (export it with --fmi 3 for FMI 3.0 ones)")
        return run_ssp(args)
    s = load_scenario(args.scenario, args)
    check_scale(s, args.force)
    out = Path(args.out) if args.out else out_dir_for(s)
    print(f"{s.name}: {s.stop:g} s at H = {1e3 * s.step:g} ms ({s.scheme}), seam {s.seam.length:.3f} m -> {out}",
          flush=True)
    return run_and_report(args, s.name, out, lambda observers: run_scenario(
        s, out, fmu_dir=args.fmu_dir, observers=observers, checkpoint_every=args.checkpoint_every, fmi_c=args.fmi_c,
        fmi=args.fmi))


def run_ssp(args: argparse.Namespace) -> int:
    """``weldcosim run system.ssp``: run an SSP archive as any run is run (:func:`weldcosim.runner.run_system`).

    The step, scheme and stop time are the archive's unless ``--step``, ``--scheme`` or
    ``--stop`` say otherwise; ``--fmu ROLE=PATH`` replaces a component's FMU (checked against
    the role's contract, the archive's parameters kept). The files go to ``--out`` (default
    ``runs/<archive stem>/``, with a suffix for ``--fmu``): locked, streamed, summarized, with
    the figures; the verdict is judged when the archive carries the scenario it was exported
    from (this project's exports do), else ``verdict_not_judged`` says why.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed ``run`` options (``--set`` and ``--checkpoint-every`` are refused: an archive
        has no scenario keys).

    Returns
    -------
    int
        As ``weldcosim run``: 0, 1, 3.

    Raises
    ------
    MasterError
        For a wrong archive or option.
    """
    # the run's modules: pandas, fmpy, numpy: 0.6 s CPU (benchmarks/bench_imports.py), not for --help
    from ..export.ssp import open_ssp
    from ..runner import run_system
    from ..scenario.overrides import parse_fmu
    from ..system import MasterError
    for option, given in (("--set", args.set), ("--checkpoint-every", args.checkpoint_every)):
        if given:
            raise MasterError(f"{args.scenario}: {option} needs scenario keys, and an SSP archive has none "
                              f"(export the scenario again, or run the scenario file)")
    with open_ssp(args.scenario, allow_external=getattr(args, "allow_external_fmus", False)) as ex:
        step = args.step or ex.step
        stop = args.stop or ex.stop
        scheme = args.scheme or ex.scheme
        replaced = [_replace_fmu(ex.system, *parse_fmu(t), args.scenario) for t in args.fmu or []]
        scenario, not_judged = _archive_scenario(ex)
        out = Path(args.out) if args.out else Path.cwd() / "runs" / (Path(args.scenario).stem + _suffix(replaced))
        print(f"{ex.name} ({args.scenario}): {stop:g} s at H = {1e3 * step:g} ms ({scheme}) -> {out}", flush=True)
        return run_and_report(args, ex.name, out, lambda observers: run_system(
            ex.system, step, stop, out, scenario=scenario, scheme=scheme, start=ex.start, name=ex.name,
            source=Path(args.scenario).resolve(), not_judged=not_judged, observers=observers, fmi_c=args.fmi_c))


def _suffix(replaced: list) -> str:
    # as for a scenario run with --fmu: never over the unchanged archive's results
    if not replaced:
        return ""
    return "-" + hashlib.sha256(repr(sorted(replaced)).encode()).hexdigest()[:6]


def _replace_fmu(system, key: str, path: str, archive: str) -> tuple[str, str]:
    """``--fmu ROLE=PATH`` on an archive: the instance ROLE runs PATH with the archive's parameters."""
    from ..contract import ROLES  # with the scenario package's: 0.7 s CPU, not for --help
    from ..scenario.wiring import contract_problems
    from ..system import Instance, MasterError
    role = key.split(".")[1]
    old = system.instances.get(role)
    if old is None:
        raise MasterError(f"--fmu {role}={path}: {archive} has no component '{role}' (it has "
                          f"{', '.join(system.instances)})")
    new = Instance(role, path)
    for name, value in old.parameters.items():
        new.set_parameter(name, value)
    if role in ROLES:
        errors = contract_problems(new, role)[0]
        if errors:
            raise MasterError(f"--fmu {role}={path}: {'; '.join(errors)}")
    system.instances[role] = new
    return role, path


def _archive_scenario(ex) -> "tuple[Scenario | None, str | None]":
    """The scenario an archive was exported from, or None and why the run cannot be judged."""
    from ..scenario import ScenarioError, from_data  # 0.7 s CPU (benchmarks/bench_imports.py), not for --help
    if ex.scenario is None:
        return None, ("the archive carries no weldcosim scenario (exported by another tool or an older "
                      "weldcosim): its seam and tolerances are unknown")
    try:
        d = ex.scenario
        return from_data(d["data"], d["path"], d.get("overrides") or {}), None
    except ScenarioError as exc:
        return None, f"the archive's scenario cannot be read back here: {exc}"
    except (KeyError, TypeError, ValueError) as exc:
        return None, f"the archive's scenario annotation is malformed ({type(exc).__name__}: {exc})"
