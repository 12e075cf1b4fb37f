"""``weldcosim export`` and ``weldcosim run system.ssp``: the command-line side of the exports."""
from __future__ import annotations

import argparse
from pathlib import Path

from ..safeio import UnsafePathError
from ..system import MasterError

__all__ = ["FORMATS", "add_parser", "cmd_export", "run_ssp"]

FORMATS = ("ssp", "osp")
"""``--format`` choices: an SSP 1.0 archive, or libcosim's OspSystemStructure.xml with the FMUs."""


def add_parser(sub: "argparse._SubParsersAction", fmu_help: str) -> None:
    """Register ``export`` on the command line's subparsers.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The subparsers of :func:`weldcosim.cli.parser`.
    fmu_help : str
        The help text of ``--fmu-dir``.
    """
    e = sub.add_parser("export", help="export a scenario for another co-simulation host (SSP or OSP)",
                       description="Write a scenario as an SSP 1.0 archive (any SSP host; weldcosim run "
                                   "system.ssp runs it back) or as libcosim's OspSystemStructure.xml beside "
                                   "the FMUs, with every parameter and every input's consistent initial value. "
                                   "See docs/hosts.md.")
    e.add_argument("scenario", help="scenario TOML file, or a shipped scenario's name (weldcosim scenarios)")
    e.add_argument("--format", choices=FORMATS, default="ssp", help="ssp: one .ssp archive (default); osp: a "
                                                                     "directory with OspSystemStructure.xml and the FMUs")
    e.add_argument("-o", "--out", metavar="PATH", required=True,
                   help="the .ssp file (--format ssp) or the directory (--format osp) to write")
    e.add_argument("--step", type=float, metavar="H", help="communication step H [s] (run.step)")
    e.add_argument("--stop", type=float, metavar="T", help="stop time [s] (run.stop)")
    e.add_argument("--scheme", choices=["gauss-seidel", "jacobi"], help="coupling scheme recorded in the "
                                                                         "archive (run.scheme)")
    e.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a key of the scenario "
                                                                       "(as for run; repeatable)")
    e.add_argument("--fmu", action="append", metavar="ROLE=PATH", help="play ROLE with the FMU at PATH in the "
                                                                       "export (as for run; repeatable)")
    e.add_argument("--fmu-dir", metavar="DIR", help=fmu_help)
    e.set_defaults(func=cmd_export)


def cmd_export(args: argparse.Namespace) -> int:
    """``weldcosim export``: write the scenario as SSP or OSP.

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
    from ..cli import _load
    from . import export_system
    s = _load(args.scenario, args)
    exported = export_system(s, args.fmu_dir)
    try:
        if args.format == "ssp":
            from .ssp import write_ssp
            path = write_ssp(exported, args.out)
        else:
            from .osp import write_osp
            path = write_osp(exported, args.out)
    except UnsafePathError:         # a planted link: its own message names it
        raise
    except OSError as exc:          # a read-only or full directory: one message naming it
        where = Path(args.out).absolute()
        raise MasterError(f"{where if args.format == 'osp' else where.parent}: cannot write the export "
                          f"{where.name} there ({exc.strerror or exc})") from None
    delayed = sum(c.delayed for c in exported.system.connections)
    print(f"{s.name}: {len(exported.system.instances)} FMUs, {len(exported.system.connections)} connections "
          f"({delayed} delayed), H = {exported.step:g} s, stop {exported.stop:g} s -> {path}")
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
    from ..cli import parse_fmu, run_and_report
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


def _archive_scenario(ex) -> tuple[object, str | None]:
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
