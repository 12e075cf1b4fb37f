"""Tracking errors and the Lyapunov tracking law (eqs. 8, 13, 14), and the
manipulator law (corrected eqs. 16-18).

Angles in rad, lengths in m, speeds in m/s and rad/s.
"""
from __future__ import annotations

import math

from . import arm
from .platform import sinc


def wrap(angle):
    """Wrap an angle to (-pi, pi]."""
    a = math.fmod(angle + math.pi, 2.0 * math.pi)
    if a <= 0.0:
        a += 2.0 * math.pi
    return a - math.pi


def errors(x_R, y_R, phi_R, x_E, y_E, phi_E):
    """Tracking errors (e_1, e_2 [m], e_3 [rad]) in the E frame (eq. 8)."""
    dx, dy = x_R - x_E, y_R - y_E
    c, s = math.cos(phi_E), math.sin(phi_E)
    return c * dx + s * dy, -s * dx + c * dy, wrap(phi_R - phi_E)


def lyapunov(e_1, e_2, e_3):
    """V_0 = (e_1^2 + e_2^2 + e_3^2)/2 (corrected eq. 10; e_2 weighted by 1 m^-2)."""
    return 0.5 * (e_1 * e_1 + e_2 * e_2 + e_3 * e_3)


def torch_twist(e_1, e_2, e_3, v_R, omega_R, k_1, k_3):
    """Commanded torch twist (v_E [m/s], omega_E [rad/s]) (eqs. 13, 14).

    sin(e_3)/e_3 uses its series near 0.
    """
    v_E = v_R * math.cos(e_3) + k_1 * e_1
    omega_E = v_R * e_2 * sinc(e_3) + omega_R + k_3 * e_3
    return v_E, omega_E


def error_rates(e_1, e_2, e_3, v_R, omega_R, v_E, omega_E):
    """Error dynamics of a unicycle-like E (docs/model.md §4.1)."""
    return (omega_E * e_2 - v_E + v_R * math.cos(e_3),
            -omega_E * e_1 + v_R * math.sin(e_3),
            omega_R - omega_E)


def relative_twist(theta_1, theta_2, theta_3, v_E, omega_E, v_P, omega_P,
                   l_1, l_2, l_3):
    """Torch twist relative to the platform, in frame 1 (corrected eq. 17).

    The world twist (v_E along phi_E, omega_E) minus the platform's transport
    (v_P along x_1, omega_P x 1P_E).  phi_E - phi_P = psi - pi/2 comes from
    the joint angles alone.
    """
    x, y, psi = arm.forward(theta_1, theta_2, theta_3, l_1, l_2, l_3)
    beta = psi - 0.5 * math.pi
    return (v_E * math.cos(beta) - v_P + omega_P * y,
            v_E * math.sin(beta) - omega_P * x,
            omega_E - omega_P)


def manipulator_law(e_1, e_2, e_3, v_R, omega_R, theta_1, theta_2, theta_3,
                    v_P, omega_P, k_1, k_3, l_1, l_2, l_3,
                    det_J_min=0.0, lambda_max=0.0):
    """The whole manipulator controller: errors -> (13, 14) -> (17) -> (18).

    Returns
    -------
    (dtheta_1, dtheta_2, dtheta_3, v_E, omega_E, damped) : tuple
    """
    v_E, omega_E = torch_twist(e_1, e_2, e_3, v_R, omega_R, k_1, k_3)
    v_x, v_y, w = relative_twist(theta_1, theta_2, theta_3, v_E, omega_E,
                                 v_P, omega_P, l_1, l_2, l_3)
    d1, d2, d3, damped = arm.joint_rates(theta_1, theta_2, theta_3, v_x, v_y, w,
                                         l_1, l_2, l_3, det_J_min, lambda_max)
    return d1, d2, d3, v_E, omega_E, damped
