"""Differential-drive platform: eq. (6), its inverse, and the unicycle.

b is the half track (centre to wheel) [m], r the wheel radius [m].
"""
from __future__ import annotations

import math

__all__ = ["wheel_speeds", "twist", "sinc", "unicycle_step", "limit_wheel_step", "smooth_twist"]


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
    if -1e-4 < u < 1e-4:          # |u| < 1e-4 without the call (NaN: neither, as abs)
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


def limit_wheel_step(omega_rW: float, omega_lW: float, last_rW: float, last_lW: float,
                     max_step: float) -> tuple[float, float]:
    """Wheel commands moved from the last ones by at most ``max_step`` each (docs/model.md §6.6).

    Both changes are scaled by the same factor, so the change of the twist keeps
    its direction: the platform does less of what the law asks, not something else.

    Parameters
    ----------
    omega_rW, omega_lW : float
        The law's wheel speeds [rad/s].
    last_rW, last_lW : float
        The wheel speeds held over the last step [rad/s] (0 before the first: at rest).
    max_step : float
        Largest change per step [rad/s]; <= 0: no limit.

    Returns
    -------
    (omega_rW, omega_lW) : tuple of float
        The limited wheel speeds [rad/s].
    """
    d_r, d_l = omega_rW - last_rW, omega_lW - last_lW
    worst = max(abs(d_r), abs(d_l))
    if max_step <= 0.0 or worst <= max_step:
        return omega_rW, omega_lW
    f = max_step / worst
    return last_rW + f * d_r, last_lW + f * d_l


def smooth_twist(v_P: float, omega_P: float, last_rW: float, last_lW: float, max_step: float, b: float,
                 r: float) -> tuple[float, float]:
    """The twist whose wheel speeds step by at most ``max_step`` from the last (:func:`limit_wheel_step`).

    Parameters
    ----------
    v_P, omega_P : float
        The law's twist [m/s, rad/s].
    last_rW, last_lW : float
        The wheel speeds held over the last step [rad/s].
    max_step : float
        Largest change per step [rad/s]; <= 0: no limit.
    b, r : float
        Half track and wheel radius [m].

    Returns
    -------
    (v_P, omega_P) : tuple of float
        The twist to command [m/s, rad/s].
    """
    w_r, w_l = wheel_speeds(v_P, omega_P, b, r)
    l_r, l_l = limit_wheel_step(w_r, w_l, last_rW, last_lW, max_step)
    return (v_P, omega_P) if (l_r, l_l) == (w_r, w_l) else twist(l_r, l_l, b, r)
