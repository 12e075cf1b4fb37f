"""``weldcosim build``: build the component FMUs that are missing or stale."""
from __future__ import annotations

import argparse

from .. import paths
from .common import fmu_dir_default

__all__ = ["cmd_build", "add_build_arguments"]


def add_build_arguments(b: argparse.ArgumentParser) -> None:
    """The options of ``weldcosim build``.

    Parameters
    ----------
    b : argparse.ArgumentParser
    """
    b.add_argument("--fmu-dir", "--out", dest="fmu_dir", metavar="DIR",
                   help=f"where the FMUs go, as --fmu-dir of the other commands {fmu_dir_default()}; --out is its "
                        f"old name (deprecated)")
    b.add_argument("--force", action="store_true", help="rebuild even the FMUs that are up to date")
    b.add_argument("--fmi", type=int, choices=[2, 3], default=2, help="FMI version (default 2; 3: FMI 3.0 "
                   "co-simulation FMUs with pythonfmu3, into <fmu-dir>/fmi3/)")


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
    from ..build import build_all     # pythonfmu: 0.08 s CPU, not for --help
    build_all(args.fmu_dir or paths.default_fmu_dir(), force=args.force, fmi=args.fmi)
    return 0
