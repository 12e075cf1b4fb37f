"""Seam-standoff platform law: keep theta_2 at 90 deg and the platform on its side of the seam
(docs/model.md §6.5).

The Case 2 law controls only |1P_J3|; this one controls where the platform is
in the seam frame at the reference point R (tangent t, left normal n):

    P_d  = J3 + R90 u_d,   u_d = (-a t + (sigma d + l_3) n) / R90
    a    = sqrt(R90^2 - (sigma d + l_3)^2)           (the platform trails the torch by a)
    V_d  = v_R t + omega_R k x (P_d - R) + k_s (P_d - P)
    v_P  = V_d . x_1,   omega_P = k_phi alpha,   alpha = angle of V_d in (-pi/2, pi/2]

R90 = |J1 J3| at theta_2 = 90 deg, sigma = -1 on the right of the seam, +1 on the left,
d the standoff of the platform centre from the seam.  The wrist J3 sits l_3 to
the right of the torch once e_3 = 0, so |P_d - J3| = R90 puts theta_2 at 90 deg
and the platform centre d from the seam, a behind the torch.  Every quantity
is computed in the platform frame 1 from the joint angles and the sensor's
errors: no world pose is needed.
"""
from __future__ import annotations

import math

from . import arm, avoidance
from .tracking import wrap

THETA_1_LIMITS = (math.radians(-170.0), math.radians(170.0))
"""rad: the joint-1 range the verdict checks by default (``quality.theta_1_limits_deg``, weldcosim/verdict.py)."""
THETA_1_PLAN_MARGIN_DEG = 30.0
"""deg: the plan keeps joint 1 this far inside the verdict's range (docs/model.md §6.7, joint 1): the platform's
lag behind the planned heading."""
THETA_1_GUARD_MARGIN_DEG = 20.0
"""deg: the planned law turns the base no further than takes joint 1 this far inside the verdict's range: the
wrist sweeps joint 1 on by itself at a corner (docs/model.md §6.7, joint 1)."""


def theta_1_band(limits: tuple[float, float], margin_deg: float) -> tuple[float, float]:
    """The joint-1 band ``margin_deg`` inside the verdict's range ``limits`` [rad] (docs/model.md §6.7, joint 1).

    Computed in degrees, so the default range gives exactly radians(+/-140) and radians(+/-150).

    Parameters
    ----------
    limits : (float, float)
        The joint-1 range the verdict checks [rad].
    margin_deg : float
        THETA_1_PLAN_MARGIN_DEG (the plan) or THETA_1_GUARD_MARGIN_DEG (the law's guard) [deg].

    Returns
    -------
    (float, float)
        [rad]; empty (low > high) where the range is narrower than twice the margin.
    """
    return (math.radians(math.degrees(limits[0]) + margin_deg), math.radians(math.degrees(limits[1]) - margin_deg))


THETA_1_GUARD = theta_1_band(THETA_1_LIMITS, THETA_1_GUARD_MARGIN_DEG)[1]
"""rad: the guard of the default range, +/-150 deg (the verdict's +/-170 deg less THETA_1_GUARD_MARGIN_DEG)."""

__all__ = ["THETA_1_LIMITS", "THETA_1_PLAN_MARGIN_DEG", "THETA_1_GUARD_MARGIN_DEG", "theta_1_band",
           "THETA_1_GUARD", "trail", "tangent_angle", "bearing_error", "steer_angle", "steer", "platform_twist", "planned_twist"]


def trail(standoff: float, side: float, l_1: float, l_2: float, l_3: float) -> float:
    """How far behind the torch the platform centre sits, a [m].

    Parameters
    ----------
    standoff : float
        Distance d of the platform centre from the seam [m].
    side : float
        -1: the platform on the right of the welding direction, +1: on the left.
    l_1, l_2, l_3 : float
        Link lengths [m].

    Returns
    -------
    float
        a = sqrt(R90^2 - (side d + l_3)^2) [m].

    Raises
    ------
    ValueError
        If |side d + l_3| > R90: the arm cannot reach the seam at theta_2 = 90 deg.
    """
    r90 = avoidance.reach(0.5 * math.pi, l_1, l_2)
    lat = side * standoff + l_3
    if abs(lat) > r90:
        raise ValueError(f"standoff {standoff:g} m on this side needs a reach of {abs(lat):g} m at "
                         f"theta_2 = 90 deg; the arm has {r90:g} m")
    return math.sqrt(r90 * r90 - lat * lat)


