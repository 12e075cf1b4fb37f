"""Continue a checkpointed run (the checkpoint file is :mod:`weldcosim.checkpoint`'s; the command:
:mod:`weldcosim.commands.resume`).

Above the runner: it reads and verifies the checkpoint, checks the FMU files
against the hashes it recorded, and runs the scenario on from the saved step.
"""
from __future__ import annotations

from pathlib import Path

from .assembly import assemble
from .build import fmi_dir
from .checkpoint import checkpoint_state, load_checkpoint, verify_fmus
from .paths import default_fmu_dir
from .runner import ScenarioResult, run_scenario
from .scenario import from_data

__all__ = ["resume"]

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
    # a run of FMI 3.0 built-in FMUs (run --fmi 3) recorded them in their own folder (build.fmi_dir)
    fmi = 3 if any(Path(f["path"]).parent.name == fmi_dir(fmu_dir, 3).name for f in cp["fmus"].values()) else 2
    verify_fmus(cp, assemble(s, fmu_dir, fmi).instances)         # before any FMU is loaded
    return run_scenario(s, out_dir, fmu_dir=fmu_dir, figures=figures, observers=observers,
                        initial_state=checkpoint_state(cp), fmi=fmi)
