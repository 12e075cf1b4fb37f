"""Differential-drive platform: eq. (6), its inverse, and the unicycle.

b is the half track (centre to wheel) [m], r the wheel radius [m].
"""
from __future__ import annotations

import math


def wheel_speeds(v_P, omega_P, b, r):
    """Wheel angular speeds (omega_rW, omega_lW) [rad/s] for a twist (eq. 6)."""
    return (v_P + b * omega_P) / r, (v_P - b * omega_P) / r


def twist(omega_rW, omega_lW, b, r):
    """Platform twist (v_P [m/s], omega_P [rad/s]) realised by wheel speeds."""
    return 0.5 * r * (omega_rW + omega_lW), 0.5 * r * (omega_rW - omega_lW) / b


def sinc(u):
    """sin(u)/u, with its series near 0 (no 0/0)."""
    if abs(u) < 1e-4:
        return 1.0 - u * u / 6.0
    return math.sin(u) / u


def unicycle_step(x, y, phi, v, omega, h):
    """Exact pose after h [s] at constant twist (v, omega) (rolling, no slip).

    The chord of the arc has length v h sinc(omega h / 2) and the direction
    phi + omega h / 2, which is exact for every omega, including 0.
    """
    half = 0.5 * omega * h
    chord = v * h * sinc(half)
    mid = phi + half
    return x + chord * math.cos(mid), y + chord * math.sin(mid), phi + omega * h
