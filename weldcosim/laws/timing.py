"""The reference's time law: where R is on the seam at time t (docs/model.md §7.2).

R moves at the welding speed v_weld, but never turns faster than omega_dwell:
on an arc of curvature kappa with v_weld·|kappa| > omega_dwell it slows to
v_R = omega_dwell/|kappa|, and at a corner (a heading jump, zero radius) it
stops and turns about the torch tip, v_R = 0 and omega_R = ±omega_dwell, for
|angle|/omega_dwell seconds, then stays still for dwell_settle seconds before it
travels on, as a welding robot's travel does.  So

    dt/ds = max(1/v_weld, |kappa(s)|/omega_dwell)      and a stop of |angle|/omega_dwell + dwell_settle at each corner,

which is continuous in the radius: an arc of angle A and radius r below
v_weld/omega_dwell takes A/omega_dwell, as the corner it tends to.  Curvature is
linear in s on every internal piece of a seam, so t(s) is piecewise quadratic
and s(t) is found in closed form.  A seam R never slows on and without corners
keeps s = s_0 + v_weld·t bit for bit (:attr:`TimeLaw.uniform`).

On every other seam v_R and omega_R would jump where a dwell starts, a turn ends, R
restarts, a slowed arc begins or ends, and at the seam end; there the law is *ramped*
(docs/model.md §7.2, the ramp): its clock slows to a stop at each such instant and
speeds up again over RAMP_TIME, so R keeps its path and its dwells while v_R and omega_R
are continuous with bounded rates (|dv_R/dt| <= v_weld/RAMP_TIME + the unramped rate's).
"""
from __future__ import annotations

import bisect
import math
from functools import cached_property
from typing import TYPE_CHECKING

if TYPE_CHECKING:           # seam.py imports this module: the name for the annotation only
    from .seam import Seam

__all__ = ["OMEGA_DWELL", "DWELL_SETTLE", "RAMP_TIME", "OMEGA_JUMP", "JACOBI_TURN_PER_STEP", "RHO_SIGMA",
           "SIGMA_RATE", "default_omega_dwell", "TimeLaw", "reanchor", "retuned", "progress_law", "progress", "sensed"]

OMEGA_DWELL = 0.25
"""rad/s: the default largest yaw rate of the reference (docs/model.md §7.2: wheels, torch angle)."""
DWELL_SETTLE = 2.0
"""s: the default stop after a corner's turn (docs/model.md §7.2: the heading settles before travel)."""
RAMP_TIME = 0.5
"""s: at each jump of the unramped law's v_R or omega_R, R's clock rate goes linearly to 0 and back to 1
in this time on either side (docs/model.md §7.2, the ramp)."""
OMEGA_JUMP = 0.07
"""rad/s: a jump of the unramped omega_R at a junction below min(OMEGA_JUMP, omega_dwell) is not ramped (the
paper's seam: 0.065 rad/s; docs/model.md §7.2, the ramp)."""
RHO_SIGMA = 0.03
"""m: the progress sigma_R gains this per radian R turns beyond 1/RHO_SIGMA curvature and at corners
(docs/model.md §7.2); the default v_weld/omega_dwell (7.5 mm/s / 0.25 rad/s), so sigma_R advances at
v_weld through travel, slowed arcs and corner turns alike at the default rates."""
SIGMA_RATE = RHO_SIGMA * OMEGA_DWELL
"""m/s: the rate of sigma_R at the default rates, while R travels, slows or turns (the default v_weld, 7.5 mm/s)."""
JACOBI_TURN_PER_STEP = 0.005
"""rad: under Jacobi coupling the reference turns by at most this per macro step by default (docs/model.md §7.2)."""