def tangent_angle(theta_1: float, theta_2: float, theta_3: float, e_3: float) -> float:
    """Direction of the seam tangent at R in the platform frame, 1phi_t = phi_R - phi_P.

    Parameters
    ----------
    theta_1, theta_2, theta_3 : float
        Joint angles [rad].
    e_3 : float
        Heading error phi_R - phi_E [rad].

    Returns
    -------
    float
        theta_1 + theta_2 + theta_3 - pi/2 + e_3 [rad] (not wrapped).
    """
    return theta_1 + theta_2 + theta_3 - 0.5 * math.pi + e_3


def steer_angle(v_t: float, v_n: float, v_steer: float) -> float:
    """The heading's angle from the seam tangent for a velocity (v_t along it, v_n across it):
    atan(v_n v_t / (v_t^2 + v_steer^2)), forward or backing up, whichever is nearer the tangent, and
    the tangent itself where the velocity has no part along the seam (docs/model.md §6.5).

    Parameters
    ----------
    v_t, v_n : float
        The velocity along and across the seam tangent [m/s].
    v_steer : float
        Along-seam speed below which the angle turns back to the tangent [m/s].

    Returns
    -------
    float
        The angle [rad], within +/- pi/2.
    """
    return math.atan(v_n * v_t / (v_t * v_t + v_steer * v_steer))


def steer(vdx: float, vdy: float, tangent: float, k_phi: float, heading_max: float,
          omega_max: float, v_steer: float, omega_ff: float = 0.0,
          turn: tuple[float, float] | None = None) -> tuple[float, float]:
    """The platform twist toward a desired velocity, its heading kept near the seam's direction.

    With V_d split along the seam tangent (V_t) and across it (V_n), the heading target
    is the tangent turned by psi = atan(V_n V_t / (V_t^2 + v_steer^2)), clamped to
    +/- ``heading_max``: the direction that gives the wanted lateral speed while driving
    forward or backing up along the seam (psi = atan(V_n / V_t) for |V_t| >> v_steer),
    continuous in V_d, and the tangent itself when V_d has no part along the seam.  The
    yaw rate omega_ff + k_phi (target - heading) is limited to +/- ``omega_max``.  So the
    platform never turns about and joint 1 does not wind up (docs/model.md §6.5).

    Parameters
    ----------
    vdx, vdy : float
        Desired platform velocity in frame 1 [m/s].
    tangent : float
        Seam tangent direction in frame 1 [rad] (:func:`tangent_angle`).
    k_phi : float
        Heading gain [1/s].
    heading_max : float
        Largest angle between the heading target and the seam tangent [rad], in (0, pi/2).
    omega_max : float
        Largest yaw rate commanded [rad/s].
    v_steer : float
        Along-seam speed below which the heading target turns back to the tangent [m/s].
    omega_ff : float
        Feed-forward yaw rate: how fast the tangent turns in the world [rad/s].
    turn : (float, float), optional
        The heading error allowed [rad] (joint 1's room, :func:`planned_twist`); outside it the error is
        clamped and the feed-forward dropped.

    Returns
    -------
    (v_P, omega_P) : tuple of float
        v_P = vdx [m/s] (the part of V_d the base can realise), omega_P [rad/s].
    """
    c, s = math.cos(tangent), math.sin(tangent)
    v_t, v_n = vdx * c + vdy * s, -vdx * s + vdy * c
    off = max(-heading_max, min(heading_max, steer_angle(v_t, v_n, v_steer)))
    err = wrap(tangent + off)
    if turn is not None and not turn[0] <= err <= turn[1]:
        # joint 1 near its limit: turn no further than it allows, back toward it (docs/model.md §6.7)
        err = max(turn[0], min(turn[1], err))
        omega_ff = 0.0
    omega = omega_ff + k_phi * err
    return vdx, max(-omega_max, min(omega_max, omega))


