"""Where the platform can be along the whole seam: the planned placement and the pre-run check
(docs/model.md §6.7, §6.8).

The seam is known before the run (the sensor's ``seam`` parameter), so the platform can plan.  At
every sample s_k of the seam the torch is on C(s_k), square to the seam, so the wrist is at
J3(s_k) = C(s_k) - l_3 n(s_k).  A placement is the platform centre in polar coordinates about J3 in
the seam frame (tangent t, left normal n):

    P(s) = J3(s) + r(s) (cos(phi(s) + gamma(s)), sin(phi(s) + gamma(s))),   r = R(theta_2) (eq. 19)

It is *admissible* when the disc of radius b + wheel_clearance + margin about P holds no point of the
whole seam and P's nearest seam point has the platform on its side: then both wheels, whatever the
heading, are at least wheel_clearance + margin off the seam on that side.  theta_2 is kept in
[50, 130] deg, so the arm is within reach with 20 deg to spare to the verdict's [30, 150] deg.

:func:`plan` picks, by dynamic programming over the samples, the admissible sequence nearest the
nominal placement of docs/model.md §6.5 (theta_2 = 90 deg, the platform ``standoff`` beside the seam,
trailing the torch) whose bearing turns by a bounded angle per sample (or, where the seam turns sharply and
that plan is refused, holds its world bearing: the inside of a sharp turn), then smooths it.  Where no
admissible sequence exists, :class:`PlacementError` names the seam position, the wheel and a side
that works (:func:`check`).  Bounded work: at most :data:`MAX_PLAN_SAMPLES` samples per seam.
Standard library only (the FMUs carry this module).
"""
from __future__ import annotations

import bisect
import functools
import math

from .seam import Seam
from .standoff import THETA_1_LIMITS, THETA_1_PLAN_MARGIN_DEG, steer_angle, theta_1_band
from .plan import Plan, ProgressPlan
from .seam_index import SeamIndex
from .timing import SIGMA_RATE, progress_law

__all__ = ["PlacementError", "SeamIndex", "Plan", "ProgressPlan", "plan", "by_progress", "progressed",
           "SUGGESTED_STANDOFF", "suggested_standoff", "faster_v_turn_max", "slope", "slope_max", "check",
           "nominal_bearing", "joint_1", "plan_band", "THETA_1_PLAN_DEG",
           "MAX_PLAN_SAMPLES", "PLAN_SPACING", "MARGIN", "THETA_2_RINGS_DEG", "PROGRESS_SPACING", "PLAN_SPEED_SHARE",
           "START_OFF_MAX"]

MAX_PLAN_SAMPLES = 4000
"""Samples of one seam's plan at most (the spacing grows beyond PLAN_SPACING * MAX_PLAN_SAMPLES)."""
PLAN_SPACING = 0.02         # m between plan samples
SUGGESTED_STANDOFF = {"right": 0.34, "left": 0.20}
"""m: the standoff a refusal suggests on each side (the shipped scenarios'; the arm reaches less far on the left)."""
MARGIN = 0.015              # m kept beyond wheel_clearance in the plan: the platform's tracking error
THETA_2_RINGS_DEG = (90.0, 75.0, 105.0, 60.0, 120.0, 50.0, 130.0)
"""theta_2 of the placements tried, in order of preference [deg]."""
THETA_3_PLAN_DEG = (-165.0, 165.0)
"""deg: the band a plan planned with ``turns`` must keep joint 3 in, else it is refused: the verdict's default
+/-170 deg less 5 deg for the platform's lag behind the plan (measured 1.6 to 3.8 deg); the loader's prediction of
the run checks the joint against the verdict's range itself (docs/model.md §6.7, joint 3; §6.9)."""
THETA_3_DP_DEG = (-160.0, 160.0)
"""deg: where a plan with ``turns`` leaves THETA_3_PLAN_DEG, the band its placements are chosen in when planned
again: THETA_3_PLAN_DEG less 5 deg for the smoothing of the chosen placements (docs/model.md §6.7, joint 3)."""
_N_BEARINGS = 48            # bearings tried per sample (7.5 deg apart)
_STEP_MAX = 1               # bearing grid steps per sample at most (7.5 deg per 20 mm)
_W_BEARING, _W_THETA, _W_STEP = 1.0, 4.0, 2.0     # cost weights (rad^2)
_SMOOTH = 0.10              # m: half-width of the moving average over the chosen placements
PSI_MAX = math.radians(110.0)   # largest angle of the planned heading from the seam tangent
PROGRESS_SPACING = 0.002     # m of progress between the samples of a plan by progress
PROGRESS_SMOOTH = 0.11       # m of progress: half-width of the moving average over a plan by progress
PLAN_SPEED_SHARE = 0.75
"""The share of v_turn_max a plan's own motion may take at the default progress rate (docs/model.md §6.7):
the rest is left to the bearing loop's feedback and to a weld faster than the default."""
THETA_2_PROGRESS_DEG = (40.0, 140.0)   # deg: the band a plan by progress keeps theta_2 in (the verdict's is [30, 150])
THETA_2_COMFORT_DEG = (50.0, 130.0)
"""deg: where the speed bound's mean schedule takes theta_2 outside this band, the schedule is chosen
(:func:`_scheduled`): the closed loop lags a plan moving at the bound by up to 30 deg more (docs/model.md §6.7)."""
SCHEDULE_GRID = 2           # schedule positions per step of the speed bound
SCHEDULE_LAG = 0.1          # m: the schedule's departure from the mean costs as much as 1 rad of theta_2 outside
SCHEDULE_LAG_WEIGHT = 0.01  # ... the comfort band per (SCHEDULE_LAG / 0.1)^2 ... (see _scheduled)
SEARCH_SPACING = 0.01       # m of progress between the samples of the searched placement (_searched)
SEARCH_BEARINGS = 96        # bearings about the wrist per turn in the search (3.75 deg)
SEARCH_RING = 0.008         # m between the reaches tried in the search
_W_SEARCH_90, _W_SEARCH_MOVE = 0.01, 0.02    # search cost weights: theta_2 off 90 deg (rad^2), motion ((step/bound)^2)
SEARCH_ROOM = 0.05          # m beyond b + wheel_clearance + MARGIN that the search prefers to keep ...
_W_SEARCH_ROOM = 0.01       # ... at this cost per sample at the bound ((1 - room / SEARCH_ROOM)^2)
START_OFF_MAX = 0.05
"""m: a plan by progress that starts farther than this from the plan by arc length's start (where the
platform starts) is searched again from there (:func:`_searched`, docs/model.md §6.7, *The placement searched*)."""
FASTER_SHARE = 1.25
"""Where no plan by progress exists on either side, :func:`check` tries this side again with v_turn_max this many
times the given one and, where a plan exists then, suggests it (docs/model.md §6.7, the speed bound)."""
MAX_SEARCH_STATES = 400_000
"""Placements the search visits at most (else no searched plan)."""
MAX_SCHEDULE_STATES = 2_000_000
"""Positions the schedule's dynamic programming visits at most (else the mean schedule is kept)."""
THETA_1_PLAN_DEG = tuple(math.degrees(a) for a in theta_1_band(THETA_1_LIMITS, THETA_1_PLAN_MARGIN_DEG))
"""deg: the band a plan keeps joint 1 in by default, +/-140 deg: the verdict's default limits (+/-170 deg) less
THETA_1_PLAN_MARGIN_DEG for the platform's lag behind the planned heading (docs/model.md §6.7, joint 1); a plan
given the verdict's range (``theta_1_limits``) keeps joint 1 in :func:`~weldcosim.laws.standoff.theta_1_band`
of it instead."""
MAX_PROGRESS_SAMPLES = 4 * MAX_PLAN_SAMPLES
"""Samples of one plan by progress at most (the spacing grows beyond)."""


class PlacementError(ValueError):
    """No placement keeps the wheels off the seam with the arm in reach.

    Parameters
    ----------
    message : str
        What fails, where, and what works.
    s, x, y : float
        Arc length [m] and world position [m] of the seam point where it fails.
    wheel : str
        ``"left"`` or ``"right"``: the wheel of the nominal placement nearest the seam there.
    clearance : float
        That wheel's signed clearance there [m] (negative: across the seam).
    suggestion : dict, optional
        The platform controller's parameters to change that :func:`check` found a plan with, e.g.
        ``{"side": "right", "standoff": 0.34}`` or ``{"v_turn_max": 0.025}``; None where it found none.
    hint : str, optional
        The suggestion's words, the end of ``message`` (the loader replaces them where its prediction of
        the run refuses the suggestion, docs/model.md §6.9).
    """

    joint_3 = False
    """True where the plan was refused for joint 3 (docs/model.md §6.7, joint 3)."""

    def __init__(self, message: str, s: float, x: float, y: float, wheel: str, clearance: float,
                 suggestion: dict | None = None, hint: str | None = None) -> None:
        super().__init__(message)
        self.s, self.x, self.y, self.wheel, self.clearance = s, x, y, wheel, clearance
        self.suggestion, self.hint = suggestion, hint


