"""Export a scenario for other co-simulation hosts, and read an export back.

:mod:`~weldcosim.export.ssp` writes and reads an SSP 1.0 archive
(``SystemStructure.ssd``, the FMUs and the parameter sets);
:mod:`~weldcosim.export.osp` writes libcosim's ``OspSystemStructure.xml``;
:mod:`~weldcosim.export.container` builds the whole system as one FMU;
:mod:`~weldcosim.export.crosscheck` writes the FMI Cross-Check folders.
All carry every parameter of the scenario and every input's consistent
initial value (:func:`consistent_inputs`), so that a host starts the closed
loop where this project's master does, however it initializes;
:mod:`~weldcosim.export.standards` checks them against their standards' schemas.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from ..assembly import assemble
from ..master import Execution, Master
from ..schemes import start_value
from ..system import System

if TYPE_CHECKING:
    from ..scenario import Scenario

__all__ = ["ExportedSystem", "consistent_inputs", "export_system"]


@dataclass
class ExportedSystem:
    """What an exporter writes: the system and how to run it.

    Attributes
    ----------
    name : str
        The scenario's name.
    system : System
        The connected FMUs with their parameters.
    start, stop, step : float
        Start and stop time and communication step H [s].
    scheme : str
        The coupling scheme of the scenario.
    inputs : dict
        ``(instance, input)`` -> consistent initial value of every Real input.
    scenario : dict or None
        The scenario it was exported from (``data``, ``path``, ``overrides``: what
        :func:`weldcosim.scenario.from_data` takes), so that a run of the archive can be
        summarized and judged like the scenario's; None for an archive from elsewhere.
    """
    name: str
    system: System
    start: float
    stop: float
    step: float
    scheme: str
    inputs: dict
    scenario: dict | None = None


def consistent_inputs(system: System, step: float) -> dict:
    """Every Real input's value at the consistent initial state of ``system``.

    The FMUs are instantiated and initialized by the Jacobi scheme's
    fixed-point initialization (every input equal to its source's output,
    :meth:`weldcosim.schemes.Jacobi.initialize`); unconnected inputs keep
    their start values.

    Parameters
    ----------
    system : System
        The connected system.
    step : float
        Communication step [s] (for the master; no step is taken).

    Returns
    -------
    dict
        ``(instance, input)`` -> value [the input's unit].

    Raises
    ------
    MasterError
        When an FMU cannot be initialized.
    """
    ex = Execution(Master(system, step, scheme="jacobi", record=False), 0.0, step, [])
    values = {}
    try:
        ex.load()
        ex.instantiate()
        ex.initialize()
        for u in ex.units:
            for name, v in u.inst.variables.items():
                if v.causality == "input" and v.type == "Real":
                    values[(u.name, name)] = start_value(u, name)
            for j, c in enumerate(u.in_conns):
                values[(u.name, c.dst_var)] = float(u.in_vals[j])
    finally:
        ex.finish()
    return values


def export_system(scenario: "Scenario", fmu_dir: str | Path | None = None, fmi: int = 2) -> ExportedSystem:
    """The system of a scenario as the exporters write it (FMUs built first if needed).

    Parameters
    ----------
    scenario : Scenario
        The checked scenario.
    fmu_dir : str or Path, optional
        Where the built-in FMUs are (default: :func:`weldcosim.paths.default_fmu_dir`).
    fmi : int
        2, or 3: the built-in FMUs as FMI 3.0 FMUs (``<fmu_dir>/fmi3/``).

    Returns
    -------
    ExportedSystem

    Raises
    ------
    ScenarioError
        When an FMU or connection of the scenario is wrong.
    MasterError
        When an FMU cannot be initialized.
    """
    system = assemble(scenario, fmu_dir, fmi)
    return ExportedSystem(scenario.name, system, 0.0, scenario.stop, scenario.step, scenario.scheme,
                          consistent_inputs(system, scenario.step),
                          {"data": scenario.data, "path": str(scenario.path), "overrides": dict(scenario.overrides)})
