"""Checkpoint and resume: every FMU's serialized state and the master's, saved between macro steps.

:class:`Checkpointer` (an observer) writes a checkpoint file every ``every``
seconds of simulated time: the scenario's tables, the macro step reached,
each FMU's state (``fmi2SerializeFMUstate``), the master's output buffers and
the rows recorded so far.  :func:`resume` rebuilds the run from it and
continues: after initialization each FMU is set to its saved state
(``fmi2DeSerializeFMUstate``, ``fmi2SetFMUstate``), and the loop goes on
from the saved step, so the resumed results equal an uninterrupted run's bit
for bit.  ``weldcosim run --checkpoint-every T`` and ``weldcosim resume
CHECKPOINT`` on the command line.
"""
from __future__ import annotations

import argparse
import pickle
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .observers import Observer, Recorder, interval_steps
from .system import MasterError

if TYPE_CHECKING:
    from .master import Execution
    from .runner import ScenarioResult

__all__ = ["Checkpointer", "Resume", "resume", "load_checkpoint", "cmd_resume", "add_resume_parser", "FORMAT"]

FORMAT = "weldcosim-checkpoint-1"
"""The checkpoint file's format tag."""


class Checkpointer(Observer):
    """Saves a checkpoint every ``every`` seconds of simulated time (overwriting the file).

    Parameters
    ----------
    path : str or Path
        The checkpoint file.
    every : float
        Interval [s], a multiple of the step.
    scenario : dict
        ``{"data", "path", "overrides"}`` of the scenario, so that a resume can rebuild it.
    """

    def __init__(self, path: str | Path, every: float, scenario: dict) -> None:
        self.path, self.every_s, self.scenario = Path(path), every, scenario
        self.saved: list[float] = []

    def prepare(self, execution: "Execution") -> None:
        """Check the interval and that every FMU can serialize its state.

        Parameters
        ----------
        execution : Execution
            The run.

        Raises
        ------
        MasterError
            When the interval is not a multiple of the step, or an FMU cannot serialize its state.
        """
        try:
            self.every = interval_steps(self.every_s, execution.step)
        except ValueError as exc:
            raise MasterError(f"--checkpoint-every: {exc}") from None
        from .running import RunningFMU
        hosted = [u.name for u in execution.units if not isinstance(u, RunningFMU)]
        if hosted:
            raise MasterError(f"--checkpoint-every: {', '.join(hosted)} run in-process; checkpoints need the "
                              f"C interface (fmi_c=True, --fmi-c)")
        for name, inst in execution.system.instances.items():
            if not inst.md.coSimulation.canSerializeFMUstate:
                raise MasterError(f"--checkpoint-every: {name} cannot serialize its FMU state")

    def stepped(self, execution: "Execution", step: int, time: float) -> None:
        """Save a checkpoint every ``every`` steps (not after the last one).

        Parameters
        ----------
        execution : Execution
            The run.
        step : int
            Macro steps completed.
        time : float
            Simulated time reached [s].
        """
        if step % self.every == 0 and step < execution.n_steps:
            self.save(execution, step, time)

    def save(self, execution: "Execution", step: int, time: float) -> None:
        """Write the checkpoint of the run after ``step`` macro steps.

        Parameters
        ----------
        execution : Execution
            The run.
        step : int
            Macro steps completed.
        time : float
            Simulated time reached [s].
        """
        from .writers import write_atomic
        units = {}
        for u in execution.units:
            state = u.fmu.getFMUstate()
            blob = bytes(u.fmu.serializeFMUstate(state))
            u.fmu.freeFMUstate(state)
            units[u.name] = {"fmu_state": blob, "out": u.out_np.copy(), "prev": u.prev_np.copy()}
        rec = next((o for o in execution.observers if isinstance(o, Recorder)), None)
        rows = rec.records[:rec.rows].copy() if rec is not None and rec.records is not None else None
        data = {"format": FORMAT, "scenario": self.scenario, "step": step, "time": time,
                "n_steps": execution.n_steps, "units": units, "rows": rows}
        write_atomic(self.path, lambda tmp: tmp.write_bytes(pickle.dumps(data)))
        self.saved.append(time)


