"""Tracking errors and the Lyapunov tracking law (eqs. 8, 13, 14), and the
manipulator law (corrected eqs. 16-18).

Angles in rad, lengths in m, speeds in m/s and rad/s.
"""
from __future__ import annotations

import math

from . import arm
from .platform import sinc

__all__ = ["wrap", "errors", "lyapunov", "torch_twist", "kanayama_twist", "error_rates", "relative_twist",
           "manipulator_law", "kanayama_law"]


def wrap(angle: float) -> float:
    """Wrap an angle to (-pi, pi].

    Parameters
    ----------
    angle : float
        [rad]

    Returns
    -------
    float
        The same direction in (-pi, pi] [rad].
    """
    a = math.fmod(angle + math.pi, 2.0 * math.pi)
    if a <= 0.0:
        a += 2.0 * math.pi
    return a - math.pi


def errors(x_R: float, y_R: float, phi_R: float, x_E: float, y_E: float,
           phi_E: float) -> tuple[float, float, float]:
    """Tracking errors in the E frame (eq. 8).

    Parameters
    ----------
    x_R, y_R : float
        Reference point R in the world [m].
    phi_R : float
        Seam heading at R [rad].
    x_E, y_E : float
        Torch tip E in the world [m].
    phi_E : float
        Heading of E [rad].

    Returns
    -------
    (e_1, e_2, e_3) : tuple of float
        Errors along and across E's heading [m], heading error wrapped to (-pi, pi] [rad].
    """
    dx, dy = x_R - x_E, y_R - y_E
    c, s = math.cos(phi_E), math.sin(phi_E)
    return c * dx + s * dy, -s * dx + c * dy, wrap(phi_R - phi_E)


def lyapunov(e_1: float, e_2: float, e_3: float) -> float:
    """V_0 = (e_1^2 + e_2^2 + e_3^2)/2 (corrected eq. 10; e_2 weighted by 1 m^-2).

    Parameters
    ----------
    e_1, e_2 : float
        Position errors [m].
    e_3 : float
        Heading error [rad].

    Returns
    -------
    float
        V_0 (m^2 and rad^2 added with unit weights).
    """
    return 0.5 * (e_1 * e_1 + e_2 * e_2 + e_3 * e_3)


def torch_twist(e_1: float, e_2: float, e_3: float, v_R: float, omega_R: float, k_1: float,
                k_3: float) -> tuple[float, float]:
    """Commanded torch twist of the Lyapunov tracking law (eqs. 13, 14).

    sin(e_3)/e_3 uses its series near 0.

    Parameters
    ----------
    e_1, e_2 : float
        Position errors [m].
    e_3 : float
        Heading error [rad].
    v_R : float
        Reference speed [m/s].
    omega_R : float
        Reference yaw rate [rad/s].
    k_1, k_3 : float
        Gains on e_1 and e_3 [1/s].

    Returns
    -------
    (v_E, omega_E) : tuple of float
        Torch speed [m/s] and yaw rate [rad/s].
    """
    v_E = v_R * math.cos(e_3) + k_1 * e_1
    omega_E = v_R * e_2 * sinc(e_3) + omega_R + k_3 * e_3
    return v_E, omega_E


def kanayama_twist(e_1: float, e_2: float, e_3: float, v_R: float, omega_R: float, k_1: float,
                   k_2: float, k_3: float) -> tuple[float, float]:
    """Commanded torch twist of Kanayama's law (docs/model.md §4.4).

    v_E = v_R cos e_3 + k_1 e_1,  omega_E = omega_R + v_R (k_2 e_2 + k_3 sin e_3).

    Parameters
    ----------
    e_1, e_2 : float
        Position errors [m].
    e_3 : float
        Heading error [rad].
    v_R : float
        Reference speed [m/s].
    omega_R : float
        Reference yaw rate [rad/s].
    k_1 : float
        Gain on e_1 [1/s].
    k_2 : float
        Gain on e_2 [1/m^2].
    k_3 : float
        Gain on sin e_3 [1/m].

    Returns
    -------
    (v_E, omega_E) : tuple of float
        Torch speed [m/s] and yaw rate [rad/s].
    """
    return v_R * math.cos(e_3) + k_1 * e_1, omega_R + v_R * (k_2 * e_2 + k_3 * math.sin(e_3))


