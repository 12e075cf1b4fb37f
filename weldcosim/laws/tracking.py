"""Tracking errors and the Lyapunov tracking law (eqs. 8, 13, 14), and the
manipulator law (corrected eqs. 16-18).

Angles in rad, lengths in m, speeds in m/s and rad/s.
"""
from __future__ import annotations

import math
from functools import lru_cache
from typing import Callable, Sequence

from . import arm
from .platform import sinc, unicycle_step

Twist = Callable[[float, float, float], tuple[float, float]]
"""A tracking law: (e_1 [m], e_2 [m], e_3 [rad]) -> (v_E [m/s], omega_E [rad/s])."""

__all__ = ["reference_changed", "wrap", "errors", "lyapunov", "torch_law", "torch_twist", "kanayama_torch_law", "kanayama_twist",
           "error_rates", "relative_twist",
           "manipulator_law", "kanayama_law", "predict_errors", "step_exact_rates", "hold_for", "undelay", "present", "junction_start",
           "delayed_junction_start"]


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


def torch_law(v_R: float, omega_R: float, k_1: float, k_3: float) -> Twist:
    """The Lyapunov tracking law (eqs. 13, 14) for one reference, as a function of the errors.

    sin(e_3)/e_3 uses its series near 0.

    Parameters
    ----------
    v_R : float
        Reference speed [m/s].
    omega_R : float
        Reference yaw rate [rad/s].
    k_1, k_3 : float
        Gains on e_1 and e_3 [1/s].

    Returns
    -------
    callable(e_1, e_2, e_3) -> (v_E, omega_E)
        As :func:`torch_twist` (what :func:`predict_errors` integrates).
    """
    cos = math.cos

    def twist(e_1: float, e_2: float, e_3: float) -> tuple[float, float]:
        return v_R * cos(e_3) + k_1 * e_1, v_R * e_2 * sinc(e_3) + omega_R + k_3 * e_3
    return twist


