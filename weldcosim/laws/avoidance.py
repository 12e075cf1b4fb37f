"""Case 2 platform law: keep the arm away from the singularity (docs/model.md §6.2).

The paper's eqs. (23)/(24) are ill-posed (an algebraic loop with gain -1);
the corrected law follows the absolute velocity of the wrist J3 plus a
compensation velocity along the direction to J3:

    V_P,d = V_J3,abs + s v_Comp u,    u = 1P_J3 / |1P_J3|
    s = sat((pi/2 - theta_2) / delta)  (delta = 0 gives the paper's relay)
    v_P = V_d,x,   omega_P = k_phi * alpha,   alpha = atan2(V_d,y, V_d,x) in (-pi/2, pi/2]

so that dR/dt = -s v_Comp and R is driven toward R(theta_2 = pi/2).
"""
from __future__ import annotations

import math

from . import arm


def compensation_speed(theta_2, theta_saf, v_comp_in, v_comp_out):
    """v_Comp [m/s]: v_comp_in inside [theta_saf, pi - theta_saf], v_comp_out outside."""
    if theta_saf <= theta_2 <= math.pi - theta_saf:
        return v_comp_in
    return v_comp_out


def switch(theta_2, delta):
    """Sign rule s(theta_2): +1 stretched (theta_2 < pi/2), -1 folded; linear in a
    boundary layer of half-width delta [rad] around pi/2."""
    u = 0.5 * math.pi - theta_2
    if delta <= 0.0:
        return (u > 0.0) - (u < 0.0)
    return max(-1.0, min(1.0, u / delta))


def wrist_absolute_velocity(theta_1, theta_2, dtheta_1, dtheta_2, v_P, omega_P, l_1, l_2):
    """Absolute velocity of J3 expressed in frame 1 [m/s]: platform transport
    (v_P along x_1 plus omega_P x 1P_J3) plus the arm's relative velocity."""
    x, y = arm.wrist(theta_1, theta_2, l_1, l_2)
    vx, vy = arm.wrist_velocity(theta_1, theta_2, dtheta_1, dtheta_2, l_1, l_2)
    return v_P - omega_P * y + vx, omega_P * x + vy


def platform_twist(theta_1, theta_2, dtheta_1, dtheta_2, v_P, omega_P,
                   l_1, l_2, theta_saf, v_comp_in, v_comp_out, k_phi, delta):
    """Commanded platform twist (v_P [m/s], omega_P [rad/s]) of the Case 2 law.

    ``v_P, omega_P`` are the twist the platform realised while the arm moved
    with ``dtheta``: together they give J3's absolute velocity.
    """
    vjx, vjy = wrist_absolute_velocity(theta_1, theta_2, dtheta_1, dtheta_2,
                                       v_P, omega_P, l_1, l_2)
    x, y = arm.wrist(theta_1, theta_2, l_1, l_2)
    R = math.hypot(x, y)
    gain = switch(theta_2, delta) * compensation_speed(theta_2, theta_saf,
                                                      v_comp_in, v_comp_out) / R
    vdx, vdy = vjx + gain * x, vjy + gain * y
    if vdx == 0.0 and vdy == 0.0:
        return 0.0, 0.0
    alpha = math.atan2(vdy, vdx)
    # reversing is allowed: steer toward the nearer of +/- the desired direction
    if alpha > 0.5 * math.pi:
        alpha -= math.pi
    elif alpha <= -0.5 * math.pi:
        alpha += math.pi
    return vdx, k_phi * alpha


def reach(theta_2, l_1, l_2):
    """R = |J1 J3| (eq. 19) [m]."""
    return math.sqrt(l_1 * l_1 + l_2 * l_2 + 2.0 * l_1 * l_2 * math.cos(theta_2))
