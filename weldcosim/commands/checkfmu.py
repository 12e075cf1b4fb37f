"""``weldcosim check-fmu ROLE FMU``: can this FMU play ROLE? (the checks: :mod:`weldcosim.checkfmu`)"""
from __future__ import annotations

import argparse
import logging

from .. import contract
from ..checkfmu import check_fmu

logger = logging.getLogger(__name__)

__all__ = ["cmd_check_fmu", "add_check_fmu_arguments"]


def add_check_fmu_arguments(c: argparse.ArgumentParser) -> None:
    """The options of ``weldcosim check-fmu``.

    Parameters
    ----------
    c : argparse.ArgumentParser
    """
    c.add_argument("role", choices=list(contract.ROLES), help="the role it should play")
    c.add_argument("fmu", help="the FMU file")
    c.add_argument("--fmu-dir", metavar="DIR", help="directory of the built-in FMUs (built there if missing)")
    c.add_argument("--scenario", metavar="SCENARIO", help="check it with this scenario's parameters and torch "
                   "start, and run this scenario in the closed loop (default: the FMU's own parameters and "
                   "the paper's Case 1)")
    c.add_argument("--closed-loop", type=float, default=5.0, metavar="T",
                   help="simulated time of the closed-loop comparison with the paper's Case 1 [s] (0: skip; "
                        "default 5)")


def cmd_check_fmu(args: argparse.Namespace) -> int:
    """``weldcosim check-fmu ROLE FMU``: print the report.

    Parameters
    ----------
    args : argparse.Namespace
        ``role``, ``fmu``, ``fmu_dir``, ``closed_loop``.

    Returns
    -------
    int
        0 passed, 1 an error was found, 2 the FMU cannot be loaded (not a zip, a corrupt one, no
        binary, a pythonfmu FMU without its slave module).
    """
    scenario = None
    if args.scenario:
        from .. import scenario as sc      # fmpy, pandas: 0.5 s CPU, not for --help
        scenario = sc.load(args.scenario)
    report = check_fmu(args.role, args.fmu, args.fmu_dir, args.closed_loop, scenario)
    load = [f for f in report.findings if f.check == "load"]
    if load:                 # an FMU that cannot even be loaded: a wrong file, as for run (exit 2)
        logger.error(f"check-fmu: {load[0].message}")
        return 2
    print(report.format())
    if report.difference:
        units = {v.name: v.unit or "" for v in contract.ROLES[args.role].variables}
        print("closed loop, max |replacement - built-in|: " + ", ".join(
            f"{k.split('.')[-1]} {v:.3g} {units.get(k.split('.')[-1], 'm')}".rstrip()
            for k, v in report.difference.items()))
    return 0 if report.ok else 1
