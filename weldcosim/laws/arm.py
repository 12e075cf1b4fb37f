"""Kinematics of the planar three-link arm (paper eqs. 1-5, corrected).

Conventions (docs/model.md §1): frame 1 sits at joint 1 = platform centre,
x1 along the platform heading; theta_1 is measured from x1, theta_2 and
theta_3 are relative; the torch points along psi = theta_1+theta_2+theta_3.
All lengths in m, angles in rad.
"""
from __future__ import annotations

import math

__all__ = ["UnreachableError", "forward", "world_torch", "wrist", "jacobian", "det_jacobian", "inverse",
           "joint_rates", "wrist_velocity"]


class UnreachableError(ValueError):
    """Raised when inverse kinematics has no solution."""


def forward(theta_1: float, theta_2: float, theta_3: float,
            l_1: float, l_2: float, l_3: float) -> tuple[float, float, float]:
    """Torch pose in frame 1 (eq. 1).

    Parameters
    ----------
    theta_1 : float
        Joint 1 angle, from the platform heading x1 [rad].
    theta_2, theta_3 : float
        Joint 2 and joint 3 angles, relative [rad].
    l_1, l_2, l_3 : float
        Link lengths [m].

    Returns
    -------
    (x, y, psi) : tuple of float
        Torch tip position [m] and torch direction [rad] in frame 1.
    """
    a1 = theta_1
    a12 = a1 + theta_2
    psi = a12 + theta_3
    x = l_1 * math.cos(a1) + l_2 * math.cos(a12) + l_3 * math.cos(psi)
    y = l_1 * math.sin(a1) + l_2 * math.sin(a12) + l_3 * math.sin(psi)
    return x, y, psi


def world_torch(x_P: float, y_P: float, phi_P: float, theta_1: float, theta_2: float, theta_3: float,
                l_1: float, l_2: float, l_3: float) -> tuple[float, float, float]:
    """Torch tip and heading of the virtual unicycle E in the world (docs/model.md §1.1).

    Parameters
    ----------
    x_P, y_P : float
        Platform centre (joint 1) in the world [m].
    phi_P : float
        Platform heading [rad].
    theta_1, theta_2, theta_3 : float
        Joint angles (theta_1 from the platform heading, the others relative) [rad].
    l_1, l_2, l_3 : float
        Link lengths [m].

    Returns
    -------
    (x_E, y_E, phi_E) : tuple of float
        Torch tip [m] and heading phi_E = phi_P + psi - pi/2 [rad].
    """
    x, y, psi = forward(theta_1, theta_2, theta_3, l_1, l_2, l_3)
    c, s = math.cos(phi_P), math.sin(phi_P)
    return x_P + c * x - s * y, y_P + s * x + c * y, phi_P + psi - 0.5 * math.pi


def wrist(theta_1: float, theta_2: float, l_1: float, l_2: float) -> tuple[float, float]:
    """Position of joint J3 (the wrist) in frame 1 (eq. 22).

    Parameters
    ----------
    theta_1 : float
        Joint 1 angle [rad].
    theta_2 : float
        Joint 2 angle (relative) [rad].
    l_1, l_2 : float
        Lengths of links 1 and 2 [m].

    Returns
    -------
    (x, y) : tuple of float
        Wrist position in frame 1 [m].
    """
    a12 = theta_1 + theta_2
    return (l_1 * math.cos(theta_1) + l_2 * math.cos(a12),
            l_1 * math.sin(theta_1) + l_2 * math.sin(a12))


def jacobian(theta_1: float, theta_2: float, theta_3: float, l_1: float, l_2: float,
             l_3: float) -> tuple[tuple[float, float, float], ...]:
    """Jacobian d(x, y, psi)/d(theta) of the torch pose (the paper's J).

    Parameters
    ----------
    theta_1, theta_2, theta_3 : float
        Joint angles [rad].
    l_1, l_2, l_3 : float
        Link lengths [m].

    Returns
    -------
    tuple of 3 tuples of float
        The rows of J: d x / d theta [m/rad], d y / d theta [m/rad], d psi / d theta (ones).
    """
    a1 = theta_1
    a12 = a1 + theta_2
    a123 = a12 + theta_3
    s1, s12, s123 = math.sin(a1), math.sin(a12), math.sin(a123)
    c1, c12, c123 = math.cos(a1), math.cos(a12), math.cos(a123)
    return (
        (-l_3 * s123 - l_2 * s12 - l_1 * s1, -l_3 * s123 - l_2 * s12, -l_3 * s123),
        (l_3 * c123 + l_2 * c12 + l_1 * c1, l_3 * c123 + l_2 * c12, l_3 * c123),
        (1.0, 1.0, 1.0),
    )


def det_jacobian(theta_2: float, l_1: float, l_2: float) -> float:
    """det J = l_1 l_2 sin(theta_2); zero at the singularity theta_2 in {0, pi}.

    Parameters
    ----------
    theta_2 : float
        Joint 2 angle [rad].
    l_1, l_2 : float
        Lengths of links 1 and 2 [m].

    Returns
    -------
    float
        det J [m^2].
    """
    return l_1 * l_2 * math.sin(theta_2)


