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

__all__ = ["compensation_speed", "switch", "wrist_absolute_velocity", "platform_twist", "steer", "reach",
           "swing_about_tip", "slow_heading"]


def compensation_speed(theta_2: float, theta_saf: float, v_comp_in: float, v_comp_out: float) -> float:
    """The compensation speed v_Comp: v_comp_in inside [theta_saf, pi - theta_saf], v_comp_out outside.

    Parameters
    ----------
    theta_2 : float
        Joint 2 angle [rad].
    theta_saf : float
        Half-width of the unsafe bands at 0 and pi [rad].
    v_comp_in, v_comp_out : float
        Compensation speed inside and outside the safe band [m/s].

    Returns
    -------
    float
        v_Comp [m/s].
    """
    if theta_saf <= theta_2 <= math.pi - theta_saf:
        return v_comp_in
    return v_comp_out


def switch(theta_2: float, delta: float) -> float:
    """Sign rule s(theta_2): +1 stretched (theta_2 < pi/2), -1 folded, linear in a boundary layer.

    Parameters
    ----------
    theta_2 : float
        Joint 2 angle [rad].
    delta : float
        Half-width of the boundary layer around pi/2 [rad]; 0 or less gives the relay.

    Returns
    -------
    float
        s in [-1, 1] (an int -1, 0 or 1 for the relay).
    """
    u = 0.5 * math.pi - theta_2
    if delta <= 0.0:
        return (u > 0.0) - (u < 0.0)
    return max(-1.0, min(1.0, u / delta))


def wrist_absolute_velocity(theta_1: float, theta_2: float, dtheta_1: float, dtheta_2: float,
                            v_P: float, omega_P: float, l_1: float, l_2: float) -> tuple[float, float]:
    """Absolute velocity of J3 expressed in frame 1.

    The platform transport (v_P along x_1 plus omega_P x 1P_J3) plus the arm's
    relative velocity.

    Parameters
    ----------
    theta_1, theta_2 : float
        Joint 1 and joint 2 angles [rad].
    dtheta_1, dtheta_2 : float
        Joint 1 and joint 2 rates [rad/s].
    v_P : float
        Platform forward speed [m/s].
    omega_P : float
        Platform yaw rate [rad/s].
    l_1, l_2 : float
        Lengths of links 1 and 2 [m].

    Returns
    -------
    (v_x, v_y) : tuple of float
        Absolute wrist velocity in frame 1 [m/s].
    """
    x, y = arm.wrist(theta_1, theta_2, l_1, l_2)
    vx, vy = arm.wrist_velocity(theta_1, theta_2, dtheta_1, dtheta_2, l_1, l_2)
    return v_P - omega_P * y + vx, omega_P * x + vy


def platform_twist(theta_1: float, theta_2: float, dtheta_1: float, dtheta_2: float, v_P: float,
                   omega_P: float, l_1: float, l_2: float, theta_saf: float, v_comp_in: float,
                   v_comp_out: float, k_phi: float, delta: float,
                   swing: tuple[float, float] = (0.0, 0.0), v_heading_min: float = 0.0) -> tuple[float, float]:
    """Commanded platform twist of the Case 2 law.

    ``v_P, omega_P`` are the twist the platform realised while the arm moved
    with ``dtheta``: together they give J3's absolute velocity.

    Parameters
    ----------
    theta_1, theta_2 : float
        Joint 1 and joint 2 angles [rad].
    dtheta_1, dtheta_2 : float
        Joint 1 and joint 2 rates applied over the last step [rad/s].
    v_P : float
        Platform forward speed realised over the last step [m/s].
    omega_P : float
        Platform yaw rate realised over the last step [rad/s].
    l_1, l_2 : float
        Lengths of links 1 and 2 [m].
    theta_saf : float
        The safe band of theta_2 is [theta_saf, pi - theta_saf] [rad].
    v_comp_in, v_comp_out : float
        Compensation speed inside and outside the safe band [m/s].
    k_phi : float
        Heading gain [1/s].
    delta : float
        Half-width of the sign rule's boundary layer [rad].
    swing : (float, float)
        The part of J3's velocity the platform leaves to the arm, in frame 1 [m/s]
        (:func:`swing_about_tip`; docs/model.md §7.2).
    v_heading_min : float
        Below this desired speed the heading loop's gain falls in proportion (:func:`steer`) [m/s].

    Returns
    -------
    (v_P, omega_P) : tuple of float
        Commanded forward speed [m/s] and yaw rate [rad/s].
    """
    vjx, vjy = wrist_absolute_velocity(theta_1, theta_2, dtheta_1, dtheta_2,
                                       v_P, omega_P, l_1, l_2)
    x, y = arm.wrist(theta_1, theta_2, l_1, l_2)
    R = math.hypot(x, y)
    gain = switch(theta_2, delta) * compensation_speed(theta_2, theta_saf,
                                                      v_comp_in, v_comp_out) / R
    return steer(vjx + gain * x - swing[0], vjy + gain * y - swing[1], k_phi, v_heading_min)