def bearing_error(theta_1: float, theta_2: float, theta_3: float, e_3: float, standoff: float, side: float,
                  l_1: float, l_2: float, l_3: float) -> float:
    """Angle from the platform's bearing (seen from the wrist J3) to its target bearing.

    Parameters
    ----------
    theta_1, theta_2, theta_3 : float
        Joint angles [rad].
    e_3 : float
        Heading error phi_R - phi_E [rad]: with the joint angles it gives the seam tangent at R
        in the platform frame.
    standoff : float
        Distance d of the platform centre from the seam [m].
    side : float
        -1: right of the welding direction, +1: left.
    l_1, l_2, l_3 : float
        Link lengths [m].

    Returns
    -------
    float
        beta in (-pi, pi] [rad]; positive: the platform should turn counter-clockwise about J3.
    """
    tangent = tangent_angle(theta_1, theta_2, theta_3, e_3)
    a = trail(standoff, side, l_1, l_2, l_3)
    wanted = tangent + math.atan2(side * standoff + l_3, -a)           # -a t + (sigma d + l_3) n
    x_J, y_J = arm.wrist(theta_1, theta_2, l_1, l_2)
    return wrap(wanted - math.atan2(-y_J, -x_J))


def platform_twist(theta_1: float, theta_2: float, theta_3: float, dtheta_1: float, dtheta_2: float,
                   v_P: float, omega_P: float, e_3: float, omega_R: float, standoff: float, side: float,
                   k_b: float, v_turn_max: float, l_1: float, l_2: float, theta_saf: float, v_comp_in: float,
                   v_comp_out: float, k_phi: float, delta: float, l_3: float, heading_max: float,
                   omega_max: float, v_steer: float) -> tuple[float, float]:
    """Commanded platform twist of the seam-standoff law.

    The Case 2 law (:func:`avoidance.platform_twist`: follow J3, drive theta_2 toward
    90 deg) plus a velocity about J3 that turns the platform's bearing toward the
    target bearing, at most ``v_turn_max``; steered by :func:`steer`, so the heading
    stays within ``heading_max`` of the seam tangent.

    Parameters
    ----------
    theta_1, theta_2, theta_3 : float
        Joint angles [rad].
    dtheta_1, dtheta_2 : float
        Joint 1 and 2 rates applied over the last step [rad/s].
    v_P : float
        Platform forward speed realised over the last step [m/s].
    omega_P : float
        Platform yaw rate realised over the last step [rad/s].
    e_3 : float
        Heading error phi_R - phi_E [rad].
    omega_R : float
        Reference yaw rate: how fast the target bearing turns [rad/s].
    standoff : float
        Distance d of the platform centre from the seam [m].
    side : float
        -1: right of the welding direction, +1: left.
    k_b : float
        Bearing gain [1/s].
    v_turn_max : float
        Largest speed of the platform about J3 [m/s].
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
    l_3 : float
        Length of link 3 [m].
    heading_max : float
        Largest angle between the heading target and the seam tangent [rad].
    omega_max : float
        Largest yaw rate commanded [rad/s].
    v_steer : float
        Along-seam speed below which the heading target turns back to the tangent [m/s].

    Returns
    -------
    (v_P, omega_P) : tuple of float
        Commanded forward speed [m/s] and yaw rate [rad/s].
    """
    vjx, vjy = avoidance.wrist_absolute_velocity(theta_1, theta_2, dtheta_1, dtheta_2, v_P, omega_P, l_1, l_2)
    x, y = arm.wrist(theta_1, theta_2, l_1, l_2)
    R = math.hypot(x, y)
    gain = avoidance.switch(theta_2, delta) * avoidance.compensation_speed(theta_2, theta_saf,
                                                                          v_comp_in, v_comp_out) / R
    beta = bearing_error(theta_1, theta_2, theta_3, e_3, standoff, side, l_1, l_2, l_3)
    v_turn = max(-v_turn_max, min(v_turn_max, R * (omega_R + k_b * beta)))
    # P - J3 = -(x, y); turning it counter-clockwise moves P along k x (P - J3) = (y, -x)
    vdx = vjx + gain * x + v_turn * y / R
    vdy = vjy + gain * y - v_turn * x / R
    return steer(vdx, vdy, tangent_angle(theta_1, theta_2, theta_3, e_3), k_phi, heading_max, omega_max,
                 v_steer, omega_R)