def torch_twist(e_1: float, e_2: float, e_3: float, v_R: float, omega_R: float, k_1: float,
                k_3: float) -> tuple[float, float]:
    """Commanded torch twist of the Lyapunov tracking law (eqs. 13, 14): :func:`torch_law`.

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
    return torch_law(v_R, omega_R, k_1, k_3)(e_1, e_2, e_3)


def kanayama_torch_law(v_R: float, omega_R: float, k_1: float, k_2: float, k_3: float) -> Twist:
    """Kanayama's tracking law (docs/model.md §4.4) for one reference, as a function of the errors.

    Parameters
    ----------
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
    callable(e_1, e_2, e_3) -> (v_E, omega_E)
        As :func:`kanayama_twist`.
    """
    cos, sin = math.cos, math.sin

    def twist(e_1: float, e_2: float, e_3: float) -> tuple[float, float]:
        return v_R * cos(e_3) + k_1 * e_1, omega_R + v_R * (k_2 * e_2 + k_3 * sin(e_3))
    return twist


def kanayama_twist(e_1: float, e_2: float, e_3: float, v_R: float, omega_R: float, k_1: float,
                   k_2: float, k_3: float) -> tuple[float, float]:
    """Commanded torch twist of Kanayama's law (docs/model.md §4.4): :func:`kanayama_torch_law`.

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
    return kanayama_torch_law(v_R, omega_R, k_1, k_2, k_3)(e_1, e_2, e_3)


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
                    lambda_max: float = 0.0, hold: float = 0.0, exact: bool = False,
                    start: tuple[float, float, float] | None = None) -> tuple[float, float, float, float, float, bool]:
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
    exact : bool
        With hold > 0: the rates that put the torch, at the end of the hold, where the
        continuous closed loop puts it (:func:`step_exact_rates`, docs/model.md §8.8);
        the mid-step rates of §8.7 where that is not possible (out of reach, damped).
    start : tuple of float, optional
        With exact: the errors the continuous loop starts from (:func:`junction_offset`).

    Returns
    -------
    (dtheta_1, dtheta_2, dtheta_3, v_E, omega_E, damped) : tuple
        Joint rates [rad/s], the torch twist [m/s, rad/s] and whether damping was applied.
    """
    twist = torch_law(v_R, omega_R, k_1, k_3)
    v_E, omega_E = twist(e_1, e_2, e_3)
    return _joint_rates_for(v_E, omega_E, theta_1, theta_2, theta_3, v_P, omega_P, l_1, l_2, l_3,
                            det_J_min, lambda_max, hold, twist if exact else None,
                            (e_1, e_2, e_3, v_R, omega_R, max(k_1, k_3), start))


def _joint_rates_for(v_E, omega_E, theta_1, theta_2, theta_3, v_P, omega_P, l_1, l_2, l_3, det_J_min,
                     lambda_max, hold=0.0, exact_twist=None, sensed=None):
    # (17) then (18), shared by every manipulator law: only the torch twist differs
    if exact_twist is not None and hold > 0.0 and abs(arm.det_jacobian(theta_2, l_1, l_2)) >= det_J_min:
        e_1, e_2, e_3, v_R, omega_R, rate, start = sensed
        rates = step_exact_rates(e_1, e_2, e_3, v_R, omega_R, theta_1, theta_2, theta_3, v_P, omega_P,
                                 l_1, l_2, l_3, hold, exact_twist, rate, start)
        if rates is not None and abs(arm.det_jacobian(theta_2 + rates[1] * hold, l_1, l_2)) >= det_J_min:
            return (*rates, v_E, omega_E, False)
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
                 lambda_max: float = 0.0, hold: float = 0.0, exact: bool = False,
                 start: tuple[float, float, float] | None = None) -> tuple[float, float, float, float, float, bool]:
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
    exact : bool
        With hold > 0: the rates that put the torch, at the end of the hold, where the
        continuous closed loop puts it (:func:`step_exact_rates`, docs/model.md §8.8);
        the mid-step rates of §8.7 where that is not possible (out of reach, damped).
    start : tuple of float, optional
        With exact: the errors the continuous loop starts from (:func:`junction_offset`).

    Returns
    -------
    (dtheta_1, dtheta_2, dtheta_3, v_E, omega_E, damped) : tuple
        Joint rates [rad/s], the torch twist [m/s, rad/s] and whether damping was applied.
    """
    twist = kanayama_torch_law(v_R, omega_R, k_1, k_2, k_3)
    v_E, omega_E = twist(e_1, e_2, e_3)
    return _joint_rates_for(v_E, omega_E, theta_1, theta_2, theta_3, v_P, omega_P, l_1, l_2, l_3,
                            det_J_min, lambda_max, hold, twist if exact else None,
                            (e_1, e_2, e_3, v_R, omega_R, max(k_1, abs(v_R) * k_3), start))