def nominal_bearing(standoff: float, side: float, l_1: float, l_2: float, l_3: float) -> float:
    """Bearing gamma_0 of the nominal placement about J3 from the seam tangent (docs/model.md §6.5).

    P - J3 = -a t + (side d + l_3) n with a = sqrt(R90^2 - (side d + l_3)^2).

    Parameters
    ----------
    standoff : float
        Distance d of the platform centre from the seam [m].
    side : float
        -1: right of the welding direction, +1: left.
    l_1, l_2, l_3 : float
        Link lengths [m].

    Returns
    -------
    float
        gamma_0 [rad].
    """
    r90 = math.sqrt(l_1 * l_1 + l_2 * l_2)
    lat = side * standoff + l_3
    a = math.sqrt(max(0.0, r90 * r90 - lat * lat))
    return math.atan2(lat, -a)


def _reach(theta_2, l_1, l_2):
    return math.sqrt(l_1 * l_1 + l_2 * l_2 + 2.0 * l_1 * l_2 * math.cos(theta_2))


def _wrap(a):
    return a - 2.0 * math.pi * math.floor((a + math.pi) / (2.0 * math.pi))


def slope(p: Plan) -> float:
    """The largest distance the plan's placement moves per unit of its coordinate, sample to sample [m/m].

    Parameters
    ----------
    p : Plan
        A plan.

    Returns
    -------
    float
    """
    q, s = p.points, p.s
    return max((math.hypot(q[k + 1][0] - q[k][0], q[k + 1][1] - q[k][1]) / (s[k + 1] - s[k])
                for k in range(len(s) - 1)), default=0.0)


def slope_max(v_turn_max: float) -> float:
    """The farthest a tracked plan's placement moves per metre of R's progress [m/m] (docs/model.md §6.7):
    PLAN_SPEED_SHARE·v_turn_max / SIGMA_RATE (2 m/m at the defaults).

    Parameters
    ----------
    v_turn_max : float
        The platform's largest speed about the wrist [m/s].

    Returns
    -------
    float
    """
    return PLAN_SPEED_SHARE * v_turn_max / SIGMA_RATE


def by_progress(p: Plan, seam: Seam, l_1: float, l_2: float, l_3: float, side: float, b: float,
                wheel_clearance: float, slope_max: float, theta_1_limits: tuple[float, float] | None = None
                ) -> Plan | None:
    """The plan the platform tracks, indexed by the sensor's progress sigma_R (docs/model.md §6.7).

    Where sigma is arc length (:func:`weldcosim.laws.timing.progress_law` uniform) and the plan by arc
    length ``p`` moves its placement at most ``slope_max`` per metre, ``p`` itself; else :func:`progressed`,
    or where that keeps no placement off the seam, ``p`` where sigma is arc length and None elsewhere
    (then :func:`check` with ``slope_max`` refuses the run, §6.8: no silent fallback to §6.5's law).
    Where that leaves THETA_2_COMFORT_DEG, the schedule chosen (:func:`_scheduled`); where that cannot start
    within START_OFF_MAX of ``p``'s start, the placement searched from there (:func:`_searched`), if it keeps
    the bounds (§6.7, the placement searched; :func:`check` also searches where neither the chords nor the swing
    keep them and no side works otherwise: the speed bound, named where it binds).

    Parameters
    ----------
    p, seam, l_1, l_2, l_3, side, b, wheel_clearance, slope_max, theta_1_limits :
        As :func:`progressed`.

    Returns
    -------
    Plan or None
    """
    return _by_progress(p, seam, l_1, l_2, l_3, side, b, wheel_clearance, slope_max, theta_1_limits)[0]


def _by_progress(p, seam, l_1, l_2, l_3, side, b, wheel_clearance, slope_max, theta_1_limits=None, rescue=False):
    """:func:`by_progress`, and where it gives None, why: (s [m], what, (x, y, heading) of the placement).
    ``rescue``: where neither the chords nor the swing keep the bounds, the placement searched from the start
    (:func:`check` asks it only where no side works without it, docs/model.md §6.7, the speed bound)."""
    uniform = progress_law(seam).uniform
    if uniform and slope(p) <= slope_max:
        return p, None
    args = (p, seam, l_1, l_2, l_3, side, b, wheel_clearance, slope_max)
    q, why = _progressed(*args, theta_1_limits=theta_1_limits)
    if q is None:       # the chords between the samples cut the seam: swing round the turns instead (§6.7)
        q = _progressed(*args, swing=True, theta_1_limits=theta_1_limits)[0]
    if q is not None and not _comfortable(q, l_1, l_2):
        # a plan exists, but asks theta_2 outside the comfort band: the schedule chosen, where it gives a plan
        # (chords, else swung), else this one (§6.7, the schedule chosen); where none exists, none is made
        q = (_progressed(*args, theta_1_limits=theta_1_limits, choose=True)[0]
             or _progressed(*args, swing=True, theta_1_limits=theta_1_limits, choose=True)[0] or q)
        if math.dist(q.points[0], p.points[0]) > START_OFF_MAX:
            # nor can the schedule chosen start where the plan by arc length does, where the platform starts:
            # the placement searched by progress from there instead, where one exists (§6.7, the search)
            q = _from_start(args, theta_1_limits) or q
    elif q is None and rescue and not uniform:
        # neither the chords nor the swing keep the bounds (round a small box the path they follow is too long
        # for the speed bound): the placement searched from the platform's start, where one exists (§6.7)
        q = _from_start(args, theta_1_limits)
    return (q, None) if q is not None else ((p, None) if uniform else (None, why))


def _from_start(args, theta_1_limits):
    """The plan by progress along the placement searched (:func:`_searched`) where it keeps the bounds and starts
    within START_OFF_MAX of the plan by arc length's start; else None (``args``: :func:`_progressed`'s first)."""
    path = _searched(*args, theta_1_limits)
    found = None if path is None else _progressed(*args, theta_1_limits=theta_1_limits, searched=path)[0]
    return found if found is not None and math.dist(found.points[0], args[0].points[0]) <= START_OFF_MAX else None


def _rescued(seam, sign, standoff, l_1, l_2, l_3, b, wheel_clearance, slope_max, theta_1_limits):
    """:func:`check`'s last resort where no side works: the plan by progress of :func:`_by_progress` with
    ``rescue`` (the placement searched where the chords and the swing fail); PlacementError where there is none."""
    s = Seam.from_json(seam) if isinstance(seam, str) else seam
    p = plan(seam, sign, standoff, l_1, l_2, l_3, b, wheel_clearance, theta_1_limits)
    q, why = _by_progress(p, s, l_1, l_2, l_3, sign, b, wheel_clearance, slope_max, theta_1_limits, rescue=True)
    if q is None:
        _fail(s, SeamIndex(s), why[0], sign, standoff, l_1, l_2, l_3, b, why[1], why[2])
    return q


def faster_v_turn_max(v_turn_max: float) -> float:
    """The v_turn_max a refusal tries where the speed bound binds [m/s]: FASTER_SHARE times the given one,
    rounded up to 5 mm/s (docs/model.md §6.7, the speed bound).

    Parameters
    ----------
    v_turn_max : float
        [m/s].

    Returns
    -------
    float
    """
    return math.ceil(FASTER_SHARE * v_turn_max / 0.005 - 1e-9) * 0.005


def suggested_standoff(side: str, l_1: float, l_2: float, l_3: float) -> float:
    """The standoff a refusal suggests on ``side`` [m]: SUGGESTED_STANDOFF there, within the arm's reach
    (0.95 of R90 + l_3 on the right, of R90 - l_3 on the left), to the cm.

    Parameters
    ----------
    side : str
        ``"right"`` or ``"left"``.
    l_1, l_2, l_3 : float
        Link lengths [m].

    Returns
    -------
    float
    """
    r90 = math.hypot(l_1, l_2)
    reach = r90 + l_3 if side == "right" else r90 - l_3
    return round(min(SUGGESTED_STANDOFF[side], 0.95 * reach), 2)


def _faster(seam, sign, standoff, l_1, l_2, l_3, b, wheel_clearance, slope_max, theta_1_limits):
    """Where only the speed bound keeps this side's plan by progress from existing (docs/model.md §6.7, the
    speed bound): (the hint naming the v_turn_max of :func:`faster_v_turn_max` with which it exists, that
    v_turn_max); else None."""
    v = slope_max * SIGMA_RATE / PLAN_SPEED_SHARE           # the v_turn_max of slope_max (:func:`slope_max`)
    faster = faster_v_turn_max(v)
    try:
        # the argument hides the function slope_max: its value at v_turn_max = faster
        _rescued(seam, sign, standoff, l_1, l_2, l_3, b, wheel_clearance, PLAN_SPEED_SHARE * faster / SIGMA_RATE,
                 theta_1_limits)
    except PlacementError:
        return None
    return (f"no side works at v_turn_max = {v:g} m/s: the placement would have to move faster than the platform's "
            f"speed bound allows ({1e3 * PLAN_SPEED_SHARE * v:.0f} mm/s); v_turn_max = {faster:g} m/s works on this "
            f"side"), faster


