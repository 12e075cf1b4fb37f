"""A monolithic simulation of the same laws: pure modules, one loop, no FMI.

The reference the co-simulation is checked against.  Each step of length h
does what one Gauss-Seidel macro step does (docs/model.md §8.1): the sensor
reads the torch pose, the platform controller pairs the realised twist with
the previous step's joint rates, the manipulator controller feeds forward the
twist the platform will apply, and the plant integrates exactly with those
commands held.  As h -> 0 this converges to the continuous closed loop, so a
small h gives the reference solution.
"""
from __future__ import annotations

import importlib
import math
from types import ModuleType
from typing import TYPE_CHECKING, Any, Sequence, TypedDict

import numpy as np
import pandas as pd
from scipy.integrate import solve_ivp

from . import compiled, contract
from .laws import arm, placement, platform, platform_modes, timing, tracking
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


def _laws(scenario: Scenario, pc: dict) -> tuple[tuple[ModuleType, ...], Any, dict]:
    """The laws the loop runs, the seam and what the platform controller's parameters derive, for them.

    The compiled copy of the laws where there is one (the FMUs' own, bit-identical to the Python laws:
    :mod:`weldcosim.compiled`), else the Python laws. The plan is the one the scenario's loader made
    (the Python planner caches it), taken into the compiled class that the step reads."""
    derived = contract.ROLES["platform_controller"].check(pc)
    package = compiled.laws()
    if package is None:
        return (arm, platform, platform_modes, timing, tracking), scenario.seam, derived
    laws = tuple(importlib.import_module(f"{package.__name__}.{m}")
                 for m in ("arm", "platform", "platform_modes", "timing", "tracking", "seam", "plan"))
    seam, plan = laws[5].Seam.from_json(scenario.seam.to_json()), derived.get("plan")
    if isinstance(plan, placement.ProgressPlan):
        derived = {**derived, "plan": laws[6].ProgressPlan(plan.s, plan.gamma, plan.r, plan.psi, plan.points,
                                                           plan.clearance, seam, plan.l_3)}
    elif isinstance(plan, placement.Plan):
        derived = {**derived, "plan": laws[6].Plan(plan.s, plan.gamma, plan.r, plan.psi, plan.points,
                                                   plan.clearance)}
    return laws[:5], seam, derived