def predict_errors(e_1: float, e_2: float, e_3: float, v_R: float, omega_R: float, twist: Twist, h: float,
                   rate: float) -> tuple[float, float, float]:
    """The errors after h of the continuous closed loop (docs/model.md §8.8).

    E moves as a unicycle with the law's twist, recomputed continuously; R moves
    with (v_R, omega_R) held.  Classical RK4 on the error dynamics, in steps
    short enough (rate * h_i <= 0.05: a relative error below 1e-9 per step)
    that it is far below any sensor's resolution.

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
    twist : callable
        ``twist(e_1, e_2, e_3) -> (v_E, omega_E)``: the law (eqs. 13, 14 or another).
    h : float
        Prediction horizon [s].
    rate : float
        The law's fastest rate [1/s] (k_1 for eqs. 13, 14).

    Returns
    -------
    (e_1, e_2, e_3) : tuple of float
        The errors at t + h [m, m, rad].
    """
    n = max(1, math.ceil(h * rate / 0.05))
    dt = h / n
    # written out per component (no generators, no helper: this runs every step), error_rates inlined
    # (the same expressions); 0.5 * dt * r is (0.5 * dt) * r and dt / 6.0 * s is (dt / 6.0) * s, so
    # these are the same operations in the same order
    half, sixth = 0.5 * dt, dt / 6.0
    cos, sin = math.cos, math.sin
    a, b, c = e_1, e_2, e_3
    for _ in range(n):
        v, w = twist(a, b, c)
        a1, b1, c1 = w * b - v + v_R * cos(c), -w * a + v_R * sin(c), omega_R - w
        p, q, r = a + half * a1, b + half * b1, c + half * c1
        v, w = twist(p, q, r)
        a2, b2, c2 = w * q - v + v_R * cos(r), -w * p + v_R * sin(r), omega_R - w
        p, q, r = a + half * a2, b + half * b2, c + half * c2
        v, w = twist(p, q, r)
        a3, b3, c3 = w * q - v + v_R * cos(r), -w * p + v_R * sin(r), omega_R - w
        p, q, r = a + dt * a3, b + dt * b3, c + dt * c3
        v, w = twist(p, q, r)
        a4, b4, c4 = w * q - v + v_R * cos(r), -w * p + v_R * sin(r), omega_R - w
        a, b, c = (a + sixth * (a1 + 2.0 * a2 + 2.0 * a3 + a4), b + sixth * (b1 + 2.0 * b2 + 2.0 * b3 + b4),
                   c + sixth * (c1 + 2.0 * c2 + 2.0 * c3 + c4))
    return a, b, c


@lru_cache(maxsize=64)
def _arc(v: float, omega: float, h: float) -> tuple[float, float, float]:
    # the pose after h at (v, omega) from the origin; the reference's repeats step after step, so it is
    # cached (a pure function: ±0 give the same pose, so keys that compare equal give equal values)
    return unicycle_step(0.0, 0.0, 0.0, v, omega, h)


def _compose(x: float, y: float, phi: float, dx: float, dy: float, dphi: float) -> tuple[float, float, float]:
    # pose (dx, dy, dphi) given in the frame of (x, y, phi), expressed in the outer frame
    c, s = math.cos(phi), math.sin(phi)
    return x + c * dx - s * dy, y + s * dx + c * dy, phi + dphi


def step_exact_rates(e_1: float, e_2: float, e_3: float, v_R: float, omega_R: float, theta_1: float,
                     theta_2: float, theta_3: float, v_P: float, omega_P: float, l_1: float, l_2: float,
                     l_3: float, hold: float, twist: Twist, rate: float,
                     start: tuple[float, float, float] | None = None) -> tuple[float, float, float] | None:
    """Joint rates that, held for ``hold`` with the platform's twist held too, put the
    torch where the continuous closed loop puts it (docs/model.md §8.8).

    Everything is local: the pose of R in E's frame is the errors, R's motion
    over the hold is a unicycle arc with (v_R, omega_R), the platform's an arc
    with (v_P, omega_P); the torch target is expressed in frame 1 at the end of
    the hold and solved by inverse kinematics on the current elbow branch.

    Parameters
    ----------
    e_1, e_2, e_3, v_R, omega_R, theta_1, theta_2, theta_3, v_P, omega_P, l_1, l_2, l_3
        As :func:`manipulator_law`.
    hold : float
        How long the rates will be held [s], > 0.
    twist, rate
        The law and its fastest rate, as :func:`predict_errors`.
    start : tuple of float, optional
        The errors the continuous loop starts from, if not the readings (after a
        junction inside the last step, :func:`junction_offset`).

    Returns
    -------
    (dtheta_1, dtheta_2, dtheta_3) or None
        Joint rates [rad/s]; None when the target is out of reach or not on the
        branch theta_2 in (0, pi) (the caller then uses the rate law).
    """
    f_1, f_2, f_3 = predict_errors(*(start or (e_1, e_2, e_3)), v_R, omega_R, twist, hold, rate)
    cos, sin = math.cos, math.sin
    # R at the end of the hold, in E's frame now: R now is (e_1, e_2, e_3), then its arc
    # (_compose written out, here and below: the same operations)
    dx, dy, dphi = _arc(v_R, omega_R, hold)
    c, s = cos(e_3), sin(e_3)
    r_x, r_y, r_phi = e_1 + c * dx - s * dy, e_2 + s * dx + c * dy, e_3 + dphi
    # E at the end: R's pose minus the predicted errors, seen from R's new heading
    phi = r_phi - f_3
    c, s = cos(phi), sin(phi)
    dx, dy = r_x - c * f_1 + s * f_2, r_y - s * f_1 - c * f_2
    # into frame 1 now (E now at its forward kinematics, heading beta = psi - pi/2) ...
    x, y, psi = arm.forward(theta_1, theta_2, theta_3, l_1, l_2, l_3)
    beta = psi - 0.5 * math.pi
    c, s = cos(beta), sin(beta)
    tx, ty, tphi = x + c * dx - s * dy, y + s * dx + c * dy, beta + phi
    # ... then into frame 1 at the end of the hold, the platform having moved on its arc
    px, py, pphi = unicycle_step(0.0, 0.0, 0.0, v_P, omega_P, hold)
    c, s = cos(pphi), sin(pphi)
    dx, dy = tx - px, ty - py
    try:
        a_1, a_2, a_3 = arm.inverse(c * dx + s * dy, -s * dx + c * dy, tphi - pphi + 0.5 * math.pi, l_1, l_2, l_3)
    except arm.UnreachableError:
        return None
    if not 0.0 < theta_2 < math.pi:
        return None
    return (wrap(a_1 - theta_1) / hold, (a_2 - theta_2) / hold, wrap(a_3 - theta_3) / hold)