def swing_about_tip(theta_1: float, theta_2: float, theta_3: float, omega_R: float, omega_follow: float,
                    l_3: float) -> tuple[float, float]:
    """J3's velocity from the torch's turn about its tip beyond omega_follow, in frame 1 (docs/model.md §7.2).

    At a corner the torch turns on the spot and J3 circles the tip at l_3·omega_R: a
    platform that copied it would chase a direction turning with the torch (and may
    settle driving backwards).  The part of the turn beyond ``omega_follow`` is left to
    the arm: it is subtracted from J3's velocity; 0 for |omega_R| <= omega_follow.

    Parameters
    ----------
    theta_1, theta_2, theta_3 : float
        Joint angles [rad].
    omega_R : float
        Reference yaw rate [rad/s].
    omega_follow : float
        Largest turn rate the platform follows J3 through [rad/s].
    l_3 : float
        Length of link 3 [m].

    Returns
    -------
    (vx, vy) : tuple of float
        [m/s] in frame 1.
    """
    excess = omega_R - max(-omega_follow, min(omega_follow, omega_R))
    if excess == 0.0:
        return 0.0, 0.0
    a = theta_1 + theta_2 + theta_3
    # J3 - E = -l_3 (cos a, sin a); omega x (J3 - E) = omega l_3 (sin a, -cos a)
    return excess * l_3 * math.sin(a), -excess * l_3 * math.cos(a)


def steer(vdx: float, vdy: float, k_phi: float, v_heading_min: float = 0.0) -> tuple[float, float]:
    """The platform twist toward a desired velocity: its forward part, and a heading loop.

    Reversing is allowed: the platform steers toward the nearer of +/- the desired direction.
    Below ``v_heading_min`` the heading gain falls with the desired speed: a platform asked
    to stand (the torch dwells at a corner) does not turn toward a direction it will not
    travel (docs/model.md §7.2).

    Parameters
    ----------
    vdx, vdy : float
        Desired platform velocity in frame 1 [m/s].
    k_phi : float
        Heading gain [1/s].
    v_heading_min : float
        Desired speed below which the heading gain is k_phi·speed/v_heading_min [m/s]; 0: none.

    Returns
    -------
    (v_P, omega_P) : tuple of float
        v_P = vdx [m/s], omega_P = k_phi alpha [rad/s], alpha in (-pi/2, pi/2].
    """
    if vdx == 0.0 and vdy == 0.0:
        return 0.0, 0.0
    alpha = math.atan2(vdy, vdx)
    if alpha > 0.5 * math.pi:
        alpha -= math.pi
    elif alpha <= -0.5 * math.pi:
        alpha += math.pi
    return vdx, k_phi * alpha * slow_heading(vdx, vdy, v_heading_min)


def slow_heading(vdx: float, vdy: float, v_heading_min: float) -> float:
    """The heading gain's factor at a desired speed: min(1, |v_d|/v_heading_min), 1 when v_heading_min = 0.

    Parameters
    ----------
    vdx, vdy : float
        Desired platform velocity [m/s].
    v_heading_min : float
        [m/s].

    Returns
    -------
    float
    """
    if v_heading_min <= 0.0:
        return 1.0
    speed = math.hypot(vdx, vdy)
    return 1.0 if speed >= v_heading_min else speed / v_heading_min


def reach(theta_2: float, l_1: float, l_2: float) -> float:
    """Distance R = |J1 J3| from joint 1 to the wrist (eq. 19).

    Parameters
    ----------
    theta_2 : float
        Joint 2 angle [rad].
    l_1, l_2 : float
        Lengths of links 1 and 2 [m].

    Returns
    -------
    float
        R [m].
    """
    return math.sqrt(l_1 * l_1 + l_2 * l_2 + 2.0 * l_1 * l_2 * math.cos(theta_2))