def default_omega_dwell(h: float, jacobi: bool, corners: bool) -> float:
    """The default largest yaw rate of the reference for a macro step and coupling (docs/model.md §7.2).

    Under Jacobi the torch lags the step of omega_R at a corner's dwell by about 2.8 macro steps (the
    controller reads it a step late), so the torch-angle peak is about 2.8·omega_d·h: on a seam with
    corners the rate is capped at JACOBI_TURN_PER_STEP / h, a peak of 0.8 deg.  Not on a seam without
    corners: there the rate only slows tight arcs, and a slower arc is entered with a deeper speed drop,
    which Jacobi also sees a step late (docs/model.md §7.2).

    Parameters
    ----------
    h : float
        Macro step [s].
    jacobi : bool
        Whether the units read each other's outputs one step late.
    corners : bool
        Whether the seam has corners (the reference dwells).

    Returns
    -------
    float
        [rad/s]: OMEGA_DWELL, or less under Jacobi above 20 ms on a seam with corners.
    """
    return min(OMEGA_DWELL, JACOBI_TURN_PER_STEP / h) if jacobi and corners else OMEGA_DWELL

_CONST, _SLOW, _DWELL = 0, 1, 2


class TimeLaw:
    """The time law s(t) of the reference on one seam, from s_0 at t = 0.

    Parameters
    ----------
    seam : Seam
        The seam (its internal pieces and corners are read).
    s_0 : float
        Arc length at t = 0 [m]; a corner there is not dwelt at.
    v_weld : float
        Welding speed [m/s], > 0.
    omega_dwell : float
        Largest yaw rate of the reference [rad/s], > 0.
    dwell_settle : float
        Stop after each corner's turn [s], >= 0.
    ramp : float
        The ramp at each jump of v_R or omega_R [s], >= 0 (docs/model.md §7.2); 0: none.

    Attributes
    ----------
    uniform : bool
        True when R never slows and never dwells: s = s_0 + v_weld·t (never ramped).
    end_time : float
        When R reaches the seam end [s].
    """

    def __init__(self, seam: Seam, s_0: float, v_weld: float, omega_dwell: float,
                 dwell_settle: float = DWELL_SETTLE, ramp: float = RAMP_TIME) -> None:
        self.seam, self.s_0, self.v_weld, self.omega_dwell = seam, s_0, v_weld, omega_dwell
        self.dwell_settle, self.ramp = dwell_settle, ramp
        k_max = max((max(abs(k0), abs(k1)) for _, k0, k1 in seam.segments), default=0.0)
        self._w_jump = min(OMEGA_JUMP, omega_dwell)     # rad/s: a jump of omega_R beyond it is ramped
        dk_max = max((abs(b[1] - a[2]) for a, b in zip(seam.segments, seam.segments[1:])), default=0.0)
        self.uniform = (not seam.corners and v_weld * k_max <= omega_dwell
                        and not (ramp > 0.0 and v_weld * dk_max > self._w_jump))
        self.eps_t = 1e-9 / v_weld          # s: the seam's junction tolerance (1 nm) in time
        if self.uniform:
            self.end_time = max(0.0, (seam.length - s_0) / v_weld)
            self._t0 = self._T0 = 0.0
            self._warp_pieces: list[tuple[float, float, int, float, float]] = []
            return
        self._build()
        self._t0 = self._time_of(s_0)
        self._warp()
        self._T0 = self._clock(self._t0)
        self.end_time = max(0.0, self._clock(self._t_end) - self._T0)

    @cached_property
    def _progress(self) -> TimeLaw:
        # progress_law(self.seam), which progress() reads at every step: looked up once per law
        return progress_law(self.seam)

    def _build(self) -> None:
        """Phases (t_start, s_start, kind, a, b, extra) from s = 0, in time order.

        _CONST: dt/ds = a; _SLOW: dt/ds = a + b·(s - s_start), extra the sign of kappa;
        _DWELL: omega_R = a from heading b, extra (x, y, angle).
        """
        seam, v, w = self.seam, self.v_weld, self.omega_dwell
        k_c = w / v                                 # 1/m: above it R slows
        corners = list(seam.corners)
        starts, phases, t = [], [], 0.0

        def add(kind, s, a, b, extra, dt):
            nonlocal t
            starts.append(t)
            phases.append((t, s, kind, a, b, extra))
            t += dt
        ci = 0
        for s_p, piece in zip(seam._s, seam._pieces):
            while ci < len(corners) and corners[ci][0] <= s_p:
                s_c, angle = corners[ci]
                x, y, phi, _ = seam.at(s_c)
                add(_DWELL, s_c, math.copysign(w, angle), phi - angle, (x, y, angle), abs(angle) / w)
                if self.dwell_settle > 0.0:
                    add(_DWELL, s_c, 0.0, phi, (x, y, 0.0), self.dwell_settle)
                ci += 1
            length, k0, sigma = piece[0], piece[1], piece[2]
            cuts = [0.0, length]
            if sigma != 0.0:
                cuts += [u for u in ((k_c - k0) / sigma, (-k_c - k0) / sigma) if 0.0 < u < length]
            cuts.sort()
            for ua, ub in zip(cuts, cuts[1:]):
                if ub <= ua:
                    continue
                mid = k0 + sigma * 0.5 * (ua + ub)
                if abs(mid) <= k_c:
                    add(_CONST, s_p + ua, 1.0 / v, 0.0, None, (ub - ua) / v)
                else:
                    sign = math.copysign(1.0, mid)
                    a, b = sign * (k0 + sigma * ua) / w, sign * sigma / w     # |kappa|/omega_dwell
                    add(_SLOW, s_p + ua, a, b, sign, a * (ub - ua) + 0.5 * b * (ub - ua) ** 2)
        self._starts, self._phases, self._t_end = starts, phases, t
        self._s_starts = [p[1] for p in phases]

    # ---- the ramp (docs/model.md §7.2): the unramped law's time tau against the clock T

    def _rates_at(self, i: int, tau: float, left: bool = False) -> tuple[float, float]:
        """(v_R, omega_R) of the unramped law in phase i at its time tau (``left``: the limit from before)."""
        t0, s0, kind, a, b, extra = self._phases[i]
        if kind == _DWELL:
            return 0.0, a
        if kind == _CONST:
            s = s0 + self.v_weld * (tau - t0)
            return self.v_weld, self.v_weld * self.seam.at(max(s0, s - 1e-12) if left else s)[3]
        dt = tau - t0
        du = 2.0 * dt / (a + math.sqrt(max(a * a + 2.0 * b * dt, 0.0)))
        return 1.0 / (a + b * du), extra * self.omega_dwell

    def _jumps(self) -> list[float]:
        """The unramped law's times where v_R jumps or omega_R jumps by min(OMEGA_JUMP, omega_dwell) or
        more (dwells, slowed arcs entered or left at a curvature jump, sharper junctions, the end)."""
        out = []
        tol_v, tol_w = 1e-6 * self.v_weld, self._w_jump * (1.0 - 1e-9)
        for i in range(1, len(self._phases)):
            t = self._starts[i]
            v0, w0 = self._rates_at(i - 1, t, left=True)
            v1, w1 = self._rates_at(i, t)
            if abs(v1 - v0) > tol_v or abs(w1 - w0) >= tol_w:
                out.append(t)
        return out

    def _warp(self) -> None:
        """The clock T(tau): dT/dtau = 1/g, g = min(1, sqrt(2·|tau - tau_J|/ramp)) at the nearest jump tau_J.

        Pieces (tau_a, T_a, kind, tau_J, T_J): kind 0 identity (T = T_a + tau - tau_a), +1 after tau_J
        (T = T_J + sqrt(2·ramp·(tau - tau_J))), -1 before it (T = T_J - sqrt(2·ramp·(tau_J - tau))).
        Over the clock g = |T - T_J|/ramp: linear, so R's rates, the unramped ones times g, are continuous
        and go to 0 at each jump; R's path and the unramped law's dwells are unchanged.
        """
        r = self.ramp
        jumps = self._jumps() if r > 0.0 else []
        cuts: list[tuple[float, int, float]] = []     # (tau_a, kind, tau_J), in order from tau = 0
        for k, tj in enumerate(jumps):
            lo = jumps[k - 1] if k else 0.0
            half = min(0.5 * r, 0.5 * (tj - lo)) if k else min(0.5 * r, tj)
            if k:
                cuts.append((lo, 1, lo))
            if lo + (half if k else 0.0) < tj - half:
                cuts.append((lo + (half if k else 0.0), 0, 0.0))
            cuts.append((tj - half, -1, tj))
        if jumps and jumps[-1] < self._t_end:
            cuts.append((jumps[-1], 1, jumps[-1]))
            if jumps[-1] + 0.5 * r < self._t_end:
                cuts.append((jumps[-1] + 0.5 * r, 0, 0.0))
        pieces: list[tuple[float, float, int, float, float]] = []
        T = 0.0
        for k, (ta, kind, tj) in enumerate(cuts):
            if kind == -1:
                T_J = T + math.sqrt(2.0 * r * (tj - ta))
                pieces.append((ta, T, -1, tj, T_J))
                T = T_J
            elif kind == 1:
                tb = cuts[k + 1][0] if k + 1 < len(cuts) else self._t_end
                pieces.append((ta, T, 1, tj, T))
                T = T + math.sqrt(2.0 * r * (tb - tj))
            else:
                tb = cuts[k + 1][0] if k + 1 < len(cuts) else self._t_end
                pieces.append((ta, T, 0, 0.0, 0.0))
                T = T + (tb - ta)
        self._warp_pieces = pieces
        self._warp_tau = [p[0] for p in pieces]
        self._warp_T = [p[1] for p in pieces]

    def _clock(self, tau: float) -> float:
        """The clock T at the unramped law's time tau (from s = 0)."""
        if not self._warp_pieces:
            return tau
        i = max(0, bisect.bisect_right(self._warp_tau, tau) - 1)
        ta, Ta, kind, tj, T_J = self._warp_pieces[i]
        if kind == 0:
            return Ta + (tau - ta)
        if kind == 1:
            return T_J + math.sqrt(2.0 * self.ramp * max(tau - tj, 0.0))
        if tau >= tj:               # past the last jump, the seam end
            return T_J + (tau - tj)
        return T_J - math.sqrt(2.0 * self.ramp * (tj - tau))

    def _unramped(self, T: float) -> tuple[float, float]:
        """(tau, g): the unramped law's time at the clock T, and the clock's rate dtau/dT there."""
        if not self._warp_pieces:
            return T, 1.0
        i = max(0, bisect.bisect_right(self._warp_T, T) - 1)
        ta, Ta, kind, tj, T_J = self._warp_pieces[i]
        if kind == 0:
            return ta + (T - Ta), 1.0
        if kind == -1 and T >= T_J:     # past the last jump, the seam end
            return tj + (T - T_J), 0.0
        d = abs(T - T_J)
        return tj + kind * d * d / (2.0 * self.ramp), d / self.ramp

    # ---- the unramped law (tau from s = 0)

    def _time_in(self, i: int, s: float) -> float:
        t0, s0, kind, a, b, _ = self._phases[i]
        du = s - s0
        return t0 if kind == _DWELL else t0 + a * du + 0.5 * b * du * du

    def _time_of(self, s: float) -> float:
        """Time from s = 0 at which R leaves arc length s (after a dwell there), unramped."""
        if s >= self.seam.length:
            return self._t_end
        return self._time_in(max(0, bisect.bisect_right(self._s_starts, s) - 1), s)

    def time_at(self, s: float) -> float:
        """When R reaches arc length s, before any dwell there [s] (0 for s <= s_0).

        Parameters
        ----------
        s : float
            Arc length [m].

        Returns
        -------
        float
        """
        if self.uniform:
            return max(0.0, (s - self.s_0) / self.v_weld)
        if s >= self.seam.length:
            return self.end_time
        i = bisect.bisect_left(self._s_starts, s)
        t = self._starts[i] if i < len(self._s_starts) and self._s_starts[i] == s else self._time_in(max(0, i - 1), s)
        return max(0.0, self._clock(t) - self._T0)

    def leave_time(self, s: float) -> float:
        """When R leaves arc length s, after any dwell there [s] (0 for s <= s_0).

        Parameters
        ----------
        s : float
            Arc length [m].

        Returns
        -------
        float
        """
        if self.uniform:
            return self.time_at(s)
        return max(0.0, self._clock(self._time_of(s)) - self._T0)

    def where(self, t: float) -> tuple[float, int | None, float]:
        """Where R is at time t, in terms that do not depend on v_weld: (s, dwell, dt).

        ``dwell`` is None while R travels (or at the seam end), else 0 in a corner's turn and 1 in
        the settle after it, ``dt`` [s] how far into that phase R is in the unramped law's time (the
        angle turned is omega_dwell·dt; turns last |angle|/omega_dwell, settles dwell_settle of it,
        whatever v_weld is).

        Parameters
        ----------
        t : float
            Time [s].

        Returns
        -------
        (s, dwell, dt) : tuple
        """
        if self.uniform:            # as Seam.reference: s = s_0 + v_weld·t up to the end
            return min(self.s_0 + self.v_weld * t, self.seam.length), None, 0.0
        dwelling = self.dwelling(t)
        if dwelling is not None:
            return dwelling
        return self.reference(t)[3], None, 0.0

    def dwelling(self, t: float) -> tuple[float, int, float] | None:
        """:meth:`where` while R dwells at a corner, None while it travels (or at the seam end).

        Parameters
        ----------
        t : float
            Time [s].

        Returns
        -------
        (s, dwell, dt) or None
            As :meth:`where`.
        """
        if self.uniform:
            return None
        tau, g = self._unramped(self._T0 + max(t, 0.0))
        if tau < self._t_end:
            i = bisect.bisect_right(self._starts, tau) - 1
            t0, s0, kind, a, _, _ = self._phases[i]
            hair = g == 1.0 and i + 1 < len(self._starts) and self._starts[i + 1] - tau <= self.eps_t
            if kind == _DWELL and not hair:
                return s0, 0 if a != 0.0 else 1, tau - t0
        return None

    def time_of(self, where: tuple[float, int | None, float]) -> float:
        """The time at which R is at ``where`` (:meth:`where`) under this law [s]: its inverse.

        Parameters
        ----------
        where : (s, dwell, dt)
            As :meth:`where` returns.

        Returns
        -------
        float
        """
        s, dwell, dt = where
        if dwell is not None and not self.uniform:
            for t0, s0, kind, a, _, _ in self._phases:
                if kind == _DWELL and s0 == s and (a != 0.0) == (dwell == 0):
                    return self._clock(t0 + dt) - self._T0
        if self.uniform:
            return (s - self.s_0) / self.v_weld
        return self.time_at(s)

    def breaks(self) -> list[float]:
        """Times in (0, end_time] at which v_R or omega_R, or their rates, may jump [s]: seam junctions,
        slow parts, dwells, the ramps' ends, the end.

        Returns
        -------
        list of float
        """
        if self.uniform:
            return sorted({(j - self.s_0) / self.v_weld for j in self.seam.junctions
                           if 0.0 < (j - self.s_0) / self.v_weld <= self.end_time})
        inner = [self._clock(t) - self._T0 for t in self._starts] + [T - self._T0 for T in self._warp_T]
        return sorted({t for t in inner if 0.0 < t < self.end_time}) + ([self.end_time] if self.end_time > 0.0 else [])

    def corners(self) -> list[dict]:
        """Every corner R reaches after the start, with its dwell.

        Returns
        -------
        list of dict
            ``{"s_m", "x_m", "y_m", "angle_deg", "dwell_start_s", "turn_end_s", "dwell_end_s"}``
            (R stands from dwell_start_s, the turn ends at turn_end_s, the travel resumes at
            dwell_end_s), in order.
        """
        if self.uniform:
            return []
        out = []
        for t0, s0, kind, a, b, extra in self._phases:
            if kind == _DWELL and a != 0.0 and t0 >= self._t0 and s0 > self.s_0:
                turn_end = t0 + abs(extra[2]) / self.omega_dwell
                out.append({"s_m": s0, "x_m": extra[0], "y_m": extra[1], "angle_deg": math.degrees(extra[2]),
                            "dwell_start_s": self._clock(t0) - self._T0, "turn_end_s": self._clock(turn_end) - self._T0,
                            "dwell_end_s": self._clock(turn_end + self.dwell_settle) - self._T0})
        return out

    def reference(self, t: float) -> tuple[float, float, float, float, float, float, bool]:
        """The reference at time t: as :meth:`Seam.reference <weldcosim.laws.seam.Seam.reference>`.

        Parameters
        ----------
        t : float
            Time [s].

        Returns
        -------
        (x_R, y_R, phi_R, s_R, v_R, omega_R, end) : tuple
            Pose [m, rad], arc length [m], speed [m/s], yaw rate [rad/s], seam end reached.
        """
        seam = self.seam
        tau, g = self._unramped(self._T0 + max(t, 0.0))
        if tau >= self._t_end:
            x, y, phi = seam.end
            return x, y, phi, seam.length, 0.0, 0.0, True
        i = bisect.bisect_right(self._starts, tau) - 1
        # a hair before a phase start (rounding in t), the rates held over the coming step are the
        # next phase's (docs/model.md §8.8); in a ramp they are continuous there
        if g == 1.0 and i + 1 < len(self._starts) and self._starts[i + 1] - tau <= self.eps_t:
            i += 1
            tau = self._starts[i]
        t0, s0, kind, a, b, extra = self._phases[i]
        dt = tau - t0
        if kind == _DWELL:
            return extra[0], extra[1], b + a * dt, s0, 0.0, a * g, False
        if kind == _CONST:
            s = s0 + self.v_weld * dt
            x, y, phi, kappa = seam.at(s)
            return x, y, phi, s, self.v_weld * g, self.v_weld * kappa * g, False
        du = 2.0 * dt / (a + math.sqrt(max(a * a + 2.0 * b * dt, 0.0)))     # a·du + b·du²/2 = dt
        s = s0 + du
        x, y, phi, _ = seam.at(s)
        v_R = 1.0 / (a + b * du)
        return x, y, phi, s, v_R * g, extra * self.omega_dwell * g, False