def load_checkpoint(path: str | Path) -> dict:
    """Read a checkpoint file.

    Parameters
    ----------
    path : str or Path
        Written by :class:`Checkpointer`.

    Returns
    -------
    dict
        Its content.

    Raises
    ------
    ScenarioError
        When the file cannot be read or is not a checkpoint.
    """
    from .scenario import ScenarioError
    try:
        data = pickle.loads(Path(path).read_bytes())
    except (OSError, pickle.UnpicklingError, EOFError, ValueError) as exc:
        raise ScenarioError(f"{path}: cannot read the checkpoint ({exc})") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise ScenarioError(f"{path}: not a weldcosim checkpoint (expected format {FORMAT})")
    return data


class Resume(Observer):
    """Puts a run back where a checkpoint left it, right after initialization.

    Parameters
    ----------
    checkpoint : dict
        From :func:`load_checkpoint`.
    """

    def __init__(self, checkpoint: dict) -> None:
        self.cp = checkpoint

    def prepare(self, execution: "Execution") -> None:
        """Check that the run has as many steps as the checkpointed one.

        Parameters
        ----------
        execution : Execution
            The run.

        Raises
        ------
        MasterError
            When the steps differ (another step or stop time).
        """
        if execution.n_steps != self.cp["n_steps"]:
            raise MasterError(f"resume: the run has {execution.n_steps} steps, the checkpoint's had "
                              f"{self.cp['n_steps']}")

    def started(self, execution: "Execution") -> None:
        """Set every FMU to its saved state, the master's buffers and the rows; continue from the saved step.

        Parameters
        ----------
        execution : Execution
            The run.
        """
        for u in execution.units:
            saved = self.cp["units"][u.name]
            u.fmu.setFMUstate(u.fmu.deSerializeFMUstate(saved["fmu_state"]))
            u.out_np[:] = saved["out"]
            u.prev_np[:] = saved["prev"]
        execution.first_step = execution.steps = self.cp["step"]
        execution.time = self.cp["time"]
        rows = self.cp["rows"]
        execution.resumed_rows = rows
        for o in execution.observers:
            if isinstance(o, Recorder) and o.records is not None and rows is not None:
                o.records[:len(rows)] = rows
                o.rows = len(rows)


def resume(checkpoint: str | Path, out_dir: str | Path | None = None, fmu_dir: str | Path | None = None,
           observers: tuple = (), figures: bool = True) -> "ScenarioResult":
    """Continue a checkpointed run to its stop time.

    Parameters
    ----------
    checkpoint : str or Path
        The checkpoint file.
    out_dir : str or Path, optional
        Where the whole run's files go (the rows before the checkpoint included).
    fmu_dir : str or Path, optional
        Where the built-in FMUs are.
    observers : tuple of Observer
        Attached besides the recorder and the writer.
    figures : bool
        Draw the figures (with ``out_dir``).

    Returns
    -------
    ScenarioResult

    Raises
    ------
    ScenarioError
        When the checkpoint cannot be read or its scenario is no longer valid.
    """
    from .runner import run_scenario
    from .scenario import from_data
    cp = load_checkpoint(checkpoint)
    sc = cp["scenario"]
    s = from_data(sc["data"], sc["path"], sc["overrides"])
    return run_scenario(s, out_dir, fmu_dir=fmu_dir, figures=figures, observers=[Resume(cp), *observers])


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
    from .interrupts import StopOnSignal
    from .runner import ProgressBar
    cp = load_checkpoint(args.checkpoint)
    name = Path(cp["scenario"]["path"]).stem
    out = Path(args.out) if args.out else Path(args.checkpoint).resolve().parent
    print(f"resuming {name} at t = {cp['time']:g} s (step {cp['step']}) -> {out}", flush=True)
    with StopOnSignal() as stop:
        res = resume(args.checkpoint, out, args.fmu_dir, observers=(ProgressBar(name), stop))
    if not res.completed:
        print(f"stopped: {res.run.reason}", file=sys.stderr)
        return 1
    from .results import format_summary
    from .verdict import format_verdict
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
    p.add_argument("checkpoint", help="checkpoint file (checkpoint.pkl in the run's output directory)")
    p.add_argument("--out", metavar="DIR", help="output directory (default: the checkpoint's directory)")
    p.add_argument("--fmu-dir", metavar="DIR", help=fmu_help)
    p.set_defaults(func=cmd_resume)