def planned_twist(theta_1: float, theta_2: float, theta_3: float, dtheta_1: float, dtheta_2: float,
                  v_P: float, omega_P: float, e_3: float, omega_R: float, v_R: float,
                  placement: tuple[float, float, float, float, float, float], k_b: float, v_turn_max: float,
                  l_1: float, l_2: float, theta_saf: float, v_comp_in: float, v_comp_out: float, k_phi: float,
                  delta: float, heading_max: float, omega_max: float, v_steer: float,
                  theta_1_guard: tuple[float, float] | None = None) -> tuple[float, float]:
    """Commanded platform twist that tracks the planned placement (docs/model.md §6.7).

    The law of :func:`platform_twist` with its two targets taken from the plan instead of the
    fixed nominal: the reach |P - J3| toward r (the Case 2 sign rule about theta_2 of r, plus the
    feed-forward dr/ds v_R), the bearing toward gamma (feed-forward omega_R + dgamma/ds v_R), and
    the heading kept near the planned path's direction (the seam tangent turned by psi) instead of
    the seam tangent, so the base can move where the plan goes, sideways to the seam included.

    Parameters
    ----------
    theta_1, theta_2, theta_3, dtheta_1, dtheta_2, v_P, omega_P, e_3, omega_R :
        As :func:`platform_twist`.
    v_R : float
        Rate of the plan's coordinate: the sensor's dsigma_R [m/s], the rate of R's progress
        (docs/model.md §6.7, §7.2; v_R where the progress is arc length).
    placement : tuple of float
        ``Plan.at(sigma_R)``: (gamma [rad], r [m], psi [rad], and their slopes per metre of progress:
        dgamma/ds [rad/m], dr/ds, dpsi/ds [rad/m]).
    k_b, v_turn_max, l_1, l_2, theta_saf, v_comp_in, v_comp_out, k_phi, delta, heading_max, omega_max, v_steer :
        As :func:`platform_twist`.
    theta_1_guard : (float, float), optional
        The band joint 1 is kept in by the base's turning [rad]: :func:`theta_1_band` of the verdict's range
        with THETA_1_GUARD_MARGIN_DEG; default +/-THETA_1_GUARD.

    Returns
    -------
    (v_P, omega_P) : tuple of float
        Commanded forward speed [m/s] and yaw rate [rad/s].
    """
    lo, hi = (-THETA_1_GUARD, THETA_1_GUARD) if theta_1_guard is None else theta_1_guard
    gamma, r, psi, d_gamma, d_r, d_psi = placement
    vjx, vjy = avoidance.wrist_absolute_velocity(theta_1, theta_2, dtheta_1, dtheta_2, v_P, omega_P, l_1, l_2)
    x, y = arm.wrist(theta_1, theta_2, l_1, l_2)
    R = math.hypot(x, y)
    cos_t2 = (r * r - l_1 * l_1 - l_2 * l_2) / (2.0 * l_1 * l_2)
    theta_2_plan = math.acos(max(-1.0, min(1.0, cos_t2)))
    # dR/dt = -c: toward r at the Case 2 speeds, plus the plan's own rate dr/ds v_R
    c = avoidance.switch(theta_2 - theta_2_plan + 0.5 * math.pi, delta) * avoidance.compensation_speed(
        theta_2, theta_saf, v_comp_in, v_comp_out) - d_r * v_R
    tangent = tangent_angle(theta_1, theta_2, theta_3, e_3)
    beta = wrap(tangent + gamma - math.atan2(-y, -x))
    v_turn = max(-v_turn_max, min(v_turn_max, R * (omega_R + d_gamma * v_R + k_b * beta)))
    vdx = vjx + c * x / R + v_turn * y / R
    vdy = vjy + c * y / R - v_turn * x / R
    # turning the base by a turns joint 1 by -a: keep theta_1 - a within [lo, hi]
    return steer(vdx, vdy, tangent + psi, k_phi, heading_max, omega_max, v_steer, omega_R + d_psi * v_R,
                 (theta_1 - hi, theta_1 - lo))