class _Last(TypedDict):
    """The outputs of the last macro step (what a Jacobi unit reads)."""
    torch: tuple[float, float, float]
    th: tuple[float, float, float]
    real: tuple[float, float]
    sensed: tuple[float, float, float, float, float]
    cmd: tuple[float, float]
    prog: list[float]           # the sensor's sigma_R, dsigma_R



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
    jacobi = scheme == "jacobi"
    stop = scenario.stop if stop is None else stop
    pp, ps = _params(scenario, "plant"), _params(scenario, "sensor")
    pm, pc = _params(scenario, "manipulator_controller"), _params(scenario, "platform_controller")
    (arm, platform, platform_modes, timing, tracking), seam, derived = _laws(scenario, pc)
    l1, l2, l3, b, r = pp["l_1"], pp["l_2"], pp["l_3"], pp["b"], pp["r"]
    v_weld, s_0, w_d, t_d = ps["v_weld"], ps["s_0"], ps["omega_dwell"], ps["dwell_settle"]
    mode, PlatformInputs, undelayed = (platform_modes.MODES[pc["mode"]], platform_modes.PlatformInputs,
                                       platform_modes.undelayed)
    x, y, phi = pp["x_P0"], pp["y_P0"], pp["phi_P0"]
    th = (pp["theta_1_0"], pp["theta_2_0"], pp["theta_3_0"])
    real = (0.0, 0.0)                       # twist realised over the last step
    d_prev = (0.0, 0.0, 0.0)                # joint rates of the last step
    held = (0.0, 0.0)                       # wheel commands of the last step (at rest before the start)
    last: _Last = {"torch": (0.0, 0.0, 0.0), "th": th, "real": real,   # Jacobi: every output of the last
                   "sensed": (0.0, 0.0, 0.0, 0.0, 0.0), "cmd": (0.0, 0.0),
                   "prog": [0.0, 0.0]}   # macro step (read from step 1 on)
    past: tuple[Any, ...] = ()              # Jacobi: the manipulator controller's memory
    plan: tuple[Any, ...] | None = None                             # what the last step was planned with (§8.8)
    older: tuple[Any, ...] | None = None                            # ... and the step before (§8.9)

    def law(v_R, omega_R):
        return tracking.torch_law(v_R, omega_R, pm["k_1"], pm["k_3"])
    # as the master: enough steps to reach stop (a stop within 1e-4 of a step of a boundary is that
    # boundary), the last one ending exactly at it, so a run to the seam end ends on it (R stops there)
    n = int(math.ceil(stop / h - 1e-4))
    h_last = max(stop - (n - 1) * h, 1e-4 * h)
    every = max(1, int(round(record_interval / h)))
    rec = np.empty((n // every + 1, len(COLUMNS) + 1))
    k_rec = 0
    for k in range(n + 1):
        # as the master: outputs at the end of step k-1, t_k + h_k; dt: that step, which the units take
        # as their last step (the FMUs' doStep size)
        dt = h if k < n else h_last
        t = (k - 1) * h + dt if k else 0.0
        torch = arm.world_torch(x, y, phi, *th, l1, l2, l3)
        # what each unit reads: this step's outputs (Gauss-Seidel, and the start) or the last's (Jacobi)
        seen_torch, seen_th, seen_real = (last["torch"], last["th"], last["real"]) if jacobi and k else (torch, th, real)
        x_R, y_R, phi_R, s_R, v_R, omega_R, _, *prog = timing.sensed(seam, s_0, v_weld, t, w_d, t_d)
        sensed = (*tracking.errors(x_R, y_R, phi_R, *seen_torch), v_R, omega_R)
        seen_sensed, seen_prog = (last["sensed"], last["prog"]) if jacobi and k else (sensed, prog)
        u = PlatformInputs(seen_th[0], seen_th[1], d_prev[0], d_prev[1], *seen_real, seen_th[2], seen_sensed[2],
                           seen_sensed[4], *seen_prog)
        jacobi_law = jacobi and k and pc["coupling"] == "jacobi"
        if jacobi_law:
            u = undelayed(u, d_prev[2], real, dt)
        v_cmd, w_cmd = mode.law(t, u, pc, derived)
        if mode.smooth:
            v_cmd, w_cmd = platform.smooth_twist(v_cmd, w_cmd, *held, pc["wheel_accel_max"] * dt, pc["b"], pc["r"])
        seen_cmd = last["cmd"] if jacobi and k else (v_cmd, w_cmd)
        # under Jacobi the platform controller's wheels apply its last command (§8.9)
        cmd = last["cmd"] if jacobi_law else (v_cmd, w_cmd)
        w_r, w_l = platform.wheel_speeds(*cmd, pc["b"], pc["r"])
        # the first hold is h itself (the FMU's hold_0, the scenario's run.step, is h when it runs at it)
        hold = tracking.hold_for(pm["step_exact"], pm["midpoint_hold"], dt if k else 0.0, h)
        e, th_now = tracking.present(pm["coupling"] if jacobi else "gauss-seidel", *seen_sensed, seen_th, past,
                                     dt if k else 0.0, l1, l2, l3)
        start = None
        if pm["step_exact"] and not jacobi:     # a junction inside the last step (§8.8)
            start = tracking.junction_start(*e, *seen_sensed[3:], plan, law, max(pm["k_1"], pm["k_3"]))
        elif pm["step_exact"] and pm["coupling"] == "jacobi":     # ... inside the step before, read late (§8.9)
            start = tracking.delayed_junction_start(*e, *seen_sensed[3:], (plan, older), law,
                                                    max(pm["k_1"], pm["k_3"]))
        d = tracking.manipulator_law(*e, *seen_sensed[3:], *th_now, *seen_cmd, pm["k_1"], pm["k_3"], l1, l2, l3,
                                     pm["det_J_min"], pm["lambda_max"], hold, pm["step_exact"], start)[:3]
        plan, older = (*(start or e), *seen_sensed[3:], hold), plan
        if k % every == 0:
            rec[k_rec] = (t, x, y, phi, *th, torch[0], torch[1], x_R, y_R, *sensed[:3], s_R, w_r, w_l)
            k_rec += 1
        if k == n:
            break
        last = {"torch": torch, "th": th, "real": real, "sensed": sensed, "cmd": (v_cmd, w_cmd), "prog": prog}
        if jacobi:          # what the manipulator controller held and was given, newest first (§8.9)
            past = ((d, seen_cmd),) + past[:1]
        # plant step with the commands held
        real = platform.twist(w_r, w_l, b, r)
        hk = h if k + 1 < n else h_last
        x, y, phi = platform.unicycle_step(x, y, phi, *real, hk)
        th = (th[0] + d[0] * hk, th[1] + d[1] * hk, th[2] + d[2] * hk)     # as the plant, no generator
        d_prev = d
        held = platform.wheel_speeds(v_cmd, w_cmd, pc["b"], pc["r"]) if jacobi_law else (w_r, w_l)
    return pd.DataFrame(rec[:k_rec], columns=("time",) + COLUMNS)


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
