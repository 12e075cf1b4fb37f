"""Where the Case 2 platform (or seam_standoff's, following its plan) goes on a given seam, predicted before
the run (docs/model.md §6.9).

The Case 2 law (§6.2) holds only the distance |P J3|, not its direction, so whether its wheels
stay off the seam depends on the whole seam and on the start.  The prediction runs the law itself
(:data:`platform_modes.MODES`, the FMU's table) against an ideal arm: the torch on the sensor's
reference pose at every instant, the joint angles from the inverse kinematics, the joint rates
their differences over the step, the platform moving as the wheels command (eq. 6, exact).  What
is left out is the tracking error (at most a few mm at the start, §4), which moves J3 by as much.

Bounded work: at most :data:`MAX_STEPS` steps (the step grows on long seams).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

from . import arm, platform
from .platform_modes import MODES, PlatformInputs
from .seam import Seam
from .seam_index import SeamIndex
from .timing import sensed

__all__ = ["Prediction", "predict", "MAX_STEPS", "STEP"]

STEP = 0.05
"""Step of the prediction [s] (the law is a first-order loop with rates <= 0.5 1/s)."""
MAX_STEPS = 20_000
"""Most steps of one prediction; a longer run is predicted with a longer step."""


@dataclass(frozen=True)
class Prediction:
    """The predicted Case 2 run's worst moments.

    Attributes
    ----------
    clearance : float
        Least signed clearance of either wheel to the whole seam on the platform's side [m].
    t, s, x, y : float
        Time [s], seam arc length [m] and world position [m] of the seam point nearest that wheel then.
    wheel : str
        ``"left"`` or ``"right"``.
    theta_2 : (float, float)
        Least and largest theta_2 [rad].
    theta_1 : (float, float)
        Least and largest theta_1, unwrapped (its winding) [rad].
    theta_3 : (float, float)
        Least and largest theta_3, unwrapped from its start [rad].
    unreachable_t : float or None
        First time the torch's pose is beyond the arm's reach [s] (the prediction stops there).
    """
    clearance: float
    t: float
    s: float
    x: float
    y: float
    wheel: str
    theta_2: tuple[float, float]
    theta_1: tuple[float, float]
    theta_3: tuple[float, float]
    unreachable_t: float | None


def _unwrap(a: float, near: float) -> float:
    return a + 2.0 * math.pi * round((near - a) / (2.0 * math.pi))


def predict(seam: Seam, s_0: float, v_weld: float, omega_dwell: float, dwell_settle: float, t_end: float,
            start: tuple[float, float, float, float], p: Mapping[str, Any], side: float,
            mode: str = "singularity_avoidance", derived: Mapping[str, Any] | None = None) -> Prediction:
    """Run a platform law (by default Case 2's) against an ideal arm and measure the wheels against the
    whole seam.

    Parameters
    ----------
    seam : Seam
        The seam.
    s_0, v_weld, omega_dwell, dwell_settle : float
        The sensor's reference (:meth:`Seam.reference`) [m, m/s, rad/s, s].
    t_end : float
        Stop time [s].
    start : (x_P, y_P, phi_P, theta_1)
        The platform's start pose [m, m, rad] and joint 1's start angle [rad] (its winding counts from it).
    p : mapping
        The platform controller's parameters (SI; b, r, the link lengths and the law's gains).
    side : float
        -1: clearance measured on the seam's right, +1: on its left.
    mode : str
        The platform mode whose law runs (:data:`platform_modes.MODES`).
    derived : mapping, optional
        What ``parameters.check_platform_controller`` derived (seam_standoff's plan); default none.

    Returns
    -------
    Prediction
    """
    law = MODES[mode].law
    smooth = MODES[mode].smooth
    derived = {} if derived is None else derived
    l1, l2, l3, b, r = p["l_1"], p["l_2"], p["l_3"], p["b"], p["r"]
    n = min(MAX_STEPS, max(1, int(math.ceil(t_end / STEP - 1e-9))))
    h = t_end / n                       # at most STEP, ending on t_end
    index = SeamIndex(seam)
    x, y, phi = start[:3]
    th_prev: tuple[float, float, float] | None = None
    twist, held = (0.0, 0.0), (0.0, 0.0)
    best = (math.inf, 0.0, 0.0, "right")
    t2 = [math.inf, -math.inf]
    t1 = [math.inf, -math.inf]
    t3 = [math.inf, -math.inf]
    unreachable = None
    for k in range(n + 1):
        t = k * h
        x_R, y_R, phi_R, _, _, omega_R, _, sigma_R, dsigma_R = sensed(seam, s_0, v_weld, t, omega_dwell, dwell_settle)
        c, sn = math.cos(phi), math.sin(phi)
        dx, dy = x_R - x, y_R - y
        try:
            # the torch's direction in frame 1 is phi_E - phi_P + pi/2 (docs/model.md §1.1)
            th = arm.inverse(c * dx + sn * dy, -sn * dx + c * dy, phi_R - phi + 0.5 * math.pi, l1, l2, l3)
        except arm.UnreachableError:
            unreachable = t
            break
        th1 = _unwrap(th[0], th_prev[0] if th_prev else start[3])
        th = (th1, th[1], _unwrap(th[2], th_prev[2] if th_prev else th[2]))
        t1 = [min(t1[0], th[0]), max(t1[1], th[0])]
        t2 = [min(t2[0], th[1]), max(t2[1], th[1])]
        t3 = [min(t3[0], th[2]), max(t3[1], th[2])]
        for wheel, sign in (("right", -1.0), ("left", 1.0)):
            d, s = index.distance(x - sign * b * sn, y + sign * b * c, side)
            if d < best[0]:
                best = (d, t, s, wheel)
        rates = ((0.0, 0.0) if th_prev is None else
                 ((th[0] - th_prev[0]) / h, (th[1] - th_prev[1]) / h))
        u = PlatformInputs(th[0], th[1], rates[0], rates[1], twist[0], twist[1], th[2], 0.0, omega_R, sigma_R,
                           dsigma_R)
        v, w = law(t, u, p, derived)
        if smooth:
            v, w = platform.smooth_twist(v, w, *held, p["wheel_accel_max"] * h, b, r)
        held = platform.wheel_speeds(v, w, b, r)
        x, y, phi = platform.unicycle_step(x, y, phi, v, w, h)
        twist, th_prev = (v, w), th
    d, t, s, wheel = best
    xs, ys = seam.at(s)[:2] if math.isfinite(s) else (math.nan, math.nan)
    return Prediction(d, t, s, xs, ys, wheel, (t2[0], t2[1]), (t1[0], t1[1]), (t3[0], t3[1]),
                      unreachable)
