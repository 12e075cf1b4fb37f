"""``weldcosim export SCENARIO``: write a scenario for another FMI tool (SSP, OSP, one FMU, cross-check)."""
from __future__ import annotations

import argparse
from pathlib import Path

from ..choices import JACOBI, SCHEME_NAMES
from .common import fmu_help, load_scenario

__all__ = ["FORMATS", "cmd_export", "add_export_arguments"]

FORMATS = ("ssp", "osp", "fmu", "cross-check")
"""``--format`` choices: an SSP 1.0 archive, libcosim's OspSystemStructure.xml with the FMUs,
the whole system as one FMI 2.0 co-simulation FMU (fmu-manipulation-toolbox's container), or
the FMI Cross-Check folders of every FMU (:mod:`weldcosim.export.crosscheck`)."""


def add_export_arguments(e: argparse.ArgumentParser) -> None:
    """The options of ``weldcosim export``.

    Parameters
    ----------
    e : argparse.ArgumentParser
    """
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
    e.add_argument("--scheme", choices=list(SCHEME_NAMES), help="coupling scheme recorded in the "
                                                                         "archive (run.scheme); --format fmu: "
                                                                         "jacobi, its default")
    e.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a key of the scenario "
                                                                       "(as for run; repeatable)")
    e.add_argument("--fmu", action="append", metavar="ROLE=PATH", help="play ROLE with the FMU at PATH in the "
                                                                       "export (as for run; repeatable)")
    e.add_argument("--fmi", type=int, choices=[2, 3], default=2,
                   help="the FMI version (default 2). --format ssp: of the FMUs in the archive (3: the "
                        "components built as FMI 3.0 FMUs); --format fmu: of the one FMU's interface (with 3 "
                        "the embedded FMUs stay FMI 2.0 and the Boolean seam_end is not exposed)")
    e.add_argument("--fmu-dir", metavar="DIR", help=fmu_help())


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
    from ..export import export_system  # fmpy, numpy via the system: 0.3 s CPU, not for --help
    from ..export.container import build_container
    from ..export.crosscheck import write_cross_check
    from ..export.osp import write_osp
    from ..export.ssp import write_ssp
    from ..safeio import UnsafePathError
    from ..system import MasterError
    if args.fmi != 2 and args.format not in ("fmu", "ssp"):
        raise MasterError(f"--fmi {args.fmi}: only --format fmu and ssp have an FMI 3.0 form; the {args.format} "
                          f"export holds the FMI 2.0 FMUs")
    if args.format == "fmu" and str(args.scenario).endswith(".ssp"):
        return _ssp_to_fmu(args)
    if args.format == "fmu":
        # the container steps its FMUs in parallel (Jacobi): the controllers are told so (docs/model.md §8.9;
        # export.container.check_told_jacobi refuses them otherwise).  Not the cross-check: a controller told
        # Jacobi reconstructs the present from its own commands, which a replay from _in.csv alone cannot follow
        if args.scheme not in (None, JACOBI):
            raise MasterError(f"--scheme {args.scheme}: --format {args.format} steps its FMUs in parallel, which "
                              f"is the Jacobi scheme; expected --scheme {JACOBI} or no --scheme")
        args.scheme = JACOBI
    s = load_scenario(args.scenario, args)
    # --format fmu --fmi 3 is an FMI 3.0 interface around the FMI 2.0 FMUs (the container's limit)
    exported = export_system(s, args.fmu_dir, fmi=args.fmi if args.format == "ssp" else 2)
    try:
        if args.format == "ssp":
            path = write_ssp(exported, args.out)
        elif args.format == "osp":
            path = write_osp(exported, args.out)
        elif args.format == "fmu":
            path = build_container(exported, args.out, fmi_version=args.fmi)
        else:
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
    # fmpy, numpy via the system: 0.3 s CPU (benchmarks/bench_imports.py), not for --help
    from ..export.container import build_container
    from ..export.ssp import open_ssp
    from ..system import MasterError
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
