"""A monolithic simulation of the same laws: pure modules, one loop, no FMI.

The reference the co-simulation is checked against.  Each step of length h
does what one Gauss-Seidel macro step does (docs/model.md §8.1): the sensor
reads the torch pose, the platform controller pairs the realised twist with
the previous step's joint rates, the manipulator controller feeds forward the
twist the platform will apply, and the plant integrates exactly with those
commands held.  As h -> 0 this converges to the continuous closed loop, so a
small h gives the reference solution.  The loop itself is
:mod:`weldcosim.laws.closed_loop`, run compiled where the laws are
(:mod:`weldcosim.compiled`).
"""
from __future__ import annotations

import importlib
import math
from types import ModuleType
from typing import TYPE_CHECKING, Any, Sequence

import numpy as np
import pandas as pd
from scipy.integrate import solve_ivp

from . import compiled, contract
from .laws import arm, closed_loop, timing, tracking
from .results import welding_rows

if TYPE_CHECKING:
    from .scenario import Scenario

__all__ = ["simulate", "continuous_torch_path", "deviation_from_continuous", "COLUMNS"]

COLUMNS = ("plant.x_P", "plant.y_P", "plant.phi_P", "plant.theta_1", "plant.theta_2", "plant.theta_3",
           "plant.x_E", "plant.y_E", "sensor.x_R", "sensor.y_R", "sensor.e_1", "sensor.e_2", "sensor.e_3", "sensor.s_R",
           "platform_controller.omega_rW", "platform_controller.omega_lW")
"""The columns :func:`simulate` returns besides ``time`` (the master's names)."""


def _params(scenario, role):
    return {**contract.ROLES[role].defaults(), **scenario.parameters(role)}


def _laws(scenario: Scenario, pc: dict) -> tuple[ModuleType, Any, dict]:
    """The closed loop to run (:mod:`weldcosim.laws.closed_loop`), the seam and what the platform controller's
    parameters derive, for it.

    The compiled copy of the laws where there is one (the FMUs' own, bit-identical to the Python laws:
    :mod:`weldcosim.compiled`), else the Python laws. The plan is the one the scenario's loader made
    (the Python planner caches it), taken into the compiled class the step reads."""
    derived = contract.ROLES["platform_controller"].check(pc)
    package = compiled.laws(pc["mode"])
    if package is None:
        return closed_loop, scenario.seam, derived
    seam, derived = compiled.taken_in(package, scenario.seam.to_json(), derived)
    return importlib.import_module(f"{package.__name__}.closed_loop"), seam, derived


def simulate(scenario: Scenario, h: float, stop: float | None = None,
             record_interval: float = 0.01, scheme: str = "gauss-seidel") -> pd.DataFrame:
    """Simulate ``scenario`` with the same laws in one loop, no FMI.

    Parameters
    ----------
    scenario : Scenario
        Its seam, start, robot and built-in components' parameters are used
        (replacement FMUs are not).
    h : float
        Step [s].
    stop : float, optional
        Stop time [s] (default: the scenario's).
    record_interval : float
        Interval between recorded rows [s], rounded to a whole number of steps.
    scheme : str
        ``"gauss-seidel"`` (docs/model.md §8.1) or ``"jacobi"`` (every unit reads the
        previous macro step's outputs, §8.4), as the master's schemes.

    Returns
    -------
    pandas.DataFrame
        ``time`` [s] and :data:`COLUMNS` (the master's column names), SI units.
    """
    if scheme not in ("gauss-seidel", "jacobi"):
        raise ValueError(f"scheme = {scheme!r}: expected 'gauss-seidel' or 'jacobi'")
    stop = scenario.stop if stop is None else stop
    pc = _params(scenario, "platform_controller")
    loop, seam, derived = _laws(scenario, pc)
    every = max(1, int(round(record_interval / h)))
    rows = loop.run(seam, _params(scenario, "plant"), _params(scenario, "sensor"),
                           _params(scenario, "manipulator_controller"), pc, derived, h, stop, every,
                           scheme == "jacobi")
    return pd.DataFrame(np.array(rows, dtype=float).reshape(len(rows), len(COLUMNS) + 1),
                        columns=("time",) + COLUMNS)