def hold_for(step_exact: bool, midpoint_hold: bool, last: float, hold_0: float) -> float:
    """The hold a manipulator law plans its joint rates for (docs/model.md §8.7, §8.8).

    An FMU does not know the master's next step; a fixed-step master's next step
    is as long as its last.  Before the first step there is none: ``hold_0``
    (the scenario's run.step) with step_exact, no correction with midpoint_hold
    alone, as before.

    Parameters
    ----------
    step_exact, midpoint_hold : bool
        The controller's parameters.
    last : float
        The last communication step [s]; 0 before the first.
    hold_0 : float
        The first step's hold [s].

    Returns
    -------
    float
        The hold [s]; 0: the rate law at the sample instant, as the paper.
    """
    if step_exact:
        return last if last > 0.0 else hold_0
    return last if midpoint_hold else 0.0


def _inverse_pose(x: float, y: float, phi: float) -> tuple[float, float, float]:
    c, s = math.cos(phi), math.sin(phi)
    return -c * x - s * y, s * x - c * y, -phi


def _torch_in_frame(theta: Sequence[float], l_1: float, l_2: float, l_3: float) -> tuple[float, float, float]:
    x, y, psi = arm.forward(theta[0], theta[1], theta[2], l_1, l_2, l_3)
    return x, y, psi - 0.5 * math.pi