def progressed(p: Plan, seam: Seam, l_1: float, l_2: float, l_3: float, side: float, b: float,
               wheel_clearance: float, slope_max: float, theta_1_limits: tuple[float, float] | None = None
               ) -> ProgressPlan | None:
    """The plan ``p`` by R's progress sigma (docs/model.md §6.7, §7.2).

    The arc-length plan's world placements P(s_k) are joined by straight lines in s; R is at s(sigma)
    (the progress law), so the placement wanted at sigma is P(s(sigma)): it moves with R while R
    travels and is still while R turns on the spot at a corner.  Averaged over ±PROGRESS_SMOOTH of
    progress (as far as the wheels stay b + wheel_clearance + MARGIN off and theta_2 in
    THETA_2_PROGRESS_DEG), the swing round a corner is spread over the turn and the travel either side.
    Then its speed is bounded (:func:`_bounded`): it moves at most ``slope_max`` metres per metre of
    progress, so at most slope_max·dsigma_R/dt.  The heading is the axis along which that placement
    moves, forward or backing up, whichever is nearer R's tangent (within 90 deg of it), held where it
    barely moves.  At each sample (every PROGRESS_SPACING) it is put back in R's frame at sigma:
    γ = ∠(P − J3(σ)) − φ_R(σ), r = |P − J3(σ)|, ψ = heading − φ_R(σ) (within ±PSI_MAX),
    J3(σ) = C(σ) − l_3·n(φ_R(σ)).

    Parameters
    ----------
    p : Plan
        The plan by arc length (:func:`plan`).
    seam : Seam
        Its seam.
    l_1, l_2, l_3 : float
        Link lengths [m].
    side : float
        -1: the platform on the right, +1: the left.
    b, wheel_clearance : float
        Half the wheel track and the least wheel distance from the seam [m].
    slope_max : float
        The farthest the placement moves per metre of progress [m/m] (PLAN_SPEED_SHARE·v_turn_max /
        SIGMA_RATE: 2 m/m, 15 mm/s at the default rates, docs/model.md §6.7).
    theta_1_limits : (float, float), optional
        The joint-1 range the verdict checks [rad] (default: its default, +/-170 deg): the plan keeps joint 1
        THETA_1_PLAN_MARGIN_DEG inside it.

    Returns
    -------
    ProgressPlan or None
        None when the placements between the samples come nearer the seam than b + wheel_clearance,
        ask theta_2 outside [40, 140] deg, or take joint 1 beyond THETA_1_PLAN_DEG whatever the heading:
        then no plan by progress is given.
    """
    return _progressed(p, seam, l_1, l_2, l_3, side, b, wheel_clearance, slope_max, theta_1_limits=theta_1_limits)[0]


