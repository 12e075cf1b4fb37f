"""``weldcosim compare RUN_DIR ...``: runs side by side (:mod:`weldcosim.compare`)."""
from __future__ import annotations

import argparse
import logging
from pathlib import Path

from ..compare import compare_figure, load_run, summary_table

logger = logging.getLogger(__name__)

__all__ = ["cmd_compare", "add_compare_arguments"]


def add_compare_arguments(c: argparse.ArgumentParser) -> None:
    """The options of ``weldcosim compare``.

    Parameters
    ----------
    c : argparse.ArgumentParser
    """
    c.add_argument("runs", nargs="+", metavar="RUN_DIR", help="output directories of weldcosim run")
    c.add_argument("--out", metavar="DIR", help="where compare.png goes (default: runs/compare/ under the "
                                                "current directory)")


def cmd_compare(args: argparse.Namespace) -> int:
    """``weldcosim compare RUN_DIR ...``: print the table, write ``compare.png``.

    Parameters
    ----------
    args : argparse.Namespace
        ``runs`` (directories), ``out``.

    Returns
    -------
    int
        0 done, 2 a directory is not a run's.
    """
    try:
        loaded = {}
        for d in args.runs:
            label = Path(d).resolve().name
            while label in loaded:
                label += "'"
            loaded[label] = load_run(d)
    except ValueError as exc:
        logger.error(f"compare: {exc}")
        return 2
    print(summary_table({k: v[0] for k, v in loaded.items()}))
    out = Path(args.out) if args.out else Path.cwd() / "runs" / "compare"
    print(f"figure: {compare_figure({k: v[1] for k, v in loaded.items()}, out / 'compare.png')}")
    return 0