def undelay(e_1: float, e_2: float, e_3: float, v_R: float, omega_R: float,
            theta: tuple[float, float, float], past: tuple, torch_lag: int, h: float, l_1: float, l_2: float,
            l_3: float) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """The errors and joint angles now, from readings a Jacobi coupling delivers one step late
    (docs/model.md §8.9).

    Under Jacobi the joint angles read are those of the last sample instant and the
    sensor's torch one step older still (``torch_lag`` = 1; 0 in the first step, whose
    readings come from the consistent start).  The controller knows what moved the arm
    and the platform since: its own joint rates and the platform commands it was given,
    each held over one step (``past``, newest first).  Exact under those holds; R is
    moved on with (v_R, omega_R).

    Parameters
    ----------
    e_1, e_2, e_3 : float
        The errors read [m, m, rad].
    v_R, omega_R : float
        Reference speed and yaw rate read [m/s, rad/s].
    theta : tuple of float
        The joint angles read [rad].
    past : tuple of ((dtheta_1, dtheta_2, dtheta_3), (v_P, omega_P))
        The last steps' joint rates and platform twists, newest first; at least
        1 + torch_lag of them.
    torch_lag : int
        Steps by which the sensor's torch is older than ``theta`` (0 or 1).
    h : float
        The step [s].
    l_1, l_2, l_3 : float
        Link lengths [m].

    Returns
    -------
    ((e_1, e_2, e_3), (theta_1, theta_2, theta_3))
        The errors and joint angles at the end of the newest step.
    """
    (d_new, (v_new, w_new)) = past[0]
    # frame 1 at the instant theta was read is the working frame
    if torch_lag:
        d_old, (v_old, w_old) = past[1]
        back = _inverse_pose(*unicycle_step(0.0, 0.0, 0.0, v_old, w_old, h))
        seen = _compose(*back, *_torch_in_frame(tuple(a - da * h for a, da in zip(theta, d_old)), l_1, l_2, l_3))
    else:
        seen = _torch_in_frame(theta, l_1, l_2, l_3)
    r = _compose(*_compose(*seen, e_1, e_2, e_3), *_arc(v_R, omega_R, h))
    now = tuple(a + da * h for a, da in zip(theta, d_new))
    torch = _compose(*unicycle_step(0.0, 0.0, 0.0, v_new, w_new, h), *_torch_in_frame(now, l_1, l_2, l_3))
    x, y, phi = _compose(*_inverse_pose(*torch), *r)
    return (x, y, wrap(phi)), now


def present(coupling: str, e_1: float, e_2: float, e_3: float, v_R: float, omega_R: float,
            theta: tuple[float, float, float], past: tuple, h: float, l_1: float, l_2: float,
            l_3: float) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """The errors and joint angles a manipulator law acts on (docs/model.md §8.9).

    Under Gauss-Seidel the readings themselves; under Jacobi, after its first
    step, :func:`undelay` of them.

    Parameters
    ----------
    coupling : str
        ``"gauss-seidel"`` or ``"jacobi"``.
    e_1, e_2, e_3, v_R, omega_R, theta, past, h, l_1, l_2, l_3
        As :func:`undelay` (``past`` empty before the first step).

    Returns
    -------
    ((e_1, e_2, e_3), (theta_1, theta_2, theta_3))
    """
    if coupling != "jacobi" or not past or h <= 0.0:
        return (e_1, e_2, e_3), (theta[0], theta[1], theta[2])
    return undelay(e_1, e_2, e_3, v_R, omega_R, (theta[0], theta[1], theta[2]), past, 1 if len(past) > 1 else 0, h, l_1, l_2, l_3)


def reference_changed(v_R: float, omega_R: float, plan: tuple | None) -> bool:
    """Whether the reference read differs from the one a step was planned with (:func:`junction_start`).

    Parameters
    ----------
    v_R, omega_R : float
        The reference speed and yaw rate read now [m/s, rad/s].
    plan : (e_1, e_2, e_3, v_R, omega_R, h) or None
        A step's plan, as ``last`` of :func:`junction_start`.

    Returns
    -------
    bool
        False when there is no plan or neither v_R nor omega_R changed: then there is no junction.
    """
    return plan is not None and (v_R != plan[3] or omega_R != plan[4])


