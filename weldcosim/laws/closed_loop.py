"""The closed loop of the four laws in one loop, no FMI: the monolithic reference (docs/model.md §8.1, §8.4).

Each step of length h does what one macro step of the co-simulation does, under Gauss-Seidel or under
Jacobi (every unit reads the last macro step's outputs). :func:`weldcosim.monolithic.simulate` wraps it
(parameters, recording as a table); it is here, with the laws, so that it runs compiled with them
(:mod:`weldcosim.compiled`): the same results, a cheaper step.
"""
from __future__ import annotations

import math
from typing import Any, Mapping

from . import arm, platform, timing, tracking
from .platform_modes import MODES, PlatformInputs, undelayed
from .seam import Seam

__all__ = ["run"]


def run(seam: Seam, pp: Mapping[str, Any], ps: Mapping[str, Any], pm: Mapping[str, Any], pc: Mapping[str, Any],
        derived: Mapping[str, Any], h: float, stop: float, every: int, jacobi: bool) -> list[tuple]:
    """The closed loop from the start to ``stop``, every ``every``-th step recorded.

    Parameters
    ----------
    seam : Seam
        The seam.
    pp, ps, pm, pc : mapping
        Every parameter of the plant, the sensor, the manipulator controller and the platform
        controller by name (SI units, the defaults filled in).
    derived : mapping
        What the platform controller's parameters derive (``parameters.check_platform_controller``).
    h : float
        Step [s].
    stop : float
        Stop time [s]: as the master, enough steps to reach it, the last one ending exactly at it.
    every : int
        Steps between recorded rows (>= 1).
    jacobi : bool
        Every unit reads the last macro step's outputs (else Gauss-Seidel).

    Returns
    -------
    list of tuple
        A row per recorded step: t, x_P, y_P, phi_P, theta_1..3, x_E, y_E, x_R, y_R, e_1..3, s_R,
        omega_rW, omega_lW (SI units).
    """
    l1: float = pp["l_1"]
    l2: float = pp["l_2"]
    l3: float = pp["l_3"]
    b: float = pp["b"]
    r: float = pp["r"]
    v_weld: float = ps["v_weld"]
    s_0: float = ps["s_0"]
    w_d: float = ps["omega_dwell"]
    t_d: float = ps["dwell_settle"]
    k_1: float = pm["k_1"]
    k_3: float = pm["k_3"]
    step_exact: bool = pm["step_exact"]
    mode = MODES[pc["mode"]]
    x: float = pp["x_P0"]
    y: float = pp["y_P0"]
    phi: float = pp["phi_P0"]
    th: tuple[float, float, float] = (pp["theta_1_0"], pp["theta_2_0"], pp["theta_3_0"])
    real: tuple[float, float] = (0.0, 0.0)          # twist realised over the last step
    d_prev: tuple[float, float, float] = (0.0, 0.0, 0.0)    # joint rates of the last step
    held: tuple[float, float] = (0.0, 0.0)          # wheel commands of the last step (at rest before the start)
    # Jacobi: every output of the last macro step (read from step 1 on)
    last_torch: tuple[float, float, float] = (0.0, 0.0, 0.0)
    last_th = th
    last_real = real
    last_sensed: tuple[float, float, float, float, float] = (0.0, 0.0, 0.0, 0.0, 0.0)
    last_cmd: tuple[float, float] = (0.0, 0.0)
    last_prog: list[float] = [0.0, 0.0]           # the sensor's sigma_R, dsigma_R
    past: tuple = ()                              # Jacobi: the manipulator controller's memory
    plan: tuple | None = None                     # what the last step was planned with (§8.8)
    older: tuple | None = None                    # ... and the step before (§8.9)

    def law(v_R: float, omega_R: float) -> tracking.Twist:
        return tracking.torch_law(v_R, omega_R, k_1, k_3)
    n = int(math.ceil(stop / h - 1e-4))
    h_last = max(stop - (n - 1) * h, 1e-4 * h)
    rows: list[tuple] = []
    for k in range(n + 1):
        # as the master: outputs at the end of step k-1, t_k + h_k; dt: that step, which the units take
        # as their last step (the FMUs' doStep size)
        dt = h if k < n else h_last
        t = (k - 1) * h + dt if k else 0.0
        torch = arm.world_torch(x, y, phi, th[0], th[1], th[2], l1, l2, l3)
        # what each unit reads: this step's outputs (Gauss-Seidel, and the start) or the last's (Jacobi)
        late = jacobi and k > 0
        seen_torch, seen_th, seen_real = (last_torch, last_th, last_real) if late else (torch, th, real)
        x_R, y_R, phi_R, s_R, v_R, omega_R, _, sigma_R, dsigma_R = timing.sensed(seam, s_0, v_weld, t, w_d, t_d)
        prog = [sigma_R, dsigma_R]
        e_now = tracking.errors(x_R, y_R, phi_R, seen_torch[0], seen_torch[1], seen_torch[2])
        sensed = (e_now[0], e_now[1], e_now[2], v_R, omega_R)
        seen_sensed, seen_prog = (last_sensed, last_prog) if late else (sensed, prog)
        u = PlatformInputs(seen_th[0], seen_th[1], d_prev[0], d_prev[1], seen_real[0], seen_real[1], seen_th[2],
                           seen_sensed[2], seen_sensed[4], seen_prog[0], seen_prog[1])
        jacobi_law = late and pc["coupling"] == "jacobi"
        if jacobi_law:
            u = undelayed(u, d_prev[2], real, dt)
        v_cmd, w_cmd = mode.law(t, u, pc, derived)
        if mode.smooth:
            v_cmd, w_cmd = platform.smooth_twist(v_cmd, w_cmd, held[0], held[1], pc["wheel_accel_max"] * dt,
                                                 pc["b"], pc["r"])
        seen_cmd = last_cmd if late else (v_cmd, w_cmd)
        # under Jacobi the platform controller's wheels apply its last command (§8.9)
        cmd = last_cmd if jacobi_law else (v_cmd, w_cmd)
        w_r, w_l = platform.wheel_speeds(cmd[0], cmd[1], pc["b"], pc["r"])
        # the first hold is h itself (the FMU's hold_0, the scenario's run.step, is h when it runs at it)
        hold = tracking.hold_for(step_exact, pm["midpoint_hold"], dt if k else 0.0, h)
        e, th_now = tracking.present(pm["coupling"] if jacobi else "gauss-seidel", seen_sensed[0], seen_sensed[1],
                                     seen_sensed[2], seen_sensed[3], seen_sensed[4], seen_th, past,
                                     dt if k else 0.0, l1, l2, l3)
        v_R_seen, omega_R_seen = seen_sensed[3], seen_sensed[4]
        start: tuple[float, float, float] | None = None
        if step_exact and not jacobi:     # a junction inside the last step (§8.8)
            start = tracking.junction_start(e[0], e[1], e[2], v_R_seen, omega_R_seen, plan, law, max(k_1, k_3))
        elif step_exact and pm["coupling"] == "jacobi":     # ... inside the step before, read late (§8.9)
            start = tracking.delayed_junction_start(e[0], e[1], e[2], v_R_seen, omega_R_seen, (plan, older), law,
                                                    max(k_1, k_3))
        out = tracking.manipulator_law(e[0], e[1], e[2], v_R_seen, omega_R_seen, th_now[0], th_now[1], th_now[2],
                                       seen_cmd[0], seen_cmd[1], k_1, k_3, l1, l2, l3, pm["det_J_min"],
                                       pm["lambda_max"], hold, step_exact, start)
        d = (out[0], out[1], out[2])
        base = start if start is not None else e
        older = plan
        plan = (base[0], base[1], base[2], v_R_seen, omega_R_seen, hold)
        if k % every == 0:
            rows.append((t, x, y, phi, th[0], th[1], th[2], torch[0], torch[1], x_R, y_R, sensed[0], sensed[1],
                         sensed[2], s_R, w_r, w_l))
        if k == n:
            break
        last_torch, last_th, last_real, last_sensed, last_cmd, last_prog = torch, th, real, sensed, (v_cmd, w_cmd), prog
        if jacobi:          # what the manipulator controller held and was given, newest first (§8.9)
            past = ((d, seen_cmd),) + past[:1]
        # plant step with the commands held
        real = platform.twist(w_r, w_l, b, r)
        hk = h if k + 1 < n else h_last
        x, y, phi = platform.unicycle_step(x, y, phi, real[0], real[1], hk)
        th = (th[0] + d[0] * hk, th[1] + d[1] * hk, th[2] + d[2] * hk)     # as the plant, no generator
        d_prev = d
        held = platform.wheel_speeds(v_cmd, w_cmd, pc["b"], pc["r"]) if jacobi_law else (w_r, w_l)
    return rows
