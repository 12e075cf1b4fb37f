"""Differential-drive platform: eq. (6), its inverse, and the unicycle.

b is the half track (centre to wheel) [m], r the wheel radius [m].
"""
from __future__ import annotations

import math

__all__ = ["wheel_speeds", "twist", "sinc", "unicycle_step"]


def wheel_speeds(v_P: float, omega_P: float, b: float, r: float) -> tuple[float, float]:
    """Wheel angular speeds for a platform twist (eq. 6).

    Parameters
    ----------
    v_P : float
        Platform forward speed [m/s].
    omega_P : float
        Platform yaw rate [rad/s].
    b : float
        Half track [m].
    r : float
        Wheel radius [m].

    Returns
    -------
    (omega_rW, omega_lW) : tuple of float
        Right and left wheel speeds [rad/s].
    """
    return (v_P + b * omega_P) / r, (v_P - b * omega_P) / r


def twist(omega_rW: float, omega_lW: float, b: float, r: float) -> tuple[float, float]:
    """Platform twist realised by wheel speeds (the inverse of eq. 6).

    Parameters
    ----------
    omega_rW, omega_lW : float
        Right and left wheel speeds [rad/s].
    b : float
        Half track [m].
    r : float
        Wheel radius [m].

    Returns
    -------
    (v_P, omega_P) : tuple of float
        Forward speed [m/s] and yaw rate [rad/s].
    """
    return 0.5 * r * (omega_rW + omega_lW), 0.5 * r * (omega_rW - omega_lW) / b


def sinc(u: float) -> float:
    """sin(u)/u, with its series near 0 (no 0/0).

    Parameters
    ----------
    u : float
        The argument [rad].

    Returns
    -------
    float
    """
    if abs(u) < 1e-4:
        return 1.0 - u * u / 6.0
    return math.sin(u) / u


def unicycle_step(x: float, y: float, phi: float, v: float, omega: float,
                  h: float) -> tuple[float, float, float]:
    """Exact pose after h at constant twist (v, omega) (rolling, no slip).

    The chord of the arc has length v h sinc(omega h / 2) and the direction
    phi + omega h / 2, which is exact for every omega, including 0.

    Parameters
    ----------
    x, y : float
        Position [m].
    phi : float
        Heading [rad].
    v : float
        Forward speed [m/s].
    omega : float
        Yaw rate [rad/s].
    h : float
        Time step [s].

    Returns
    -------
    (x, y, phi) : tuple of float
        The pose after h [m, m, rad].
    """
    half = 0.5 * omega * h
    chord = v * h * sinc(half)
    mid = phi + half
    return x + chord * math.cos(mid), y + chord * math.sin(mid), phi + omega * h
