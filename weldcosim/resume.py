"""``weldcosim resume``: continue a checkpointed run (the checkpoint file is :mod:`weldcosim.checkpoint`'s).

The command layer above the runner: it reads and verifies the checkpoint, checks the FMU files
against the hashes it recorded, and runs the scenario on from the saved step.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from .build import build_all
from .checkpoint import CHECKPOINT_FILE, checkpoint_state, load_checkpoint, verify_fmus
from .interrupts import StopOnSignal
from .paths import default_fmu_dir
from .results import format_summary
from .runner import ProgressBar, ScenarioResult, run_scenario
from .scenario import from_data
from .verdict import format_verdict

__all__ = ["resume", "cmd_resume", "add_resume_parser"]

def resume(checkpoint: str | Path | dict, out_dir: str | Path | None = None, fmu_dir: str | Path | None = None,
           observers: tuple = (), figures: bool = True, trust: bool = False) -> "ScenarioResult":
    """Continue a checkpointed run to its stop time.

    Parameters
    ----------
    checkpoint : str, Path or dict
        The checkpoint file (or what :func:`load_checkpoint` read from it).
    out_dir : str or Path, optional
        Where the whole run's files go (the rows before the checkpoint included).
    fmu_dir : str or Path, optional
        Where the built-in FMUs are.
    observers : tuple of Observer
        Attached besides the recorder and the writer.
    figures : bool
        Draw the figures (with ``out_dir``).
    trust : bool
        Resume a checkpoint that does not verify with this user's key (:func:`load_checkpoint`).

    Returns
    -------
    ScenarioResult

    Raises
    ------
    ScenarioError
        When the checkpoint cannot be read or verified, its scenario is no longer valid, or an
        FMU file differs from the one it recorded.
    """
    cp = checkpoint if isinstance(checkpoint, dict) else load_checkpoint(checkpoint, trust)
    sc = cp["scenario"]
    s = from_data(sc["data"], sc["path"], sc["overrides"])
    fmu_dir = Path(fmu_dir or default_fmu_dir())
    build_all(fmu_dir, roles=[c.shipped for c in s.components.values() if c.shipped], log=None)
    verify_fmus(cp, s.system(fmu_dir).instances)         # before any FMU is loaded
    return run_scenario(s, out_dir, fmu_dir=fmu_dir, figures=figures, observers=observers,
                        initial_state=checkpoint_state(cp))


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
    cp = load_checkpoint(args.checkpoint, trust=args.trust)
    if not cp["verified"]:
        print(f"warning: {args.checkpoint}: not verified with your key; resuming it as --trust says "
              f"(its data only is read; it loads these FMU files, each checked against its recorded SHA-256: "
              f"{', '.join(sorted(str(f.get('path')) for f in cp['fmus'].values()))})", file=sys.stderr)
    name = Path(cp["scenario"]["path"]).stem
    out = Path(args.out) if args.out else Path(args.checkpoint).resolve().parent
    print(f"resuming {name} at t = {cp['time']:g} s (step {cp['step']}) -> {out}", flush=True)
    with StopOnSignal() as stop:
        res = resume(cp, out, args.fmu_dir, observers=(ProgressBar(name), stop))
    if not res.completed:
        print(f"stopped: {res.run.reason}", file=sys.stderr)
        return 1
    print(format_summary(name, {k: v for k, v in res.summary.items() if k != "wall_time_s"}))
    if "verdict" in res.summary:
        print(format_verdict(res.summary["verdict"]))
    return 1 if res.write_errors else res.exit_status


def add_resume_parser(sub: Any, fmu_help: str) -> None:
    """Register ``weldcosim resume`` on the command line's subparsers.

    Parameters
    ----------
    sub : argparse subparsers
        Of the main parser.
    fmu_help : str
        The ``--fmu-dir`` help text.
    """
    p = sub.add_parser("resume", help="continue a run from a checkpoint (weldcosim run --checkpoint-every T)",
                       description="Continue a checkpointed run to its stop time; the results equal an "
                                   "uninterrupted run's.")
    p.add_argument("checkpoint", help=f"checkpoint file ({CHECKPOINT_FILE} in the run's output directory)")
    p.add_argument("--out", metavar="DIR", help="output directory (default: the checkpoint's directory)")
    p.add_argument("--fmu-dir", metavar="DIR", help=fmu_help)
    p.add_argument("--trust", action="store_true", help="resume a checkpoint that does not verify with your key "
                   "(another user's or machine's); it is still read as data only, and its FMUs must match "
                   "the hashes it recorded")
    p.set_defaults(func=cmd_resume)