def error_rates(e_1: float, e_2: float, e_3: float, v_R: float, omega_R: float, v_E: float,
                omega_E: float) -> tuple[float, float, float]:
    """Error dynamics of a unicycle-like E (docs/model.md §4.1).

    Parameters
    ----------
    e_1, e_2 : float
        Position errors [m].
    e_3 : float
        Heading error [rad].
    v_R : float
        Reference speed [m/s].
    omega_R : float
        Reference yaw rate [rad/s].
    v_E : float
        Torch speed [m/s].
    omega_E : float
        Torch yaw rate [rad/s].

    Returns
    -------
    (de_1, de_2, de_3) : tuple of float
        Error rates [m/s, m/s, rad/s].
    """
    return (omega_E * e_2 - v_E + v_R * math.cos(e_3),
            -omega_E * e_1 + v_R * math.sin(e_3),
            omega_R - omega_E)


def relative_twist(theta_1: float, theta_2: float, theta_3: float, v_E: float, omega_E: float,
                   v_P: float, omega_P: float, l_1: float, l_2: float,
                   l_3: float) -> tuple[float, float, float]:
    """Torch twist relative to the platform, in frame 1 (corrected eq. 17).

    The world twist (v_E along phi_E, omega_E) minus the platform's transport
    (v_P along x_1, omega_P x 1P_E).  phi_E - phi_P = psi - pi/2 comes from
    the joint angles alone.

    Parameters
    ----------
    theta_1, theta_2, theta_3 : float
        Joint angles [rad].
    v_E : float
        Torch speed along phi_E [m/s].
    omega_E : float
        Torch yaw rate [rad/s].
    v_P : float
        Platform forward speed [m/s].
    omega_P : float
        Platform yaw rate [rad/s].
    l_1, l_2, l_3 : float
        Link lengths [m].

    Returns
    -------
    (v_x, v_y, omega) : tuple of float
        Relative torch velocity in frame 1 [m/s] and yaw rate [rad/s].
    """
    x, y, psi = arm.forward(theta_1, theta_2, theta_3, l_1, l_2, l_3)
    beta = psi - 0.5 * math.pi
    return (v_E * math.cos(beta) - v_P + omega_P * y,
            v_E * math.sin(beta) - omega_P * x,
            omega_E - omega_P)


def manipulator_law(e_1: float, e_2: float, e_3: float, v_R: float, omega_R: float, theta_1: float,
                    theta_2: float, theta_3: float, v_P: float, omega_P: float, k_1: float, k_3: float,
                    l_1: float, l_2: float, l_3: float, det_J_min: float = 0.0,
                    lambda_max: float = 0.0, hold: float = 0.0) -> tuple[float, float, float, float, float, bool]:
    """The whole manipulator controller: errors -> (13, 14) -> (17) -> (18).

    Parameters
    ----------
    e_1, e_2 : float
        Position errors [m].
    e_3 : float
        Heading error [rad].
    v_R : float
        Reference speed [m/s].
    omega_R : float
        Reference yaw rate [rad/s].
    theta_1, theta_2, theta_3 : float
        Joint angles [rad].
    v_P : float
        Platform forward speed over the coming step (its command) [m/s].
    omega_P : float
        Platform yaw rate over the coming step (its command) [rad/s].
    k_1, k_3 : float
        Gains on e_1 and e_3 [1/s].
    l_1, l_2, l_3 : float
        Link lengths [m].
    det_J_min : float
        Below this |det J| [m^2] the damped inverse is used (0: never).
    lambda_max : float
        Damping at det J = 0 [m].
    hold : float
        How long the joint rates will be held [s]. 0: solve (17), (18) at the sample
        instant, as the paper; > 0: at the arm's pose predicted for the middle of the
        hold (docs/model.md §8.7), which cancels the hold's first-order error.

    Returns
    -------
    (dtheta_1, dtheta_2, dtheta_3, v_E, omega_E, damped) : tuple
        Joint rates [rad/s], the torch twist [m/s, rad/s] and whether damping was applied.
    """
    v_E, omega_E = torch_twist(e_1, e_2, e_3, v_R, omega_R, k_1, k_3)
    return _joint_rates_for(v_E, omega_E, theta_1, theta_2, theta_3, v_P, omega_P, l_1, l_2, l_3,
                            det_J_min, lambda_max, hold)