def reanchor(old: TimeLaw, new: TimeLaw, t: float) -> float:
    """A change of v_weld at time t (docs/model.md §7.2): the time of the law ``new`` at which R is
    where it is at time t under ``old``, so R goes on from there under ``new``, continuous in s.

    Parameters
    ----------
    old, new : TimeLaw
        The laws before and after the change (same seam, s_0, omega_dwell, dwell_settle).
    t : float
        Time of the change, in ``old``'s time [s].

    Returns
    -------
    float
        The time in ``new``'s time [s]: from then on R is at ``new.reference(t_new + (τ - t))``.
    """
    return new.time_of(old.where(t))


def retuned(seam: "Seam", s_0: float, omega_dwell: float, dwell_settle: float, anchor: tuple[float, float],
            v_weld: float, t: float) -> tuple[float, float]:
    """A sensor's anchor (v_weld in use, time shift) after v_weld was set to ``v_weld`` at time t.

    R is at ``seam.reference(s_0, v, t + shift, ...)`` under the anchor ``(v, shift)``; a new
    v_weld re-anchors it where R is (:func:`reanchor`), an unchanged one keeps it.

    Parameters
    ----------
    seam : Seam
        The seam.
    s_0, omega_dwell, dwell_settle : float
        The time law's other parameters [m, rad/s, s].
    anchor : (float, float)
        (v_weld in use [m/s], time shift [s]); (v_weld, 0.0) from the start.
    v_weld : float
        The welding speed set [m/s].
    t : float
        Time of the change [s].

    Returns
    -------
    (float, float)
        The new anchor.
    """
    v_old, shift = anchor
    if v_weld == v_old:
        return anchor
    old = seam.time_law(s_0, v_old, omega_dwell, dwell_settle)
    new = seam.time_law(s_0, v_weld, omega_dwell, dwell_settle)
    return v_weld, reanchor(old, new, t + shift) - t