def _progressed(p, seam, l_1, l_2, l_3, side, b, wheel_clearance, slope_max, swing=False, theta_1_limits=None,
                choose=False, searched=None):
    """:func:`progressed`, and where it gives None, why: (s [m], what, (x, y, heading) of the placement).

    ``swing``: the placement wanted at sigma is the plan's gamma and r at s(sigma) about R's wrist at
    sigma, so while R turns on the spot it swings round the wrist at the plan's reach instead of running
    along the chord between the samples either side of the turn.  ``choose``: where the speed bound's mean
    schedule leaves THETA_2_COMFORT_DEG, the schedule chosen by :func:`_scheduled` (docs/model.md §6.7).
    ``searched``: (progress samples, world placements) of :func:`_searched`, straight between them, in place of
    the arc-length plan's placements."""
    law = progress_law(seam)
    end = seam.length if law.uniform else law.end_time
    n = max(1, min(MAX_PROGRESS_SAMPLES, int(math.ceil(end / PROGRESS_SPACING))))
    sig = [end * k / n for k in range(n + 1)]
    dsig = end / n
    px, py = [q[0] for q in p.points], [q[1] for q in p.points]

    def world(s):       # the arc-length plan's P at s, straight between its samples
        s_k = p.s
        i = max(0, min(bisect.bisect_right(s_k, s) - 1, len(s_k) - 2))
        u = max(0.0, min(1.0, (s - s_k[i]) / (s_k[i + 1] - s_k[i])))
        return px[i] + u * (px[i + 1] - px[i]), py[i] + u * (py[i + 1] - py[i])
    refs = [(*seam.at(q)[:3], q) for q in sig] if law.uniform else [law.reference(q)[:4] for q in sig]
    raw = ([_place(ref[:3], l_3, *Plan.at(p, ref[3])[:2]) for ref in refs] if swing else
           [_polyline_at(*searched, q) for q in sig] if searched is not None else [world(ref[3]) for ref in refs])
    wrists = [(x + l_3 * math.sin(phi), y - l_3 * math.cos(phi)) for x, y, phi, _ in refs]
    index = SeamIndex(seam)
    r_lo = _reach(math.radians(THETA_2_PROGRESS_DEG[1]), l_1, l_2)
    r_hi = _reach(math.radians(THETA_2_PROGRESS_DEG[0]), l_1, l_2)
    half = int(round(PROGRESS_SMOOTH / dsig))
    comfort = [_reach(math.radians(t), l_1, l_2) for t in reversed(THETA_2_COMFORT_DEG)]

    def cost(x, y, k):      # of the placement (x, y) at sample k: theta_2 outside the comfort band (§6.7)
        r = math.hypot(x - wrists[k][0], y - wrists[k][1])
        if not r_lo <= r <= r_hi:
            return None
        if comfort[0] <= r <= comfort[1]:
            return 0.0
        t2 = math.acos(max(-1.0, min(1.0, (r * r - l_1 * l_1 - l_2 * l_2) / (2.0 * l_1 * l_2))))
        return min(abs(t2 - math.radians(THETA_2_COMFORT_DEG[0])), abs(t2 - math.radians(THETA_2_COMFORT_DEG[1]))) ** 2

    def clear(x, y):
        return index.distance(x, y, side)[0] >= b + wheel_clearance + MARGIN
    def measured(sx, sy):   # reach at each sample, least clearance, and whether both keep their bounds
        rr = [math.hypot(wx - jx, wy - jy) for wx, wy, (jx, jy) in zip(sx, sy, wrists)]
        least = min(index.distance(wx, wy, side)[0] for wx, wy in zip(sx, sy))
        return rr, least, least >= b + wheel_clearance + MARGIN and r_lo <= min(rr) and max(rr) <= r_hi
    while True:     # averaged over +/- PROGRESS_SMOOTH as far as the wheels stay off and theta_2 in its band
        # a searched path keeps its start, where the platform is: the window shrinks at the ends (§6.7)
        sx, sy = _bounded(_moving_average([q[0] for q in raw], half, searched is not None),
                          _moving_average([q[1] for q in raw], half, searched is not None), slope_max * dsig)
        if choose and any(cost(wx, wy, k) != 0.0 for k, (wx, wy) in enumerate(zip(sx, sy))):
            # the mean schedule leaves the comfort band: the schedule chosen, on the path averaged with the
            # window shrinking at the ends, so that it starts and ends where the plan by arc length does (§6.7)
            q = _scheduled(_moving_average([q[0] for q in raw], half, True),
                           _moving_average([q[1] for q in raw], half, True), slope_max * dsig, cost, clear)
            if q is not None:
                sx, sy = q
        rr, least, kept = measured(sx, sy)
        if kept or half == 0:
            break
        half //= 2
    if least < b + wheel_clearance:
        k = min(range(n + 1), key=lambda i: index.distance(sx[i], sy[i], side)[0])
        return None, (refs[k][3], f"the placement followed by R's progress (through its dwells and slowing) comes "
                      f"{1e3 * least:.0f} mm from the seam, b + wheel_clearance = "
                      f"{1e3 * (b + wheel_clearance):.0f} mm asked", (sx[k], sy[k], refs[k][2]))
    if not r_lo <= min(rr) <= max(rr) <= r_hi:
        k = next(i for i, q in enumerate(rr) if not r_lo <= q <= r_hi)
        t2 = math.degrees(math.acos(max(-1.0, min(1.0, (rr[k] ** 2 - l_1 * l_1 - l_2 * l_2) / (2.0 * l_1 * l_2)))))
        return None, (refs[k][3], f"the placement followed by R's progress asks theta_2 = {t2:.0f} deg, outside "
                      f"[{THETA_2_PROGRESS_DEG[0]:g}, {THETA_2_PROGRESS_DEG[1]:g}] deg", (sx[k], sy[k], refs[k][2]))
    # the heading: the axis the placement moves along, forward or backing up, whichever is nearer R's tangent,
    # turned back to it where the placement moves across it (§6.5's steer rule, with slopes per metre of
    # progress for velocities, 0.1 for v_steer): within 90 deg of the tangent.  Chosen by continuity in the
    # world alone it ended 180 deg off after a turn, held at PSI_MAX, and the platform could not follow (§6.7)
    heading: list[float] = []
    hold = 0.1
    for k in range(n + 1):
        i, j = max(0, k - 1), min(n, k + 1)
        vx, vy = (sx[j] - sx[i]) / (dsig * (j - i)), (sy[j] - sy[i]) / (dsig * (j - i))
        if heading and math.hypot(vx, vy) <= hold:
            heading.append(heading[-1])         # held where the placement barely moves
            continue
        phi = refs[k][2]
        v_t, v_n = vx * math.cos(phi) + vy * math.sin(phi), -vx * math.sin(phi) + vy * math.cos(phi)
        h = phi + steer_angle(v_t, v_n, hold)
        if heading:
            h += 2.0 * math.pi * round((heading[-1] - h) / (2.0 * math.pi))
        heading.append(h)
    heading = _moving_average(heading, max(1, half // 4))
    gam: list[float] = []
    psi: list[float] = []
    for (x, y, phi, _), wx, wy, (jx, jy), h in zip(refs, sx, sy, wrists, heading):
        g, q = math.atan2(wy - jy, wx - jx) - phi, h - phi
        if gam:         # continuous
            g += 2.0 * math.pi * round((gam[-1] - g) / (2.0 * math.pi))
            q += 2.0 * math.pi * round((psi[-1] - q) / (2.0 * math.pi))
        else:
            q = _wrap(q)
        gam.append(g)
        psi.append(q)
    # within PSI_MAX of the seam tangent: where the placement runs backwards the platform backs up (§6.7)
    psi, bad = _within_joint_1(gam, rr, [max(-PSI_MAX, min(PSI_MAX, q)) for q in psi], l_1, l_2, theta_1_limits)
    if bad is not None:
        k = bad[0]
        return None, (refs[k][3], _JOINT_1_WHAT.format(bad[1], *bad[2], math.degrees(PSI_MAX)),
                      (sx[k], sy[k], refs[k][2] + psi[k]))
    return ProgressPlan(sig, gam, rr, psi, list(zip(sx, sy)), least, seam, l_3), None


def _polyline_at(s_k: list, pts: list, s: float) -> tuple[float, float]:
    """The point at s of the polyline ``pts`` sampled at the increasing ``s_k`` (held beyond the ends)."""
    i = max(0, min(bisect.bisect_right(s_k, s) - 1, len(s_k) - 2))
    u = max(0.0, min(1.0, (s - s_k[i]) / (s_k[i + 1] - s_k[i])))
    (ax, ay), (bx, by) = pts[i], pts[i + 1]
    return ax + u * (bx - ax), ay + u * (by - ay)


def _searched(p: Plan, seam: Seam, l_1: float, l_2: float, l_3: float, side: float, b: float,
              wheel_clearance: float, slope_max: float, theta_1_limits: tuple[float, float] | None = None
              ) -> tuple[list, list] | None:
    """The placement searched by progress from the plan by arc length's start (docs/model.md §6.7,
    *The placement searched*): (progress samples [m], world placements [m]), or None.

    Every SEARCH_SPACING of progress the placements about R's wrist J3(sigma) on a grid of bearings
    (SEARCH_BEARINGS per turn, continued beyond one turn) and reaches (theta_2 within THETA_2_PROGRESS_DEG,
    every SEARCH_RING); by dynamic programming, from the plan by arc length's first placement, the sequence
    of least sum [d^2 + _W_SEARCH_90 (theta_2 - 90 deg)^2 + _W_SEARCH_MOVE (|dP| / step)^2
    + _W_SEARCH_ROOM (1 - room / SEARCH_ROOM)^2] (d: theta_2 outside THETA_2_COMFORT_DEG [rad], as
    :func:`_scheduled`; room: the clearance beyond the need, up to SEARCH_ROOM) whose placements are
    b + wheel_clearance + MARGIN off the whole seam, move at most step = slope_max·(progress per sample) in
    the world (their bearing about the wrist by less than a radian), and keep joint 1 within reach of
    :func:`plan_band` by a heading within PSI_MAX of the tangent and joint 3 within the default plan band
    (+/-140 deg: the verdict's default range less THETA_1_PLAN_MARGIN_DEG; joint 3's range is not a
    parameter here): theta_1 + psi = gamma + pi - alpha(theta_2) and theta_3 = pi/2 - (theta_1 + psi)
    - theta_2 with the torch square to the seam (§6.7, joint 1).  None where no such sequence exists or the
    search would visit more than MAX_SEARCH_STATES placements.
    """
    law = progress_law(seam)
    end = seam.length if law.uniform else law.end_time
    n = max(1, min(MAX_PROGRESS_SAMPLES, int(math.ceil(end / SEARCH_SPACING))))
    sig = [end * k / n for k in range(n + 1)]
    step = slope_max * end / n
    r_lo = _reach(math.radians(THETA_2_PROGRESS_DEG[1]), l_1, l_2)
    r_hi = _reach(math.radians(THETA_2_PROGRESS_DEG[0]), l_1, l_2)
    comfort = [math.radians(t) for t in THETA_2_COMFORT_DEG]
    lo_1, hi_1 = plan_band(theta_1_limits)
    lo_3, hi_3 = plan_band(None)
    g0, r0 = p.gamma[0], p.r[0]

    def elbow(r):       # theta_2 [rad] of the reach r and alpha(theta_2), the wrist's angle from link 1
        t2 = math.acos(max(-1.0, min(1.0, (r * r - l_1 * l_1 - l_2 * l_2) / (2.0 * l_1 * l_2))))
        return t2, math.atan2(l_2 * math.sin(t2), l_1 + l_2 * math.cos(t2))
    t2_0, a_0 = elbow(r0)
    c_0 = joint_1([g0], [r0], [0.0], l_1, l_2)[0]          # theta_1 + psi at the start
    t3_0 = _wrap(0.5 * math.pi - c_0 - t2_0)
    rings = []
    for m in range(int(math.floor((r_hi - r_lo) / SEARCH_RING)) + 1):
        r = r_lo + m * SEARCH_RING
        t2, a = elbow(r)
        bad = min(abs(t2 - comfort[0]), abs(t2 - comfort[1])) ** 2 if not comfort[0] <= t2 <= comfort[1] else 0.0
        rings.append((r, t2, a_0 - a, bad + _W_SEARCH_90 * (t2 - 0.5 * math.pi) ** 2))
    turns = []      # bearings gamma - g0 [rad] that keep theta_1 + psi within reach of the band at some reach
    span = int(math.ceil(1.5 * SEARCH_BEARINGS))              # +/-1.5 turns
    for i in range(-span, span + 1):
        dg = 2.0 * math.pi * i / SEARCH_BEARINGS
        if any(lo_1 - PSI_MAX <= c_0 + dg + da <= hi_1 + PSI_MAX for _, _, da, _ in rings):
            turns.append(dg)
    if (n + 1) * len(turns) * len(rings) > MAX_SEARCH_STATES:
        return None
    refs = [(*seam.at(q)[:3], q) for q in sig] if law.uniform else [law.reference(q)[:4] for q in sig]
    index = SeamIndex(seam)
    need = b + wheel_clearance + MARGIN
    inf = math.inf
    x, y, phi, _ = refs[0]
    prev = [(*p.points[0], phi + g0, 0.0)]     # (x, y, world bearing about J3, cost) of the reached placements
    back: list[list[int]] = [[-1]]
    layers = [prev]
    for k in range(1, n + 1):
        x, y, phi, _ = refs[k]
        jx, jy = x + l_3 * math.sin(phi), y - l_3 * math.cos(phi)
        grid: dict[tuple[int, int], list[int]] = {}
        for idx, (qx, qy, _, _) in enumerate(prev):
            grid.setdefault((int(math.floor(qx / step)), int(math.floor(qy / step))), []).append(idx)
        row, arg = [], []
        for dg in turns:
            w = phi + g0 + dg
            cw, sw = math.cos(w), math.sin(w)
            for r, t2, da, node in rings:
                c = c_0 + dg + da
                t3 = t3_0 - (c - c_0) - (t2 - t2_0)
                if not (lo_1 - PSI_MAX <= c <= hi_1 + PSI_MAX and lo_3 <= t3 <= hi_3):
                    continue
                px, py = jx + r * cw, jy + r * sw
                ci, cj = int(math.floor(px / step)), int(math.floor(py / step))
                best, at = inf, -1
                for di in (-1, 0, 1):
                    for dj in (-1, 0, 1):
                        for idx in grid.get((ci + di, cj + dj), ()):
                            qx, qy, qw, qc = prev[idx]
                            d = math.hypot(px - qx, py - qy)
                            if d <= step and abs(w - qw) < 1.0:
                                v = qc + _W_SEARCH_MOVE * (d / step) ** 2
                                if v < best:
                                    best, at = v, idx
                if at < 0:
                    continue
                gap = index.distance(px, py, side, need + SEARCH_ROOM)[0] - need
                if gap < 0.0:
                    continue
                row.append((px, py, w, best + node + _W_SEARCH_ROOM * (1.0 - min(gap, SEARCH_ROOM) / SEARCH_ROOM) ** 2))
                arg.append(at)
        if not row:
            return None
        prev = row
        layers.append(row)
        back.append(arg)
    j = min(range(len(prev)), key=lambda i: prev[i][3])
    pts = []
    for k in range(n, -1, -1):
        pts.append(layers[k][j][:2])
        j = back[k][j]
    pts.reverse()
    return sig, pts


def _comfortable(p: Plan, l_1: float, l_2: float) -> bool:
    """Whether the plan's theta_2 stays within THETA_2_COMFORT_DEG at every sample."""
    lo, hi = (_reach(math.radians(t), l_1, l_2) for t in reversed(THETA_2_COMFORT_DEG))
    return all(lo <= r <= hi for r in p.r)


def _bounded(xs: list, ys: list, step: float) -> tuple[list, list]:
    """The path (xs, ys) retimed so that it moves at most ``step`` per sample (docs/model.md §6.7).

    Along the polyline, at distance lam_k from its start at sample k: the forward pass
    f_k = min(lam_k, f_(k-1) + step) lags, the backward pass g_k = max(lam_k, g_(k+1) - step) leads,
    each moves forward by 0..step per sample, and so does their mean, which is the point taken.
    Where the path moves less than ``step`` per sample throughout, it is returned as it is.
    """
    lam, f, g = _passes(xs, ys, step)
    if f is None:
        return xs, ys
    return _along(xs, ys, lam, [0.5 * (a + z) for a, z in zip(f, g)])


def _passes(xs, ys, step):
    """The path's length lam_k at each sample and the speed bound's forward and backward passes f, g
    (:func:`_bounded`); (lam, None, None) where the path never moves faster than ``step`` per sample."""
    n = len(xs)
    lam = [0.0]
    for k in range(1, n):
        lam.append(lam[-1] + math.hypot(xs[k] - xs[k - 1], ys[k] - ys[k - 1]))
    if all(lam[k] - lam[k - 1] <= step for k in range(1, n)):
        return lam, None, None
    f, g = lam[:], lam[:]
    for k in range(1, n):
        f[k] = min(lam[k], f[k - 1] + step)
    for k in range(n - 2, -1, -1):
        g[k] = max(lam[k], g[k + 1] - step)
    return lam, f, g


def _along(xs, ys, lam, mu):
    """The path's points at the non-decreasing distances ``mu`` along it (lam: its length at each sample)."""
    n = len(xs)
    out_x, out_y, i = [], [], 0
    for m in mu:
        while i < n - 2 and lam[i + 1] < m:
            i += 1
        seg = lam[i + 1] - lam[i]
        u = 0.0 if seg <= 0.0 else max(0.0, min(1.0, (m - lam[i]) / seg))
        out_x.append(xs[i] + u * (xs[i + 1] - xs[i]))
        out_y.append(ys[i] + u * (ys[i + 1] - ys[i]))
    return out_x, out_y


def _scheduled(xs: list, ys: list, step: float, cost, clear) -> tuple[list, list] | None:
    """The path (xs, ys) retimed by a chosen schedule (docs/model.md §6.7, *The schedule chosen*).

    The positions mu_k along the path lie between the speed bound's passes, f_k <= mu_k <= g_k, on a grid
    of step / SCHEDULE_GRID, and advance by 0..step per sample, so the placement moves at most ``step`` per
    sample as :func:`_bounded`'s does.  Among them, by dynamic programming, the one of least
    sum_k cost(point, k) + SCHEDULE_LAG_WEIGHT·((mu_k - (f_k + g_k)/2) / SCHEDULE_LAG)^2 whose points all
    have a cost (not None) and are ``clear``; starting at the path's start (mu_0 = 0) where such a schedule
    exists, else anywhere between the passes.  Then averaged over +/- SCHEDULE_GRID samples (an average of
    schedules that advance by 0..step advances by 0..step).  None where no schedule exists, the path never
    moves faster than ``step`` per sample, or the grid would hold more than MAX_SCHEDULE_STATES positions.
    """
    lam, f, g = _passes(xs, ys, step)
    if f is None:
        return None
    d = step / SCHEDULE_GRID
    n = len(xs)
    if sum((g[k] - f[k]) / d + 1.0 for k in range(n)) > MAX_SCHEDULE_STATES:
        return None
    m_end = int(math.floor(lam[-1] / d + 1e-9))
    grid_x, grid_y = _along(xs, ys, lam, [m * d for m in range(m_end + 1)])
    ok: dict[int, bool] = {}
    ranges = []
    for k in range(n):
        lo, hi = int(math.ceil(f[k] / d - 1e-9)), min(m_end, int(math.floor(g[k] / d + 1e-9)))
        ranges.append((min(lo, hi), hi))
    for anchored in (True, False):
        mu = _dp_schedule(ranges, d, f, g, grid_x, grid_y, ok, cost, clear, anchored)
        if mu is not None:
            return _along(xs, ys, lam, [min(lam[-1], u) for u in _moving_average(mu, SCHEDULE_GRID)])
    return None


def _dp_schedule(ranges, d, f, g, grid_x, grid_y, ok, cost, clear, anchored):
    """:func:`_scheduled`'s dynamic programming: the positions [m] or None."""
    inf = math.inf
    back, prev_lo, prev = [], 0, None
    for k, (lo, hi) in enumerate(ranges):
        if anchored and k == 0:
            hi = lo
        mean = 0.5 * (f[k] + g[k])
        row, arg = [], []
        for m in range(lo, hi + 1):
            if m not in ok:
                ok[m] = clear(grid_x[m], grid_y[m])
            c = cost(grid_x[m], grid_y[m], k) if ok[m] else None
            best, at = (inf, -1) if c is None else (0.0, -1) if prev is None else (inf, -1)
            if c is not None and prev is not None:
                for j in range(max(prev_lo, m - SCHEDULE_GRID), min(prev_lo + len(prev) - 1, m) + 1):
                    if prev[j - prev_lo] < best:
                        best, at = prev[j - prev_lo], j
            row.append(best + c + SCHEDULE_LAG_WEIGHT * ((m * d - mean) / SCHEDULE_LAG) ** 2 if best < inf else inf)
            arg.append(at)
        if all(v == inf for v in row):
            return None
        back.append((lo, arg))
        prev_lo, prev = lo, row
    m = prev_lo + min(range(len(prev)), key=prev.__getitem__)
    out = []
    for lo, arg in reversed(back):
        out.append(m * d)
        m = arg[m - lo]
    out.reverse()
    return out


def _steps(phi_a, phi_b, turns):
    """The predecessor's bearing less this one's, in grid steps, that a transition between samples of tangent
    phi_a and phi_b may take, and where the tangent turns sharply the turn m in grid steps (else None): at most
    _STEP_MAX; with ``turns``, where the tangent turns by more than _STEP_MAX grid steps (a kink, a tight arc),
    also those that turn the placement's bearing in the world (by m - step) by at most _STEP_MAX, and those
    between (docs/model.md §6.7, the inside of a sharp turn)."""
    m = int(round(_wrap(phi_b - phi_a) * _N_BEARINGS / (2.0 * math.pi)))
    if not turns or abs(m) <= _STEP_MAX:
        return range(-_STEP_MAX, _STEP_MAX + 1), None
    return range(min(-_STEP_MAX, m - _STEP_MAX), max(_STEP_MAX, m + _STEP_MAX) + 1), m


def _theta_3(gamma, theta_2, l_1, l_2):
    """Joint 3 of the placement of bearing gamma and elbow theta_2 with the torch square to the seam, up to
    a multiple of 2 pi: theta_3 = pi/2 + phi - phi_P - theta_1 - theta_2 (eq. 3), the heading phi_P cancelling
    with theta_1's (:func:`joint_1`)."""
    return -0.5 * math.pi - gamma + math.atan2(l_2 * math.sin(theta_2), l_1 + l_2 * math.cos(theta_2)) - theta_2


def _clear_between(index, side, need, a, z, parts=4):
    """Whether the points between the placements a and z, straight in the world, are ``need`` off the seam."""
    return all(index.distance(a[0] + u * (z[0] - a[0]), a[1] + u * (z[1] - a[1]), side)[0] >= need
               for u in (q / parts for q in range(1, parts)))


def _place(c, l_3, gamma, r):
    """World P of bearing gamma and reach r about the wrist of the seam point c = (x, y, phi)."""
    x, y, phi = c
    jx, jy = x + l_3 * math.sin(phi), y - l_3 * math.cos(phi)           # J3 = C - l_3 n
    return jx + r * math.cos(phi + gamma), jy + r * math.sin(phi + gamma)


def _moving_average(seq, half, keep_ends=False):
    if half <= 0:
        return list(seq)
    n = len(seq)
    pre = [0.0]
    for v in seq:
        pre.append(pre[-1] + v)
    if keep_ends:       # the window shrinks symmetrically at the ends: the first and last values are kept
        return [(pre[k + h + 1] - pre[k - h]) / (2 * h + 1) for k in range(n) for h in (min(half, k, n - 1 - k),)]
    return [(pre[min(n, k + half + 1)] - pre[max(0, k - half)]) / (min(n, k + half + 1) - max(0, k - half))
            for k in range(n)]


def _wheels(c, side, standoff, l_1, l_2, l_3, b):
    """Both wheels of the nominal placement at seam point c, the platform heading along the seam."""
    x, y, phi = c
    g0 = nominal_bearing(standoff, side, l_1, l_2, l_3)
    px, py = _place(c, l_3, g0, math.hypot(l_1, l_2))
    nx, ny = -math.sin(phi), math.cos(phi)
    return {"right": (px - b * nx, py - b * ny), "left": (px + b * nx, py + b * ny)}


@functools.lru_cache(maxsize=32)
def _plan_cached(seam_json, side, standoff, l_1, l_2, l_3, b, wheel_clearance, theta_1_limits, turns=False,
                 joint_3=None):
    return _plan(Seam.from_json(seam_json), side, standoff, l_1, l_2, l_3, b, wheel_clearance, theta_1_limits, turns,
                 joint_3)


def plan(seam: Seam | str, side: float, standoff: float, l_1: float, l_2: float, l_3: float, b: float,
         wheel_clearance: float, theta_1_limits: tuple[float, float] | None = None, turns: bool = False,
         joint_3: tuple[float, float] | None = None) -> Plan:
    """The planned placement along the whole seam (docs/model.md §6.7).

    Parameters
    ----------
    seam : Seam or str
        The seam, or its JSON description (then the plan is cached by it).
    side : float
        -1: the platform on the right of the welding direction, +1: the left.
    standoff : float
        The preferred distance of the platform centre from the seam [m] (docs/model.md §6.5).
    l_1, l_2, l_3 : float
        Link lengths [m].
    b : float
        Half the wheel track [m].
    wheel_clearance : float
        Least distance of a wheel from the seam [m].
    theta_1_limits : (float, float), optional
        The joint-1 range the verdict checks [rad] (default: its default, +/-170 deg); the plan keeps joint 1
        THETA_1_PLAN_MARGIN_DEG inside it (docs/model.md §6.7, joint 1).
    turns : bool
        Where the seam's tangent turns by more than _STEP_MAX bearing steps between two samples (a kink, a
        fillet, a tight arc), let the placement also hold its bearing in the world, or turn by any angle
        between, as far as the straight way between the two placements keeps the wheels off (docs/model.md
        §6.7, the inside of a sharp turn).  :func:`check` plans with it where the plan without it is refused.
    joint_3 : (float, float), optional
        Only placements whose joint 3, continuous from the nominal placement's, is within this band [rad]
        (docs/model.md §6.7, joint 3).  :func:`check` plans with it, and ``turns``, where the plan with
        ``turns`` alone is refused.

    Returns
    -------
    Plan

    Raises
    ------
    PlacementError
        Where no admissible placement exists, or none connects to the previous ones.
    """
    lim = None if theta_1_limits is None else (float(theta_1_limits[0]), float(theta_1_limits[1]))
    band = None if joint_3 is None else (float(joint_3[0]), float(joint_3[1]))
    if isinstance(seam, str):
        return _plan_cached(seam, float(side), float(standoff), float(l_1), float(l_2), float(l_3), float(b),
                            float(wheel_clearance), lim, bool(turns), band)
    return _plan(seam, side, standoff, l_1, l_2, l_3, b, wheel_clearance, lim, turns, band)


def _fail(seam, index, s, side, standoff, l_1, l_2, l_3, b, what, at=None):
    """Raise the PlacementError of seam position s: the wheel of the nominal placement nearest the seam
    there, or of the placement ``at`` = (x, y, heading) where one was planned."""
    x, y, phi, _ = seam.at(s)
    if at is None:
        wheels, whose = _wheels((x, y, phi), side, standoff, l_1, l_2, l_3, b), "nominal placement"
    else:
        (px, py, h), whose = at, "planned placement"
        wheels = {"right": (px + b * math.sin(h), py - b * math.cos(h)),
                  "left": (px - b * math.sin(h), py + b * math.cos(h))}
    clear = {k: index.distance(wx, wy, side)[0] for k, (wx, wy) in wheels.items()}
    wheel = min(clear, key=clear.get)
    name = "right" if side < 0 else "left"
    raise PlacementError(
        f"at s = {s:.3f} m of the seam (x = {x:.3f} m, y = {y:.3f} m) {what}: the {wheel} wheel of the "
        f"{whose} is {1e3 * clear[wheel]:.0f} mm from the seam (platform on the {name}, standoff "
        f"{standoff:g} m)", s, x, y, wheel, clear[wheel])


def _smoothed(seam, index, side, poses, s_k, held, jumps, th2, l_1, l_2, l_3, need, chords, straight):
    """The DP's placements averaged over +/- _SMOOTH, the window halved until every placement, at the samples
    and between them, is ``need`` - MARGIN off the seam (or unaveraged): (gamma, r, world points, least signed
    distance, half-width in samples, the points between the samples).  Between samples k and k + 1 the point is
    the chord's midpoint where the plan is read by progress (``chords``) and the bearing jumped or
    ``straight[k]``, else Plan.at's linear gamma and r (docs/model.md §6.7)."""
    n = len(s_k) - 1
    half = int(round(_SMOOTH / (seam.length / n)))
    while True:     # smooth, and keep the smoothing only as far as every placement stays admissible
        g_s, t_s = [g + u for g, u in zip(_moving_average(held, half), jumps)], _moving_average(th2, half)
        r_s = [_reach(t, l_1, l_2) for t in t_s]
        pts = [_place(c, l_3, g, r) for c, g, r in zip(poses, g_s, r_s)]
        mids = [((pts[k][0] + pts[k + 1][0]) * 0.5, (pts[k][1] + pts[k + 1][1]) * 0.5)
                if chords and (jumps[k + 1] != jumps[k] or straight[k]) else
                _place(seam.at(0.5 * (s_k[k] + s_k[k + 1]))[:3], l_3, 0.5 * (g_s[k] + g_s[k + 1]),
                       0.5 * (r_s[k] + r_s[k + 1])) for k in range(n)]
        least = min(index.distance(px, py, side)[0] for px, py in pts + mids)
        if least >= need - MARGIN or half == 0:
            return g_s, r_s, pts, least, half, mids
        half //= 2


def _plan(seam, side, standoff, l_1, l_2, l_3, b, wheel_clearance, theta_1_limits=None, turns=False,
          joint_3=None):
    index = SeamIndex(seam)
    n = max(1, min(MAX_PLAN_SAMPLES, int(math.ceil(seam.length / PLAN_SPACING))))
    s_k = [seam.length * k / n for k in range(n + 1)]
    poses = [seam.at(s)[:3] for s in s_k]
    need = b + wheel_clearance + MARGIN
    g0 = nominal_bearing(standoff, side, l_1, l_2, l_3)
    g_grid = [g0 + 2.0 * math.pi * (j - _N_BEARINGS // 2) / _N_BEARINGS for j in range(_N_BEARINGS)]
    rings = [(math.radians(t), _reach(math.radians(t), l_1, l_2)) for t in THETA_2_RINGS_DEG]
    # with joint_3 = (lo, hi) [rad], only the placements whose joint 3, continuous from the nominal placement's
    # (the grid's bearings are unwrapped about g0), is in that band (docs/model.md §6.7, joint 3)
    t3_ok = None
    if joint_3 is not None:
        shift = _wrap(_theta_3(g0, 0.5 * math.pi, l_1, l_2)) - _theta_3(g0, 0.5 * math.pi, l_1, l_2)
        t3_ok = [[joint_3[0] <= _theta_3(g, t2, l_1, l_2) + shift <= joint_3[1] for t2, _ in rings] for g in g_grid]
    inf = math.inf
    cost = None
    back = []           # per sample: the predecessor bearing index of each state
    choice = []         # per sample: the ring of each bearing (None: not admissible)
    at = None           # the admissible world placement of each bearing at the previous sample
    for k, c in enumerate(poses):
        ring_of, node, here = [], [], []
        for j, g in enumerate(g_grid):
            pick = None
            for q, (t2, r) in enumerate(rings):
                if t3_ok is not None and not t3_ok[j][q]:
                    continue
                px, py = _place(c, l_3, g, r)
                if index.distance(px, py, side)[0] >= need:
                    pick = q
                    break
            ring_of.append(pick)
            here.append(None if pick is None else (px, py))
            node.append(inf if pick is None else
                        _W_BEARING * (g - g0) ** 2 + _W_THETA * (rings[pick][0] - 0.5 * math.pi) ** 2)
        if all(v == inf for v in node):
            _fail(seam, index, s_k[k], side, standoff, l_1, l_2, l_3, b,
                  f"no placement within reach (theta_2 in [{min(THETA_2_RINGS_DEG):g}, "
                  f"{max(THETA_2_RINGS_DEG):g}] deg) keeps both wheels {1e3 * (need - b):.0f} mm off the whole seam")
        if cost is None:
            new, prev = node, [-1] * _N_BEARINGS
        else:
            new, prev = [inf] * _N_BEARINGS, [-1] * _N_BEARINGS
            steps, m = _steps(poses[k - 1][2], c[2], turns)
            for j in range(_N_BEARINGS):
                if node[j] == inf:
                    continue
                for dj in steps:
                    i = j + dj
                    if 0 <= i < _N_BEARINGS and cost[i] < inf:
                        # where the tangent turns sharply, the turn costs as far as it is neither with the tangent
                        # nor held in the world, and is taken only where the straight way between the two
                        # placements (the plan by progress's, docs/model.md §6.7) keeps the wheels off
                        w = dj if m is None else min(abs(dj), abs(m - dj))
                        v = cost[i] + _W_STEP * (w * 2.0 * math.pi / _N_BEARINGS) ** 2 + node[j]
                        if v < new[j] and (m is None or _clear_between(index, side, need, at[i], here[j])):
                            new[j], prev[j] = v, i
            if all(v == inf for v in new):
                _fail(seam, index, s_k[k], side, standoff, l_1, l_2, l_3, b,
                      "the admissible placements are cut off from those before: the platform would have to "
                      "cross the seam or jump")
        cost, at = new, here
        back.append(prev)
        choice.append(ring_of)
    j = min(range(_N_BEARINGS), key=cost.__getitem__)
    path = []
    for k in range(n, -1, -1):
        path.append(j)
        j = back[k][j]
    path.reverse()
    gam = [g_grid[j] for j in path]
    th2 = [rings[choice[k][j]][0] for k, j in enumerate(path)]
    # where the tangent turned fast and the placement held its bearing in the world instead of turning with
    # the tangent (a jump of gamma beyond _STEP_MAX), the jump is taken out before smoothing and put back
    # after, so that the average mixes bearings of one frame (docs/model.md §6.7, inside of a sharp turn)
    jumps = [0.0] * (n + 1)
    for k in range(1, n + 1):
        dg = gam[k] - gam[k - 1]
        jumps[k] = jumps[k - 1] + (dg if abs(path[k] - path[k - 1]) > _STEP_MAX else 0.0)
    held = [g - u for g, u in zip(gam, jumps)]
    # between the samples the plan by progress runs straight between the world placements; the plan by arc
    # length (used as it is only where the progress law is uniform) interpolates gamma and r linearly
    chords = not progress_law(seam).uniform
    # where the tangent turns sharply between two samples (|m| > _STEP_MAX, as _steps) the plan with turns took
    # the transition only where its straight way is clear (_clear_between); the plan by progress runs that way
    sharp = [turns and chords and _steps(poses[k][2], poses[k + 1][2], True)[1] is not None for k in range(n)]
    smoothed = _smoothed(seam, index, side, poses, s_k, held, jumps, th2, l_1, l_2, l_3, need, chords, [False] * n)
    if smoothed[3] < b + wheel_clearance and any(sharp):
        # the placement swung about the wrist across a sharp turn (Plan.at's linear gamma) comes too near the
        # seam, as it does inside the turn; measured on the straight way instead, the way the plan by progress
        # runs first (docs/model.md §6.7, the inside of a sharp turn: measured between the samples)
        chorded = _smoothed(seam, index, side, poses, s_k, held, jumps, th2, l_1, l_2, l_3, need, chords, sharp)
        if chorded[3] >= b + wheel_clearance:
            smoothed = chorded
    g_s, r_s, pts, least, half, mids = smoothed
    if least < b + wheel_clearance:
        worst = min(range(2 * n + 1), key=lambda i: index.distance(*(pts + mids)[i], side)[0])
        s_worst = s_k[worst] if worst <= n else 0.5 * (s_k[worst - n - 1] + s_k[worst - n])
        wx, wy = (pts + mids)[worst]
        _fail(seam, index, s_worst, side, standoff, l_1, l_2, l_3, b, "the planned placement comes too near the seam",
              (wx, wy, seam.at(s_worst)[2]))
    # the heading of the planned path from the seam tangent, modulo pi, continuous
    psi, last = [], 0.0
    ds = seam.length / n
    for k in range(n + 1):
        a, z = pts[max(0, k - 1)], pts[min(n, k + 1)]
        dx, dy = z[0] - a[0], z[1] - a[1]
        span = ds * (min(n, k + 1) - max(0, k - 1))
        if math.hypot(dx, dy) > 0.1 * span:         # the plan moves: its direction (else hold the last)
            p = _wrap(math.atan2(dy, dx) - poses[k][2])
            last = p + 2.0 * math.pi * round((last - p) / (2.0 * math.pi))
        psi.append(last)
    # at most PSI_MAX from the seam tangent: where the plan runs backwards the platform backs up (steer)
    # instead of turning about, which would wind joint 1 beyond its limits
    psi = [max(-PSI_MAX, min(PSI_MAX, p)) for p in _moving_average(psi, half)]
    psi, bad = _within_joint_1(g_s, r_s, psi, l_1, l_2, theta_1_limits)
    if bad is not None:
        _fail(seam, index, s_k[bad[0]], side, standoff, l_1, l_2, l_3, b,
              _JOINT_1_WHAT.format(bad[1], *bad[2], math.degrees(PSI_MAX)))
    return Plan(s_k, g_s, r_s, psi, pts, least)


def joint_1(gamma: list, r: list, psi: list, l_1: float, l_2: float) -> list:
    """Joint 1 along a plan [rad] (docs/model.md §6.7, joint 1), continuous from the first sample's value
    in (-pi, pi]: the wrist J3 is at bearing gamma + pi - psi from the platform heading, so
    theta_1 = gamma + pi - psi - atan2(l_2 sin theta_2, l_1 + l_2 cos theta_2) (eq. 3, the wrist).

    Parameters
    ----------
    gamma, r, psi : list of float
        The plan's bearing [rad], reach [m] and heading offset [rad] (:class:`Plan`).
    l_1, l_2 : float
        Link lengths [m].

    Returns
    -------
    list of float
    """
    out: list[float] = []
    for g, q, h in zip(gamma, r, psi):
        c2 = max(-1.0, min(1.0, (q * q - l_1 * l_1 - l_2 * l_2) / (2.0 * l_1 * l_2)))
        s2 = math.sqrt(1.0 - c2 * c2)
        t = g + math.pi - h - math.atan2(l_2 * s2, l_1 + l_2 * c2)
        t = t + 2.0 * math.pi * round((out[-1] - t) / (2.0 * math.pi)) if out else _wrap(t)
        out.append(t)
    return out


_JOINT_1_WHAT = ("joint 1 would reach {:.0f} deg, beyond [{:g}, {:g}] deg, whatever the platform's heading within "
                 "{:.0f} deg of the seam tangent")


def plan_band(theta_1_limits: tuple[float, float] | None = None) -> tuple[float, float]:
    """The band a plan keeps joint 1 in [rad] (docs/model.md §6.7, joint 1): THETA_1_PLAN_DEG by default,
    else :func:`~weldcosim.laws.standoff.theta_1_band` of the verdict's range ``theta_1_limits`` [rad].

    Parameters
    ----------
    theta_1_limits : (float, float), optional
        The joint-1 range the verdict checks [rad].

    Returns
    -------
    (float, float)
    """
    if theta_1_limits is None:
        lo_deg, hi_deg = THETA_1_PLAN_DEG
        return math.radians(lo_deg), math.radians(hi_deg)
    return theta_1_band(theta_1_limits, THETA_1_PLAN_MARGIN_DEG)


def _within_joint_1(gamma, r, psi, l_1, l_2, theta_1_limits=None):
    """psi moved, where needed, so that joint 1 stays in :func:`plan_band` (theta_1 = c - psi, c fixed by
    the plan's placement); (psi, None), or (psi, (k, theta_1 [deg], band [deg])) at the first sample k where
    no psi within PSI_MAX does."""
    lo, hi = plan_band(theta_1_limits)
    band = (math.degrees(lo), math.degrees(hi))
    out, bad = [], None
    for k, (t, h) in enumerate(zip(joint_1(gamma, r, psi, l_1, l_2), psi)):
        c = t + h
        a, z = max(-PSI_MAX, c - hi), min(PSI_MAX, c - lo)
        if a > z and bad is None:
            bad = (k, math.degrees(t), band)
        out.append(min(max(h, a), z) if a <= z else h)
    return out, bad


def check(seam: Seam | str, side: str, standoff: float, l_1: float, l_2: float, l_3: float, b: float,
          wheel_clearance: float, slope_max: float | None = None,
          theta_1_limits: tuple[float, float] | None = None) -> Plan:
    """The pre-run placement check (docs/model.md §6.8): the plan, or an error that suggests what works.

    Parameters
    ----------
    seam : Seam or str
        The seam or its JSON.
    side : str
        ``"right"`` or ``"left"`` of the welding direction.
    standoff, l_1, l_2, l_3, b, wheel_clearance : float
        As :func:`plan` [m].
    slope_max : float, optional
        Given: the plan the platform tracks, by R's progress (:func:`by_progress` with this bound [m/m]),
        and where there is none, the error (no silent fallback to the local law of §6.5).
    theta_1_limits : (float, float), optional
        The joint-1 range the verdict checks [rad] (:func:`plan`).

    Returns
    -------
    Plan
        The plan by arc length, or with ``slope_max`` the plan by progress (a :class:`Plan` or
        :class:`ProgressPlan`).

    Raises
    ------
    PlacementError
        As :func:`plan`, or where no plan by progress exists, its message ending in a suggestion: the
        other side if a plan exists there (with a standoff the arm reaches on it), else, with ``slope_max``, the
        v_turn_max FASTER_SHARE times the given one if a plan exists on this side with it, else that no side works.
        With ``slope_max``, where no side works, the plan of :func:`_by_progress` with ``rescue`` if there is one.
    """
    sign = -1.0 if side == "right" else 1.0
    try:
        if isinstance(seam, str):       # by its JSON: the plan once per process (each FMU and loop checks it)
            return _tracked_cached(seam, sign, float(standoff), float(l_1), float(l_2), float(l_3), float(b),
                                   float(wheel_clearance), slope_max,
                                   None if theta_1_limits is None else tuple(theta_1_limits))
        return _tracked(seam, sign, standoff, l_1, l_2, l_3, b, wheel_clearance, slope_max, theta_1_limits)
    except PlacementError as exc:
        if slope_max is not None:
            # this side's placement searched where the chords and the swing fail (§6.7, the speed bound); its
            # heading may turn faster than the platform follows, which the loader's prediction of the run
            # refuses (§6.9), suggesting the other side
            try:
                return _rescued(seam, sign, standoff, l_1, l_2, l_3, b, wheel_clearance, slope_max, theta_1_limits)
            except PlacementError:
                pass
        other = "left" if side == "right" else "right"
        # the shipped scenarios' standoff on that side (0.34 m right, 0.20 m left), within the arm's reach
        d = suggested_standoff(other, l_1, l_2, l_3)
        hint, change = None, None
        if d >= b + wheel_clearance:
            try:
                _tracked(seam, -sign, d, l_1, l_2, l_3, b, wheel_clearance, slope_max, theta_1_limits)
                hint = f'side = "{other}" with standoff = {d:g} works (the platform started on that side)'
                change = {"side": other, "standoff": d}
            except PlacementError:
                hint = None
        if hint is None and slope_max is not None:
            found = _faster(seam, sign, standoff, l_1, l_2, l_3, b, wheel_clearance, slope_max, theta_1_limits)
            if found is not None:
                hint, change = found[0], {"v_turn_max": found[1]}
        hint = hint or ("no side works: weld this seam in parts, or with the platform moved between them")
        raise PlacementError(f"{exc}; {hint}", exc.s, exc.x, exc.y, exc.wheel, exc.clearance, change,
                             hint) from None


@functools.lru_cache(maxsize=32)
def _tracked_cached(seam_json, sign, standoff, l_1, l_2, l_3, b, wheel_clearance, slope_max, theta_1_limits):
    return _tracked(seam_json, sign, standoff, l_1, l_2, l_3, b, wheel_clearance, slope_max, theta_1_limits)


def _tracked(seam, sign, standoff, l_1, l_2, l_3, b, wheel_clearance, slope_max, theta_1_limits=None):
    """The plan by arc length, or with slope_max the plan by progress; PlacementError where there is none.

    Planned first as the placement turning with the tangent; where that is refused, again with ``turns``
    (:func:`plan`: where the tangent turns sharply the placement may hold its world bearing, the inside of
    a sharp turn, docs/model.md §6.7), where that is refused for joint 3, with ``turns`` and the placements whose
    joint 3 is within THETA_3_DP_DEG (§6.7, joint 3), and where that is refused as well, the error of the plan
    with ``turns``."""
    try:
        return _tracked_once(seam, sign, standoff, l_1, l_2, l_3, b, wheel_clearance, slope_max, theta_1_limits)
    except PlacementError:
        pass
    try:
        return _tracked_once(seam, sign, standoff, l_1, l_2, l_3, b, wheel_clearance, slope_max, theta_1_limits,
                             turns=True)
    except PlacementError as exc:
        if not exc.joint_3:
            raise
        refused = exc
    # the placement held in the world through a sharp turn winds joint 3 by the turn: plan again with only the
    # placements whose joint 3 is in THETA_3_DP_DEG, so that the plan turns about the wrist before the turn
    # (docs/model.md §6.7, joint 3); where that is refused too, the error of the plan without the band.  Whether
    # the platform can follow such a plan is for the loader's prediction of the run (§6.9), as for any plan
    band = (math.radians(THETA_3_DP_DEG[0]), math.radians(THETA_3_DP_DEG[1]))
    try:
        return _tracked_once(seam, sign, standoff, l_1, l_2, l_3, b, wheel_clearance, slope_max, theta_1_limits,
                             turns=True, joint_3=band)
    except PlacementError:
        raise refused from None


def _tracked_once(seam, sign, standoff, l_1, l_2, l_3, b, wheel_clearance, slope_max, theta_1_limits, turns=False,
                  joint_3=None):
    p = plan(seam, sign, standoff, l_1, l_2, l_3, b, wheel_clearance, theta_1_limits, turns, joint_3)
    if slope_max is None:
        return p
    s = Seam.from_json(seam) if isinstance(seam, str) else seam
    q, why = _by_progress(p, s, l_1, l_2, l_3, sign, b, wheel_clearance, slope_max, theta_1_limits)
    if q is None:
        s_at, what, at = why
        _fail(s, SeamIndex(s), s_at, sign, standoff, l_1, l_2, l_3, b, what, at)
    if turns:
        _within_joint_3(q, s, sign, standoff, l_1, l_2, l_3, b)
    return q


def _within_joint_3(q, seam, side, standoff, l_1, l_2, l_3, b):
    """Refuse a plan whose joint 3 leaves THETA_3_PLAN_DEG, continuous from the nominal placement's at the
    start: a placement held in the world while the torch turns by an angle turns joint 3 by as much
    (docs/model.md §6.7, the inside of a sharp turn)."""
    t3 = [_theta_3(g, math.acos(max(-1.0, min(1.0, (r * r - l_1 * l_1 - l_2 * l_2) / (2.0 * l_1 * l_2)))), l_1, l_2)
          for g, r in zip(q.gamma, q.r)]
    nominal = _wrap(_theta_3(nominal_bearing(standoff, side, l_1, l_2, l_3), 0.5 * math.pi, l_1, l_2))
    shift = 2.0 * math.pi * round((nominal - t3[0]) / (2.0 * math.pi))
    lo, hi = THETA_3_PLAN_DEG
    for k, t in enumerate(t3):
        deg = math.degrees(t + shift)
        if not lo <= deg <= hi:
            progress = isinstance(q, ProgressPlan)
            at_s = q.law.reference(q.s[k])[3] if progress and not q.law.uniform else q.s[k]
            heading = (q.pose(q.s[k])[2] if progress else seam.at(at_s)[2]) + q.psi[k]
            try:
                _fail(seam, SeamIndex(seam), at_s, side, standoff, l_1, l_2, l_3, b,
                      f"the placement that keeps the wheels off there would take joint 3 to {deg:.0f} deg, beyond "
                      f"[{lo:g}, {hi:g}] deg", (q.points[k][0], q.points[k][1], heading))
            except PlacementError as exc:
                exc.joint_3 = True
                raise
