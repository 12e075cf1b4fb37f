"""Assembly, the first part of the run pipeline: build the shipped FMUs a scenario uses, then connect them.

Every command that needs a scenario's :class:`~weldcosim.system.System` (run, validate, export,
resume, check-fmu's closed loop, doctor's probe, each run of a sweep) gets it from
:func:`assemble`; a command that needs every shipped FMU without one scenario (doctor, a sweep
before its workers start, check-fmu's module checks) calls :func:`build_shipped` without one.
"""
from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from .build import build_all, fmi_dir
from .paths import default_fmu_dir

if TYPE_CHECKING:
    from .scenario import Scenario
    from .system import System

__all__ = ["assemble", "build_shipped", "shipped_roles"]


def shipped_roles(scenario: "Scenario") -> list[str]:
    """The shipped components ``scenario`` plays (roles' built-in FMUs and shipped replacements), in its order.

    Parameters
    ----------
    scenario : Scenario
        The scenario.

    Returns
    -------
    list of str
        Component names (``components/<name>.py``); a replacement FMU file is not built, so not among them.
    """
    return [c.shipped for c in scenario.components.values() if c.shipped]


def build_shipped(fmu_dir: str | Path | None = None, scenario: "Scenario | None" = None, fmi: int = 2) -> Path:
    """Build (when missing or stale) the shipped FMUs ``scenario`` uses, or all of them without one.

    Parameters
    ----------
    fmu_dir : str or Path, optional
        The FMU directory (default: :func:`weldcosim.paths.default_fmu_dir`).
    scenario : Scenario, optional
        Build only the shipped components it plays (:func:`shipped_roles`).
    fmi : int
        2, or 3 for FMI 3.0 FMUs (``<fmu_dir>/fmi3/``, :func:`weldcosim.build.fmi_dir`).

    Returns
    -------
    Path
        The folder of this FMI version's FMUs.

    Raises
    ------
    BuildError
        When a component cannot be built.
    """
    fmu_dir = Path(fmu_dir or default_fmu_dir())
    build_all(fmu_dir, roles=shipped_roles(scenario) if scenario is not None else None, log=None, fmi=fmi)
    return fmi_dir(fmu_dir, fmi)


def assemble(scenario: "Scenario", fmu_dir: str | Path | None = None, fmi: int = 2) -> "System":
    """The connected system of ``scenario``: its shipped FMUs built for FMI ``fmi``, its replacements as given.

    Parameters
    ----------
    scenario : Scenario
        The scenario.
    fmu_dir : str or Path, optional
        The FMU directory (default: :func:`weldcosim.paths.default_fmu_dir`).
    fmi : int
        2 or 3.

    Returns
    -------
    System

    Raises
    ------
    BuildError
        When a shipped component cannot be built.
    ScenarioError
        When an FMU or a connection is wrong (:func:`weldcosim.scenario.wiring.build_system`).
    """
    return scenario.system(build_shipped(fmu_dir, scenario, fmi))
