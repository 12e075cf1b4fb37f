"""``weldcosim export`` and ``weldcosim run system.ssp``: the command-line side of the exports."""
from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..safeio import UnsafePathError
from ..system import MasterError

if TYPE_CHECKING:
    from ..scenario import Scenario

__all__ = ["FORMATS", "add_parser", "cmd_export", "run_ssp"]

FORMATS = ("ssp", "osp", "fmu", "cross-check")
"""``--format`` choices: an SSP 1.0 archive, libcosim's OspSystemStructure.xml with the FMUs,
the whole system as one FMI 2.0 co-simulation FMU (fmu-manipulation-toolbox's container), or
the FMI Cross-Check folders of every FMU (:mod:`weldcosim.export.crosscheck`)."""


def add_parser(sub: "argparse._SubParsersAction", fmu_help: str) -> None:
    """Register ``export`` on the command line's subparsers.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The subparsers of :func:`weldcosim.cli.parser`.
    fmu_help : str
        The help text of ``--fmu-dir``.
    """
    e = sub.add_parser("export", help="export a scenario for another FMI tool (SSP, OSP, one FMU)",
                       description="Write a scenario as an SSP 1.0 archive (any SSP host; weldcosim run "
                                   "system.ssp runs it back), as libcosim's OspSystemStructure.xml beside "
                                   "the FMUs, as one FMI 2.0 (or 3.0) co-simulation FMU of the whole closed loop (any "
                                   "FMU importer), or as the FMI Cross-Check folders of every FMU, with every "
                                   "parameter and every input's consistent initial value. "
                                   "See docs/hosts.md.")
    e.add_argument("scenario", help="scenario TOML file, or a shipped scenario's name (weldcosim scenarios); "
                                    "with --format fmu also an SSP archive, whose parameter bindings the one "
                                    "FMU then carries")
    e.add_argument("--format", choices=FORMATS, default="ssp", help="ssp: one .ssp archive (default); osp: a "
                                                                     "directory with OspSystemStructure.xml and the FMUs; "
                                                                     "fmu: one .fmu of the whole system; cross-check: the "
                                                                     "FMI Cross-Check folders")
    e.add_argument("-o", "--out", metavar="PATH", required=True,
                   help="the .ssp file (--format ssp), the directory (--format osp, cross-check) or "
                        "the .fmu file (--format fmu) to write")
    e.add_argument("--step", type=float, metavar="H", help="communication step H [s] (run.step)")
    e.add_argument("--stop", type=float, metavar="T", help="stop time [s] (run.stop)")
    e.add_argument("--scheme", choices=["gauss-seidel", "jacobi"], help="coupling scheme recorded in the "
                                                                         "archive (run.scheme)")
    e.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a key of the scenario "
                                                                       "(as for run; repeatable)")
    e.add_argument("--fmu", action="append", metavar="ROLE=PATH", help="play ROLE with the FMU at PATH in the "
                                                                       "export (as for run; repeatable)")
    e.add_argument("--fmi", type=int, choices=[2, 3], default=2,
                   help="--format fmu: the FMI version of the one FMU's interface (default 2; with 3 the "
                        "embedded FMUs stay FMI 2.0 and the Boolean seam_end is not exposed)")
    e.add_argument("--fmu-dir", metavar="DIR", help=fmu_help)
    e.set_defaults(func=cmd_export)


def cmd_export(args: argparse.Namespace) -> int:
    """``weldcosim export``: write the scenario as SSP, OSP or one FMU.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed ``export`` options.

    Returns
    -------
    int
        0.

    Raises
    ------
    ScenarioError, MasterError
        For a wrong scenario, option or FMU.
    """
    from ..options import load_scenario
    from . import export_system
    if args.fmi != 2 and args.format != "fmu":
        raise MasterError(f"--fmi {args.fmi}: only --format fmu has an FMI 3.0 form; the {args.format} "
                          f"export holds the FMI 2.0 FMUs")
    if args.format == "fmu" and str(args.scenario).endswith(".ssp"):
        return _ssp_to_fmu(args)
    s = load_scenario(args.scenario, args)
    exported = export_system(s, args.fmu_dir)
    try:
        if args.format == "ssp":
            from .ssp import write_ssp
            path = write_ssp(exported, args.out)
        elif args.format == "osp":
            from .osp import write_osp
            path = write_osp(exported, args.out)
        elif args.format == "fmu":
            from .container import build_container
            path = build_container(exported, args.out, fmi_version=args.fmi)
        else:
            from .crosscheck import write_cross_check
            folders = write_cross_check(exported, args.out, stop_given=args.stop is not None)
    except UnsafePathError:         # a planted link: its own message names it
        raise
    except OSError as exc:          # a read-only or full directory: one message naming it
        where = Path(args.out).absolute()
        raise MasterError(f"{where if args.format in ('osp', 'cross-check') else where.parent}: cannot write the "
                          f"export {where.name} there ({exc.strerror or exc})") from None
    if args.format == "cross-check":
        for d in folders:
            print(f"{d.name}: {d}")
        stop = float(next(iter(folders)).joinpath(f"{folders[0].name}_ref.opt").read_text().split("StopTime, ")[1]
                     .split()[0])
        cut = f", cut from {exported.stop:g} s" if stop < exported.stop - exported.step / 2 else ""
        print(f"{s.name}: {len(folders)} cross-check folders, H = {exported.step:g} s, stop {stop:g} s "
              f"(every CSV within 1 MB{cut}) -> {args.out}")
        return 0
    delayed = sum(c.delayed for c in exported.system.connections)
    if args.format == "fmu":
        delayed = len(exported.system.connections)      # the container steps them all in parallel: Jacobi
    print(f"{s.name}: {len(exported.system.instances)} FMUs, {len(exported.system.connections)} connections "
          f"({delayed} delayed), H = {exported.step:g} s, stop {exported.stop:g} s -> {path}")
    return 0


def _ssp_to_fmu(args: argparse.Namespace) -> int:
    """``weldcosim export system.ssp --format fmu``: an SSP archive (ours or another tool's) as
    one FMU, its parameter bindings applied (the container alone ignores them)."""
    from .container import build_container
    from .ssp import open_ssp
    if args.set or args.scheme:
        raise MasterError(f"{args.scenario}: --set and --scheme change scenario keys; an SSP archive has none "
                          f"(the container always steps its FMUs as Jacobi)")
    with open_ssp(args.scenario) as ex:
        ex.step = args.step or ex.step
        ex.stop = args.stop or ex.stop
        path = build_container(ex, args.out, fmi_version=args.fmi)
        print(f"{ex.name} ({args.scenario}): {len(ex.system.instances)} FMUs, {len(ex.system.connections)} "
              f"connections (all one step late: Jacobi), H = {ex.step:g} s, stop {ex.stop:g} s -> {path}")
    return 0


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
    from ..options import parse_fmu, run_and_report
    from ..runner import run_system
    from .ssp import open_ssp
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
    import hashlib
    return "-" + hashlib.sha256(repr(sorted(replaced)).encode()).hexdigest()[:6]


def _replace_fmu(system, key: str, path: str, archive: str) -> tuple[str, str]:
    """``--fmu ROLE=PATH`` on an archive: the instance ROLE runs PATH with the archive's parameters."""
    from ..contract import ROLES
    from ..scenario.wiring import contract_problems
    from ..system import Instance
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


def _archive_scenario(ex: Any) -> tuple["Scenario | None", str | None]:
    """The scenario an archive was exported from, or None and why the run cannot be judged."""
    from ..scenario import ScenarioError, from_data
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