def progress_law(seam: "Seam") -> TimeLaw:
    """The progress law of a seam (docs/model.md §7.2): the time law at unit speed, with
    omega_dwell = 1/RHO_SIGMA, no settle and no ramp, from s = 0.  Its "time" is the progress sigma [m]:

        dsigma/ds = max(1, RHO_SIGMA·|kappa|),   and RHO_SIGMA·|angle| at each corner,

    so sigma is arc length wherever |kappa| <= 1/RHO_SIGMA, grows while R turns on the spot, and
    depends on the seam alone (not on v_weld, omega_dwell or dwell_settle).  ``reference(sigma)``
    is R's pose at progress sigma, its heading turning through a corner.

    Parameters
    ----------
    seam : Seam
        The seam.

    Returns
    -------
    TimeLaw
        ``uniform`` when sigma = s everywhere (no corners, no arc tighter than RHO_SIGMA).
    """
    return seam.time_law(0.0, 1.0, 1.0 / RHO_SIGMA, 0.0, 0.0)


def progress(law: TimeLaw, t: float, s_R: float, v_R: float, omega_R: float) -> tuple[float, float]:
    """R's progress sigma_R and its rate at time t under the time law ``law`` (docs/model.md §7.2).

    sigma_R is the progress law's (:func:`progress_law`) value where R is: monotone through travel
    and through a corner's turn, still while R settles after it or has reached the seam end.  Its
    rate is max(v_R, RHO_SIGMA·|omega_R|): v_R·max(1, RHO_SIGMA·|kappa|) while R travels,
    RHO_SIGMA·omega_dwell while it turns on the spot, 0 while it stands.

    Parameters
    ----------
    law : TimeLaw
        The sensor's time law in use (``t`` in its time).
    t : float
        Time [s].
    s_R, v_R, omega_R : float
        R's arc length, speed and yaw rate at t under ``law`` [m, m/s, rad/s].

    Returns
    -------
    (sigma_R, dsigma_R) : tuple of float
        [m], [m/s].
    """
    p = law._progress                       # progress_law(law.seam)
    rate = max(v_R, RHO_SIGMA * abs(omega_R))
    # where R is (law.where(t)): s_R, and the phase of a dwell (not the reference a second time)
    dwelling = law.dwelling(t)
    if dwelling is None:        # R travels (always on a uniform law: it never turns on the spot)
        return p.leave_time(s_R), rate
    s, dwell, dt = dwelling
    end = p.leave_time(s)                   # the progress once the corner's turn is done
    if dwell == 1:
        return end, rate
    return min(p.time_at(s) + RHO_SIGMA * law.omega_dwell * dt, end), rate


def sensed(seam: "Seam", s_0: float, v_weld: float, t: float, omega_dwell: float,
           dwell_settle: float) -> tuple[float, float, float, float, float, float, bool, float, float]:
    """What a sensor outputs of R at time t (its own time law's time): :meth:`Seam.reference
    <weldcosim.laws.seam.Seam.reference>` and :func:`progress`.

    Parameters
    ----------
    seam : Seam
        The seam.
    s_0, v_weld : float
        Arc length at t = 0 [m], welding speed [m/s].
    t : float
        Time in the law's time (the sensor's time plus its anchor's shift) [s].
    omega_dwell, dwell_settle : float
        [rad/s], [s].

    Returns
    -------
    (x_R, y_R, phi_R, s_R, v_R, omega_R, end, sigma_R, dsigma_R) : tuple
        As ``Seam.reference``, then the progress [m] and its rate [m/s].
    """
    law = seam.time_law(s_0, v_weld, omega_dwell, dwell_settle)
    ref = seam.reference(s_0, v_weld, t, omega_dwell, dwell_settle, law)
    return (*ref, *progress(law, t, ref[3], ref[4], ref[5]))