def continuous_torch_path(scenario: Scenario, times: Sequence[float] | np.ndarray) -> np.ndarray:
    """The torch of the exact continuous closed loop at ``times`` (docs/model.md §8.8).

    In continuous time the manipulator law makes E a unicycle driven by eqs.
    (13), (14) (docs/model.md §4.1, §5.1), whatever the platform does, so the
    torch path is the solution of three ODEs: x_E, y_E, phi_E against R moving
    along the seam by its time law (docs/model.md §7.2).  Integrated with DOP853
    (rtol 1e-11) piecewise between the law's breaks (seam junctions, slowed arcs,
    dwells), where v_R or omega_R jump.  It holds while the arm is away from
    its singularity (no damping) and within reach.

    Parameters
    ----------
    scenario : Scenario
        Its seam, weld speed, start and manipulator gains are used.
    times : array_like
        Increasing times from 0 [s].

    Returns
    -------
    numpy.ndarray
        ``(len(times), 3)``: x_E [m], y_E [m], phi_E [rad].
    """
    times = np.asarray(times, dtype=float)
    pp, ps = _params(scenario, "plant"), _params(scenario, "sensor")
    pm = _params(scenario, "manipulator_controller")
    law = scenario.seam.time_law(ps["s_0"], ps["v_weld"], ps["omega_dwell"], ps["dwell_settle"])

    def rates(t, z):
        x_R, y_R, phi_R, _, v_R, omega_R, _ = scenario.seam.reference(ps["s_0"], ps["v_weld"], t,
                                                                      ps["omega_dwell"], ps["dwell_settle"])
        e = tracking.errors(x_R, y_R, phi_R, z[0], z[1], z[2])
        v_E, omega_E = tracking.torch_twist(*e, v_R, omega_R, pm["k_1"], pm["k_3"])
        return (v_E * math.cos(z[2]), v_E * math.sin(z[2]), omega_E)

    z = arm.world_torch(pp["x_P0"], pp["y_P0"], pp["phi_P0"], pp["theta_1_0"], pp["theta_2_0"], pp["theta_3_0"],
                        pp["l_1"], pp["l_2"], pp["l_3"])
    end = float(times[-1])
    cuts = [c for c in law.breaks() if 0.0 < c < end]     # where v_R or omega_R jump (§7.2)
    out = np.empty((len(times), 3))
    for a, b in zip([0.0] + cuts, cuts + [end]):
        sol = solve_ivp(rates, (a, b), z, method="DOP853", rtol=1e-11, atol=1e-13, dense_output=True)
        inside = (times >= a) & (times <= b)
        out[inside] = sol.sol(times[inside]).T
        z = sol.y[:, -1]
    return out


def deviation_from_continuous(scenario: Scenario, df: pd.DataFrame) -> dict:
    """How far a run's torch strays from the exact continuous closed loop (:func:`continuous_torch_path`).

    Measured at every recorded row while the reference moves (the summary's welding rows,
    :func:`weldcosim.results.welding_rows`): a run that goes on past the seam end has a step
    in which R stops there, which carries the torch past it by up to v_R·H: the end of the
    weld, not a tracking error (a run to the seam end ends on it, its last step shortened).

    Parameters
    ----------
    scenario : Scenario
        The scenario the run comes from (its seam, weld speed, start and gains).
    df : pandas.DataFrame
        The run (``time``, ``plant.x_E``, ``plant.y_E``; ``sensor.seam_end`` if recorded).

    Returns
    -------
    dict
        ``max_m`` [m] and ``time_s`` [s], where it is largest.
    """
    keep = welding_rows(df)
    t = df["time"].to_numpy()[keep]
    ref = continuous_torch_path(scenario, t)
    d = np.hypot(df["plant.x_E"].to_numpy()[keep] - ref[:, 0], df["plant.y_E"].to_numpy()[keep] - ref[:, 1])
    i = int(np.argmax(d))
    return {"max_m": float(d[i]), "time_s": float(t[i])}
