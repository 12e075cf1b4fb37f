"""``weldcosim new-component ROLE DIR`` and ``weldcosim build-component FILE.py`` (:mod:`weldcosim.kit`)."""
from __future__ import annotations

import argparse
import logging

from .. import contract
from ..kit import new_component

logger = logging.getLogger(__name__)

__all__ = ["cmd_new_component", "cmd_build_component", "add_new_component_arguments", "add_build_component_arguments"]


def add_new_component_arguments(n: argparse.ArgumentParser) -> None:
    """The options of ``weldcosim new-component``.

    Parameters
    ----------
    n : argparse.ArgumentParser
    """
    n.add_argument("role", choices=list(contract.ROLES), help="the role it plays")
    n.add_argument("dir", help="folder to write into (created; existing files are not overwritten)")
    n.add_argument("--name", help="module name (default: my_<role>); the class is its CamelCase")


def add_build_component_arguments(b: argparse.ArgumentParser) -> None:
    """The options of ``weldcosim build-component``.

    Parameters
    ----------
    b : argparse.ArgumentParser
    """
    b.add_argument("file", help="the component module (.py)")
    b.add_argument("-o", "--out", metavar="X.fmu", help="the FMU file, or a folder for <ClassName>.fmu "
                                                        "(default: beside the module)")
    b.add_argument("--force", action="store_true", help="rebuild even if up to date")
    b.add_argument("--fmi", type=int, choices=[2, 3], default=2, help="FMI version (default 2; 3: an FMI 3.0 "
                   "co-simulation FMU, by default fmi3/<ClassName>.fmu beside the module)")


def cmd_new_component(args: argparse.Namespace) -> int:
    """``weldcosim new-component ROLE DIR``.

    Parameters
    ----------
    args : argparse.Namespace
        ``role``, ``dir``, ``name``.

    Returns
    -------
    int
        0 written, 2 refused.
    """
    try:
        files = new_component(args.role, args.dir, args.name)
    except ValueError as exc:
        logger.error(f"new-component: {exc}")
        return 2
    for f in files:
        print(f"wrote {f}")
    return 0


def cmd_build_component(args: argparse.Namespace) -> int:
    """``weldcosim build-component FILE.py [-o X.fmu]``.

    Parameters
    ----------
    args : argparse.Namespace
        ``file``, ``out``, ``force``, ``fmi``.

    Returns
    -------
    int
        0 built (or up to date), 2 the module cannot be built.
    """
    from ..build import BuildError, build_component     # pythonfmu: 0.08 s CPU, not for --help
    try:
        path, built = build_component(args.file, args.out, force=args.force, fmi=args.fmi)
    except BuildError as exc:
        logger.error(f"build-component: {exc}")
        return 2
    print(f"{'built     ' if built else 'up to date'} {path}")
    return 0
