"""``weldcosim sweep SWEEP.toml``: its options; the command is :func:`weldcosim.sweep.cmd_sweep`."""
from __future__ import annotations

import argparse

from ..choices import ENGINES

__all__ = ["add_sweep_arguments", "cmd_sweep"]


def cmd_sweep(args: argparse.Namespace) -> int:
    """Run the sweep (:func:`weldcosim.sweep.command.cmd_sweep`).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed ``sweep`` options.

    Returns
    -------
    int
        As :func:`weldcosim.sweep.command.cmd_sweep`.
    """
    from ..sweep.command import cmd_sweep as run     # pandas, fmpy: 0.6 s CPU, not for --help
    return run(args)


def add_sweep_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``weldcosim sweep``.

    Parameters
    ----------
    p : argparse.ArgumentParser
    """
    p.add_argument("sweep", help="sweep TOML file")
    p.add_argument("--out", metavar="DIR", help="output directory (default: runs/<sweep name>/)")
    p.add_argument("--workers", type=int, metavar="N", help="runs at a time (default: every core)")
    p.add_argument("--engine", choices=ENGINES, default="local", help="local processes or a Dask cluster")
    p.add_argument("--scheduler", metavar="ADDRESS", help="Dask scheduler address (default with --engine dask: "
                                                           "a LocalCluster of --workers processes)")
    p.add_argument("--tls-ca-file", metavar="PEM", help="with --scheduler tls://...: the cluster's CA certificate")
    p.add_argument("--tls-cert", metavar="PEM", help="with --scheduler: this client's certificate")
    p.add_argument("--tls-key", metavar="PEM", help="with --scheduler: this client's private key (default for "
                   "all three: Dask's configuration, distributed.comm.tls.*)")
    p.add_argument("--fmu", action="append", metavar="ROLE=PATH", help="play ROLE with the FMU at PATH in every "
                                                                       "run (as for run; repeatable)")
    p.add_argument("--fmu-dir", metavar="DIR", help="where the built-in FMUs are built and looked up")
    p.add_argument("--fmi-c", action="store_true", help="drive every FMU through its C interface")