def _joint_rates_for(v_E, omega_E, theta_1, theta_2, theta_3, v_P, omega_P, l_1, l_2, l_3, det_J_min,
                     lambda_max, hold=0.0):
    # (17) then (18), shared by every manipulator law: only the torch twist differs
    v_x, v_y, w = relative_twist(theta_1, theta_2, theta_3, v_E, omega_E, v_P, omega_P, l_1, l_2, l_3)
    d1, d2, d3, damped = arm.joint_rates(theta_1, theta_2, theta_3, v_x, v_y, w,
                                         l_1, l_2, l_3, det_J_min, lambda_max)
    if hold > 0.0:
        # the same twist solved at the pose half-way through the hold (docs/model.md §8.7)
        m = 0.5 * hold
        t1, t2, t3 = theta_1 + d1 * m, theta_2 + d2 * m, theta_3 + d3 * m
        v_x, v_y, w = relative_twist(t1, t2, t3, v_E, omega_E, v_P, omega_P, l_1, l_2, l_3)
        d1, d2, d3, damped = arm.joint_rates(t1, t2, t3, v_x, v_y, w, l_1, l_2, l_3, det_J_min, lambda_max)
    return d1, d2, d3, v_E, omega_E, damped


def kanayama_law(e_1: float, e_2: float, e_3: float, v_R: float, omega_R: float, theta_1: float,
                 theta_2: float, theta_3: float, v_P: float, omega_P: float, k_1: float, k_2: float, k_3: float,
                 l_1: float, l_2: float, l_3: float, det_J_min: float = 0.0,
                 lambda_max: float = 0.0, hold: float = 0.0) -> tuple[float, float, float, float, float, bool]:
    """The Kanayama manipulator controller: errors -> Kanayama's twist -> (17) -> (18).

    Parameters
    ----------
    e_1, e_2 : float
        Position errors [m].
    e_3 : float
        Heading error [rad].
    v_R : float
        Reference speed [m/s].
    omega_R : float
        Reference yaw rate [rad/s].
    theta_1, theta_2, theta_3 : float
        Joint angles [rad].
    v_P : float
        Platform forward speed over the coming step (its command) [m/s].
    omega_P : float
        Platform yaw rate over the coming step (its command) [rad/s].
    k_1 : float
        Gain on e_1 [1/s].
    k_2 : float
        Gain on e_2 [1/m^2].
    k_3 : float
        Gain on sin e_3 [1/m].
    l_1, l_2, l_3 : float
        Link lengths [m].
    det_J_min : float
        Below this |det J| [m^2] the damped inverse is used (0: never).
    lambda_max : float
        Damping at det J = 0 [m].
    hold : float
        How long the joint rates will be held [s]. 0: solve (17), (18) at the sample
        instant, as the paper; > 0: at the arm's pose predicted for the middle of the
        hold (docs/model.md §8.7), which cancels the hold's first-order error.

    Returns
    -------
    (dtheta_1, dtheta_2, dtheta_3, v_E, omega_E, damped) : tuple
        Joint rates [rad/s], the torch twist [m/s, rad/s] and whether damping was applied.
    """
    v_E, omega_E = kanayama_twist(e_1, e_2, e_3, v_R, omega_R, k_1, k_2, k_3)
    return _joint_rates_for(v_E, omega_E, theta_1, theta_2, theta_3, v_P, omega_P, l_1, l_2, l_3,
                            det_J_min, lambda_max, hold)