def junction_start(e_1: float, e_2: float, e_3: float, v_R: float, omega_R: float, last: tuple | None,
                   law: Callable[[float, float], Twist], rate: float) -> tuple[float, float, float] | None:
    """Where the continuous loop is now, after the seam's curvature changed (or R stopped at the seam
    end) inside the last step (docs/model.md §8.8).

    The last step was planned with the yaw rate read then; the continuous loop's R
    turned at the new rate from the junction on.  The torch landed where planned, so
    the heading error read now exceeds the planned one by (omega_R - omega_R,last)·δ,
    δ the time since the junction: that gives δ (within [0, h]), and the continuous
    loop from the last errors with the rate switching at h - δ gives its errors now,
    to which whatever else the readings carry (their difference from the reading that
    jump implies: noise, a disturbance) is added.

    Parameters
    ----------
    e_1, e_2, e_3 : float
        The errors read now [m, m, rad].
    v_R, omega_R : float
        The reference speed and yaw rate read now [m/s, rad/s].
    last : (e_1, e_2, e_3, v_R, omega_R, h) or None
        The errors and reference the last step was planned with, and its hold.
    law : callable
        ``law(v_R, omega_R) -> twist``: the tracking law for a reference.
    rate : float
        The law's fastest rate [1/s] (:func:`predict_errors`).

    Returns
    -------
    (e_1, e_2, e_3) or None
        None when neither v_R nor omega_R changed (or there is no last step).
    """
    if last is None or not reference_changed(v_R, omega_R, last) or last[5] <= 0.0:
        return None
    l_1, l_2, l_3, v_last, w_last, h = last
    dv, dw = v_R - v_last, omega_R - w_last     # finite: zero only where unchanged (not both)
    planned = predict_errors(l_1, l_2, l_3, v_last, w_last, law(v_last, w_last), h, rate)
    # the time since the change, from the heading error (a curvature jump) or the along-seam error (R stops)
    delta = wrap(e_3 - planned[2]) / dw if dw != 0.0 else (e_1 - planned[0]) / dv
    delta = min(max(delta, 0.0), h)
    mid = (predict_errors(l_1, l_2, l_3, v_last, w_last, law(v_last, w_last), h - delta, rate) if delta < h
           else (l_1, l_2, l_3))
    now = predict_errors(mid[0], mid[1], mid[2], v_R, omega_R, law(v_R, omega_R), delta, rate) if delta > 0.0 else mid
    # the reading that change implies: R moved on by delta with the new (v_R, omega_R) instead of the old,
    # seen from the torch where it was planned; whatever else the reading carries (noise) is kept
    back = _inverse_pose(*unicycle_step(0.0, 0.0, 0.0, v_last, w_last, delta))
    x, y, phi = _compose(*planned, *_compose(*back, *unicycle_step(0.0, 0.0, 0.0, v_R, omega_R, delta)))
    return (now[0] + e_1 - x, now[1] + e_2 - y, now[2] + wrap(e_3 - phi))


def delayed_junction_start(e_1: float, e_2: float, e_3: float, v_R: float, omega_R: float, plans: tuple,
                           law: Callable[[float, float], Twist], rate: float) -> tuple[float, float, float] | None:
    """:func:`junction_start` under Jacobi coupling, where the change is read a step later
    (docs/model.md §8.9).

    Under Jacobi the reference read now is the one of the last sample instant, so a change
    of v_R or omega_R read now happened inside the step before the last: the last two steps
    were planned with the old reference, the one before them from errors the change had not
    touched yet.  The time since the change is then in [h, 2h], and the continuous loop is
    taken on from the older plan over both steps (``errors`` are the present, rebuilt by
    :func:`present` with the reference read now).

    Parameters
    ----------
    e_1, e_2, e_3 : float
        The present errors (:func:`present`) [m, m, rad].
    v_R, omega_R : float
        The reference speed and yaw rate read now [m/s, rad/s].
    plans : tuple
        The last two steps' plans, newest first, each (e_1, e_2, e_3, v_R, omega_R, hold)
        as ``last`` of :func:`junction_start`, or None where there is none yet.
    law, rate
        As :func:`junction_start`.

    Returns
    -------
    (e_1, e_2, e_3) or None
        None when the reference read has not changed since the last plan (or fewer than two plans).
    """
    if len(plans) < 2 or plans[0] is None or plans[1] is None:
        return None
    last, older = plans
    if not reference_changed(v_R, omega_R, last):
        return None
    # the older plan's errors with the last plan's reference: the one R followed up to the change
    return junction_start(e_1, e_2, e_3, v_R, omega_R, (older[0], older[1], older[2], last[3], last[4],
                                                         older[5] + last[5]), law, rate)
