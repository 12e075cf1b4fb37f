"""``weldcosim resume CHECKPOINT``: continue a checkpointed run (:func:`weldcosim.resume.resume`)."""
from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from ..paths import CHECKPOINT_FILE
from .common import fmu_help, quiet

logger = logging.getLogger(__name__)

__all__ = ["cmd_resume", "add_resume_arguments"]


def add_resume_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``weldcosim resume``.

    Parameters
    ----------
    p : argparse.ArgumentParser
    """
    p.add_argument("checkpoint", help=f"checkpoint file ({CHECKPOINT_FILE} in the run's output directory)")
    p.add_argument("--out", metavar="DIR", help="output directory (default: the checkpoint's directory)")
    p.add_argument("--fmu-dir", metavar="DIR", help=fmu_help())
    p.add_argument("--trust", action="store_true", help="resume a checkpoint that does not verify with your key "
                   "(another user's or machine's); it is still read as data only, and its FMUs must match "
                   "the hashes it recorded")


def cmd_resume(args: argparse.Namespace) -> int:
    """``weldcosim resume CHECKPOINT``: continue a checkpointed run.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed ``resume`` options.

    Returns
    -------
    int
        As ``weldcosim run``: 0, 1 or 3.
    """
    from ..checkpoint import load_checkpoint     # numpy, pandas, fmpy: 0.6 s CPU, not for --help
    from ..interrupts import StopOnSignal
    from ..resume import resume
    from ..results import format_summary
    from ..runner import ProgressBar
    from ..verdict import format_verdict
    cp = load_checkpoint(args.checkpoint, trust=args.trust)
    if not cp["verified"]:
        logger.warning(f"{args.checkpoint}: not verified with your key; resuming it as --trust says "
                       f"(its data only is read; it loads these FMU files, each checked against its recorded SHA-256: "
                       f"{', '.join(sorted(str(f.get('path')) for f in cp['fmus'].values()))})")
    name = Path(cp["scenario"]["path"]).stem
    out = Path(args.out) if args.out else Path(args.checkpoint).resolve().parent
    print(f"resuming {name} at t = {cp['time']:g} s (step {cp['step']}) -> {out}", flush=True)
    with StopOnSignal() as stop:
        res = resume(cp, out, args.fmu_dir, observers=(ProgressBar(name, quiet=quiet(args)), stop))
    if not res.completed:
        print(f"stopped: {res.run.reason}", file=sys.stderr)
        return 1
    print(format_summary(name, {k: v for k, v in res.summary.items() if k != "wall_time_s"}))
    if "verdict" in res.summary:
        print(format_verdict(res.summary["verdict"]))
    return 1 if res.write_errors else res.exit_status