def inverse(x: float, y: float, psi: float, l_1: float, l_2: float,
            l_3: float) -> tuple[float, float, float]:
    """Joint angles putting the torch at (x, y) with direction psi (frame 1).

    Corrected eqs. (2)-(4): the law of cosines is applied to the wrist J3, and
    the elbow branch theta_2 in [0, pi] (the branch of Table 2) is returned.

    Parameters
    ----------
    x, y : float
        Torch tip in frame 1 [m].
    psi : float
        Torch direction in frame 1 [rad].
    l_1, l_2, l_3 : float
        Link lengths [m].

    Returns
    -------
    (theta_1, theta_2, theta_3) : tuple of float
        Joint angles [rad], theta_2 in [0, pi].

    Raises
    ------
    UnreachableError
        If the wrist point is outside the annulus |l_1 - l_2| <= r <= l_1 + l_2.
    """
    x_w = x - l_3 * math.cos(psi)
    y_w = y - l_3 * math.sin(psi)
    c2 = (x_w * x_w + y_w * y_w - l_1 * l_1 - l_2 * l_2) / (2.0 * l_1 * l_2)
    if 1.0 < abs(c2) <= 1.0 + 1e-12:       # on the annulus' edge up to rounding
        c2 = math.copysign(1.0, c2)
    if not -1.0 <= c2 <= 1.0:
        raise UnreachableError(
            f"wrist point ({x_w:.4f}, {y_w:.4f}) m is {math.hypot(x_w, y_w):.4f} m from "
            f"joint 1; the arm reaches {abs(l_1 - l_2):.4f}..{l_1 + l_2:.4f} m")
    theta_2 = math.acos(c2)
    theta_1 = math.atan2(y_w, x_w) - math.atan2(l_2 * math.sin(theta_2),
                                                l_1 + l_2 * math.cos(theta_2))
    theta_3 = psi - theta_1 - theta_2
    return theta_1, theta_2, theta_3


def joint_rates(theta_1: float, theta_2: float, theta_3: float, v_x: float, v_y: float, omega: float,
                l_1: float, l_2: float, l_3: float, det_J_min: float = 0.0,
                lambda_max: float = 0.0) -> tuple[float, float, float, bool]:
    """Joint rates for a torch twist relative to the platform (eqs. 5, 18).

    Solves J dtheta = (v_x, v_y, omega) in closed form through the wrist: the
    wrist velocity is the torch velocity minus omega x (l_3 along psi), and the
    two-link part is inverted with det = l_1 l_2 sin(theta_2).  Below
    ``det_J_min`` the two-link inverse is replaced by a damped least-squares
    inverse with damping lambda^2 = lambda_max^2 (1 - (det/det_J_min)^2), which
    stays finite at the singularity.

    Parameters
    ----------
    theta_1, theta_2, theta_3 : float
        Joint angles [rad].
    v_x, v_y : float
        Torch velocity relative to the platform, in frame 1 [m/s].
    omega : float
        Torch yaw rate relative to the platform [rad/s].
    l_1, l_2, l_3 : float
        Link lengths [m].
    det_J_min : float
        Below this |det J| [m^2] the damped inverse is used (0: never).
    lambda_max : float
        Damping at det J = 0 [m].

    Returns
    -------
    (dtheta_1, dtheta_2, dtheta_3, damped) : tuple
        Joint rates [rad/s] and whether damping was applied.
    """
    a12 = theta_1 + theta_2
    psi = a12 + theta_3
    # wrist velocity: v_W = v_E - omega x l_3 u_psi
    vw_x = v_x + omega * l_3 * math.sin(psi)
    vw_y = v_y - omega * l_3 * math.cos(psi)
    s1, c1 = math.sin(theta_1), math.cos(theta_1)
    s12, c12 = math.sin(a12), math.cos(a12)
    a = -l_1 * s1 - l_2 * s12
    b = -l_2 * s12
    c = l_1 * c1 + l_2 * c12
    d = l_2 * c12
    det = a * d - b * c                     # = l_1 l_2 sin(theta_2)
    damped = abs(det) < det_J_min
    if not damped:
        dth1 = (d * vw_x - b * vw_y) / det
        dth2 = (-c * vw_x + a * vw_y) / det
    else:
        lam2 = lambda_max * lambda_max * (1.0 - (det / det_J_min) ** 2)
        # (J^T J + lam2 I)^-1 J^T v_W, 2x2 in closed form
        g11 = a * a + c * c + lam2
        g12 = a * b + c * d
        g22 = b * b + d * d + lam2
        r1 = a * vw_x + c * vw_y
        r2 = b * vw_x + d * vw_y
        gdet = g11 * g22 - g12 * g12
        if gdet == 0.0:                     # lambda_max = 0 and exactly singular
            dth1 = dth2 = 0.0
        else:
            dth1 = (g22 * r1 - g12 * r2) / gdet
            dth2 = (-g12 * r1 + g11 * r2) / gdet
    return dth1, dth2, omega - dth1 - dth2, damped


def wrist_velocity(theta_1: float, theta_2: float, dtheta_1: float, dtheta_2: float,
                   l_1: float, l_2: float) -> tuple[float, float]:
    """Velocity of J3 relative to the platform, in frame 1 (eq. 25, reduced).

    Parameters
    ----------
    theta_1, theta_2 : float
        Joint 1 and joint 2 angles [rad].
    dtheta_1, dtheta_2 : float
        Joint 1 and joint 2 rates [rad/s].
    l_1, l_2 : float
        Lengths of links 1 and 2 [m].

    Returns
    -------
    (v_x, v_y) : tuple of float
        Wrist velocity in frame 1 [m/s].
    """
    a12 = theta_1 + theta_2
    s1, c1 = math.sin(theta_1), math.cos(theta_1)
    s12, c12 = math.sin(a12), math.cos(a12)
    return ((-l_1 * s1 - l_2 * s12) * dtheta_1 - l_2 * s12 * dtheta_2,
            (l_1 * c1 + l_2 * c12) * dtheta_1 + l_2 * c12 * dtheta_2)
