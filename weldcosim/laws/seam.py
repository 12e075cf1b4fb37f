"""Seam geometry: a start pose plus tangentially joined segments, by arc length.

Every segment has a length L and a curvature that varies linearly from
kappa_start to kappa_end over it (a line: both 0; an arc: both 1/radius with
the sign of the turn; a clothoid: anything).  Segments start where the
previous one ends, with its heading, so a seam is C1 by construction; its
curvature is continuous inside segments and may jump at junctions.

Seam descriptions are plain dicts (the JSON string the sensor FMU takes):

    {"x0": 0.28, "y0": 0.40, "phi0": 0.0,
     "segments": [{"type": "line", "length": 0.15},
                  {"type": "arc", "length": 0.3, "radius": 0.19099, "turn": "left"},
                  {"type": "arc", "radius": 0.2, "angle_deg": -90},
                  {"type": "arc", "length": 0.1, "angle_deg": 30, "turn": "right"},
                  {"type": "arc", "curvature": -4.0, "length": 0.05},
                  {"type": "clothoid", "length": 0.1, "kappa_start": 0, "kappa_end": 5}]}

An arc takes any two of ``radius``, ``angle`` (or ``angle_deg``) and ``length``, or
``curvature`` with ``length`` or ``angle``; angle and curvature are signed (+ = left)
unless ``turn`` = "left" | "right" is given (then unsigned).  Lengths in m, angles
in rad unless the key ends in ``_deg``, curvature in 1/m.

A corner, ``{"type": "corner", "angle_deg": 90}`` (or ``"angle"`` in rad; signed, + = left,
or unsigned with ``turn``), is a jump of the heading at a point, between two segments of
positive length: the seam is then only C0 there (docs/model.md §7.2).
"""
from __future__ import annotations

import bisect
import math
from typing import cast

from . import jsontext
from .platform import unicycle_step
from .timing import DWELL_SETTLE, OMEGA_DWELL, RAMP_TIME, TimeLaw

__all__ = ["Seam", "SeamError", "PAPER_SEAM", "MAX_CURVATURE", "MAX_PIECES", "MAX_LENGTH", "MAX_COORDINATE"]


_JUNCTION_EPS = 1e-9   # m: an arc length this close before a junction is at it (rounding in t)


class SeamError(ValueError):
    """A seam description is malformed; the message names the offending key."""


# 8-point Gauss-Legendre nodes and weights on [0, 1]
_GL_X = (0.019855071751231856, 0.10166676129318664, 0.2372337950418355,
         0.4082826787521751, 0.5917173212478249, 0.7627662049581645,
         0.8983332387068134, 0.9801449282487681)
_GL_W = (0.05061426814518813, 0.11119051722668724, 0.15685332293894363,
         0.18134189168918100, 0.18134189168918100, 0.15685332293894363,
         0.11119051722668724, 0.05061426814518813)
_MAX_CLOTHOID_TURN = 0.05   # rad of heading change per internal piece
MAX_CURVATURE = 1000.0      # 1/m: a 1 mm radius; beyond it a seam is not a weld path
MAX_PIECES = 100_000        # internal pieces of one seam: bounds the work a small file can ask for
MAX_LENGTH = 100.0          # m: over 3.7 h of welding at 7.5 mm/s
MAX_COORDINATE = 1000.0     # m: |x0|, |y0| of the seam start (a workshop, not a continent)

PAPER_SEAM = {
    "x0": 0.280, "y0": 0.400, "phi0": 0.0,
    "segments": [
        {"type": "line", "length": 0.150},
        {"type": "arc", "length": 0.300, "radius": 0.300 / (math.pi / 2), "turn": "left"},
        {"type": "arc", "length": 0.450, "radius": 0.450 / (math.pi / 2), "turn": "right"},
        {"type": "line", "length": 0.150},
    ],
}
"""The reconstructed seam of the paper's simulation (docs/model.md §7.1)."""


def _number(seg, key, where, positive=False):
    if key not in seg:
        raise SeamError(f"{where}: missing key '{key}'")
    val = seg[key]
    if isinstance(val, bool) or not isinstance(val, (int, float)) or not math.isfinite(val):
        raise SeamError(f"{where}.{key}: expected a finite number, found {val!r}")
    if positive and val <= 0.0:
        raise SeamError(f"{where}.{key}: expected a positive number, found {val!r}")
    return float(val)


def _angle(d, key, where):
    """Read ``key`` [rad] or ``key_deg`` [deg]; exactly one must be given."""
    has_rad, has_deg = key in d, f"{key}_deg" in d
    if has_rad and has_deg:
        raise SeamError(f"{where}: give either '{key}' or '{key}_deg', not both")
    if has_deg:
        return math.radians(_number(d, f"{key}_deg", where))
    return _number(d, key, where)


_KEYS = {
    "line": {"type", "length"},
    "arc": {"type", "length", "radius", "turn", "angle", "angle_deg", "curvature"},
    "clothoid": {"type", "length", "kappa_start", "kappa_end"},
    "corner": {"type", "angle", "angle_deg", "turn"},
}


def _corner(seg, where):
    """The signed heading jump [rad] of a corner: |angle| in (0, pi)."""
    if "angle" not in seg and "angle_deg" not in seg:
        raise SeamError(f"{where}: missing key 'angle_deg' (or 'angle' in rad): a corner's turn")
    key = "angle_deg" if "angle_deg" in seg else "angle"
    angle = _angle(seg, "angle", where)
    turn = seg.get("turn")
    if turn is not None:
        if turn not in ("left", "right"):
            raise SeamError(f"{where}.turn: expected 'left' or 'right', found {turn!r}")
        if angle < 0.0:
            raise SeamError(f"{where}.{key}: with 'turn', give the angle unsigned (found {seg[key]!r})")
        angle = angle if turn == "left" else -angle
    if angle == 0.0 or not abs(angle) < math.pi:
        raise SeamError(f"{where}.{key}: expected a corner of more than 0 and less than 180 deg "
                        f"(a reversal is no weld path; no turn is no corner), found {seg[key]!r}")
    return angle


def _segment_curvatures(seg, where):
    """(length, kappa_start, kappa_end) of one segment description."""
    if not isinstance(seg, dict):
        raise SeamError(f"{where}: expected a table with a 'type', found {seg!r}")
    kind = seg.get("type")
    if kind not in _KEYS:
        raise SeamError(f"{where}.type: expected one of {sorted(_KEYS)}, found {kind!r}")
    if kind == "corner":
        raise SeamError(f"{where}: a corner belongs between two segments of positive length")
    unknown = set(seg) - _KEYS[kind]
    if unknown:
        raise SeamError(f"{where}: unknown key(s) {sorted(unknown)} for a {kind}; "
                        f"allowed: {sorted(_KEYS[kind])}")
    if kind == "line":
        return _number(seg, "length", where, positive=True), 0.0, 0.0
    if kind == "clothoid":
        return (_number(seg, "length", where, positive=True),
                _number(seg, "kappa_start", where), _number(seg, "kappa_end", where))
    return _arc(seg, where)


def _arc(seg, where):
    """(length, kappa, kappa) of an arc given by two of radius, angle and length, or by curvature."""
    has = {k for k in ("radius", "length", "curvature") if k in seg}
    if "angle" in seg or "angle_deg" in seg:
        has.add("angle")
    if "curvature" in has:
        if "radius" in has or len(has) != 2:
            raise SeamError(f"{where}: an arc by 'curvature' takes one of 'length' or 'angle'/'angle_deg' "
                            f"besides it (and no 'radius'); found {sorted(has)}")
    elif len(has) != 2:
        raise SeamError(f"{where}: an arc takes two of 'radius', 'angle' (or 'angle_deg') and 'length', or "
                        f"'curvature' with one of 'length' and 'angle'; found {sorted(has) or 'none'}")
    signed = [(k, v) for k, v in ((k, _angle(seg, "angle", where) if k == "angle" else _number(seg, k, where))
                                  for k in ("angle", "curvature") if k in has)]
    for k, v in signed:
        if v == 0.0:
            raise SeamError(f"{where}.{k}: expected a non-zero {k} (a straight is a 'line')")
    if len(signed) == 2 and (signed[0][1] > 0) != (signed[1][1] > 0):
        raise SeamError(f"{where}: 'angle' and 'curvature' turn different ways")
    turn = seg.get("turn")
    if turn is not None:
        if turn not in ("left", "right"):
            raise SeamError(f"{where}.turn: expected 'left' or 'right', found {turn!r}")
        for k, v in signed:
            if v < 0.0:
                raise SeamError(f"{where}.{k}: with 'turn', give the {k} unsigned (found {v!r})")
        sign = 1.0 if turn == "left" else -1.0
    elif signed:
        sign = math.copysign(1.0, signed[0][1])
    else:
        raise SeamError(f"{where}.turn: an arc by radius and length needs 'turn' = 'left' or 'right'")
    mag = {k: abs(v) for k, v in signed}
    length = _number(seg, "length", where, positive=True) if "length" in has else None
    if "radius" in has:
        radius = _number(seg, "radius", where, positive=True)
        kappa = 1.0 / radius
        if length is None:
            length = radius * mag["angle"]
    elif "curvature" in mag:
        kappa = mag["curvature"]
        if length is None:
            length = mag["angle"] / kappa
    else:
        kappa = mag["angle"] / length
    return length, math.copysign(kappa, sign), math.copysign(kappa, sign)


class Seam:
    """A planar curve parametrised by arc length s [m]: C1 but at its corners.

    Parameters
    ----------
    spec : dict or Seam
        Seam description (see the module docstring), or a seam to copy.

    Attributes
    ----------
    length : float
        Arc length of the seam [m].
    segments : list of (length, kappa_start, kappa_end)
        The segments [m, 1/m, 1/m].
    junctions : list of float
        Arc length at each segment start and at the end [m].
    corners : list of (s, angle)
        Arc length [m] and signed heading jump [rad] of each corner (+ = left).
    end : (x, y, phi)
        The end pose [m, m, rad].

    Raises
    ------
    SeamError
        Naming the offending key.
    """

    def __init__(self, spec: dict | Seam) -> None:
        if isinstance(spec, Seam):
            spec = spec.spec
        if not isinstance(spec, dict):
            raise SeamError(f"seam: expected a table with x0, y0, phi0, segments; found {type(spec).__name__}")
        unknown = set(spec) - {"x0", "y0", "phi0", "phi0_deg", "segments"}
        if unknown:
            raise SeamError(f"seam: unknown key(s) {sorted(unknown)}; allowed: x0, y0, phi0 (or phi0_deg), segments")
        x = _number(spec, "x0", "seam")
        y = _number(spec, "y0", "seam")
        for key, v in (("x0", x), ("y0", y)):
            if abs(v) > MAX_COORDINATE:
                raise SeamError(f"seam.{key} = {v:g} m: expected at most {MAX_COORDINATE:g} m from the origin")
        phi = _angle(spec, "phi0", "seam")
        segs = spec.get("segments")
        if not isinstance(segs, list) or not segs:
            raise SeamError("seam.segments: expected a non-empty list of segments")
        self.spec: dict = spec
        self.segments = []          # (length, kappa_start, kappa_end)
        self.junctions = [0.0]      # arc length at segment starts and the end
        self._s, self._pieces = [], []
        self._laws: dict[tuple, TimeLaw] = {}   # (s_0, v_weld, omega_dwell, dwell_settle, ramp) -> TimeLaw
        if len(segs) > MAX_PIECES:
            raise SeamError(f"seam.segments: {len(segs)} segments: expected at most MAX_PIECES = {MAX_PIECES}")
        parsed: list[tuple[float, float, float, float, int]] = []     # (length, kappa_0, kappa_1, sigma, pieces)
        total, pieces = 0.0, 0
        for i, seg in enumerate(segs):          # every count first: the limits before any work
            if isinstance(seg, dict) and seg.get("type") == "corner":
                where = f"seam.segments[{i}]"
                unknown = set(seg) - _KEYS["corner"]
                if unknown:
                    raise SeamError(f"{where}: unknown key(s) {sorted(unknown)} for a corner; "
                                    f"allowed: {sorted(_KEYS['corner'])}")
                angle = _corner(seg, where)
                if not parsed or parsed[-1][0] == 0.0 or i == len(segs) - 1:
                    raise SeamError(f"{where}: a corner belongs between two segments of positive length "
                                    f"(not first, last or next to another corner)")
                parsed.append((0.0, angle, angle, 0.0, 0))
                continue
            length, k0, k1 = _segment_curvatures(seg, f"seam.segments[{i}]")
            if max(abs(k0), abs(k1)) > MAX_CURVATURE:
                raise SeamError(f"seam.segments[{i}]: curvature {max(abs(k0), abs(k1)):g} 1/m: expected at most "
                                f"{MAX_CURVATURE:g} 1/m (a radius of at least {1e3 / MAX_CURVATURE:g} mm)")
            sigma = (k1 - k0) / length
            turn = abs(k0) * length + 0.5 * abs(sigma) * length * length
            n = 1 if sigma == 0.0 else max(1, math.ceil(turn / _MAX_CLOTHOID_TURN))
            total, pieces = total + length, pieces + n
            if total > MAX_LENGTH:
                raise SeamError(f"seam.segments[{i}]: the seam is {total:g} m long up to here: expected at most "
                                f"MAX_LENGTH = {MAX_LENGTH:g} m (a length in mm?)")
            if pieces > MAX_PIECES:
                raise SeamError(f"seam.segments[{i}]: this {seg.get('type', 'segment')} turns by {turn:.3g} rad and "
                                f"needs {n:.3g} internal pieces ({pieces:.3g} up to here): expected at most "
                                f"MAX_PIECES = {MAX_PIECES} for the whole seam")
            parsed.append((length, k0, k1, sigma, n))
        s = 0.0
        self.corners = []           # (s, signed heading jump [rad]) of each corner, in order
        for length, k0, k1, sigma, n in parsed:
            if length == 0.0:       # a corner: the next piece starts turned
                self.corners.append((s, k0))
                phi += k0
                continue
            self.segments.append((length, k0, k1))
            for j in range(n):
                piece = (length / n, k0 + sigma * length * j / n, sigma, x, y, phi)
                self._s.append(s)
                self._pieces.append(piece)
                x, y, phi = self._along(piece, piece[0])
                s += piece[0]
            self.junctions.append(s)
        self.length = s
        self.end = (x, y, phi)

    @staticmethod
    def _along(piece, u):
        _, k0, sigma, x0, y0, phi0 = piece
        phi = phi0 + k0 * u + 0.5 * sigma * u * u
        if sigma == 0.0:
            return unicycle_step(x0, y0, phi0, 1.0, k0, u)
        cx = cy = 0.0
        for g, w in zip(_GL_X, _GL_W):
            t = g * u
            a = phi0 + k0 * t + 0.5 * sigma * t * t
            cx += w * math.cos(a)
            cy += w * math.sin(a)
        return x0 + u * cx, y0 + u * cy, phi

    def at(self, s: float) -> tuple[float, float, float, float]:
        """Point, heading and curvature at arc length s.

        Beyond the ends the seam is extended along its end tangents.

        Parameters
        ----------
        s : float
            Arc length [m].

        Returns
        -------
        (x, y, phi, kappa) : tuple of float
            Position [m], heading [rad] and curvature [1/m].
        """
        if s < 0.0:
            x, y, phi = self._pieces[0][3:]
            return x + s * math.cos(phi), y + s * math.sin(phi), phi, 0.0
        if s >= self.length:
            x, y, phi = self.end
            d = s - self.length
            return x + d * math.cos(phi), y + d * math.sin(phi), phi, (0.0 if d > 0 else self.segments[-1][2])
        i = bisect.bisect_right(self._s, s) - 1
        piece = self._pieces[i]
        u = s - self._s[i]
        x, y, phi = self._along(piece, u)
        return x, y, phi, piece[1] + piece[2] * u

    def time_law(self, s_0: float, v_weld: float, omega_dwell: float = OMEGA_DWELL,
                 dwell_settle: float = DWELL_SETTLE, ramp: float = RAMP_TIME) -> TimeLaw:
        """The reference's time law on this seam (docs/model.md §7.2), kept for the next call.

        Parameters
        ----------
        s_0 : float
            Arc length at t = 0 [m].
        v_weld : float
            Welding speed [m/s].
        omega_dwell : float
            Largest yaw rate of the reference [rad/s].
        dwell_settle : float
            Stop after each corner's turn [s].
        ramp : float
            The ramp at each jump of v_R or omega_R [s] (docs/model.md §7.2); 0: none.

        Returns
        -------
        TimeLaw
        """
        key = (s_0, v_weld, omega_dwell, dwell_settle, ramp)
        law = self._laws.get(key)
        if law is None:
            if len(self._laws) > 8:
                self._laws.clear()
            law = self._laws[key] = TimeLaw(self, s_0, v_weld, omega_dwell, dwell_settle, ramp)
        return law

    def reference(self, s_0: float, v_weld: float, t: float, omega_dwell: float = OMEGA_DWELL,
                  dwell_settle: float = DWELL_SETTLE,
                  law: TimeLaw | None = None) -> tuple[float, float, float, float, float, float, bool]:
        """The reference point R moving along the seam at v_weld from s_0 (eq. 7).

        It slows where v_weld·|kappa| > omega_dwell, turns on the spot at corners
        (docs/model.md §7.2) and stops at the seam end.

        Parameters
        ----------
        s_0 : float
            Arc length at t = 0 [m].
        v_weld : float
            Welding speed [m/s].
        t : float
            Time [s].
        omega_dwell : float
            Largest yaw rate of the reference [rad/s].
        dwell_settle : float
            Stop after each corner's turn [s].
        law : TimeLaw, optional
            ``self.time_law(s_0, v_weld, omega_dwell, dwell_settle)``, when the caller has it.

        Returns
        -------
        (x_R, y_R, phi_R, s_R, v_R, omega_R, end) : tuple
            Pose [m, rad], arc length [m], speed [m/s], yaw rate [rad/s] and
            whether the seam end has been reached.
        """
        if law is None:
            law = self.time_law(s_0, v_weld, omega_dwell, dwell_settle)
        if not law.uniform:
            return law.reference(t)
        s = s_0 + v_weld * t
        end = s >= self.length
        if end:
            s, v_weld = self.length, 0.0
        x, y, phi, kappa = self.at(s)
        # omega_R is held over the coming step: at a junction it is the curvature ahead, also when
        # rounding in t puts s a hair before it (docs/model.md §8.8)
        i = bisect.bisect_left(self.junctions, s - _JUNCTION_EPS)
        if not end and i < len(self.junctions) and 0.0 < self.junctions[i] - s <= _JUNCTION_EPS:
            kappa = self.at(self.junctions[i])[3]
        return x, y, phi, s, v_weld, v_weld * kappa, end

    def sample(self, n: int = 500) -> list[tuple[float, float, float, float, float]]:
        """The seam at n + 1 equally spaced arc lengths.

        Parameters
        ----------
        n : int
            Number of intervals.

        Returns
        -------
        list of (s, x, y, phi, kappa)
            Arc length [m], position [m], heading [rad], curvature [1/m].
        """
        return [(s, *self.at(s)) for s in (self.length * k / n for k in range(n + 1))]

    def to_json(self) -> str:
        """The seam description as a compact JSON string (the sensor's ``seam`` parameter).

        Returns
        -------
        str
        """
        return jsontext.dumps(self.spec)

    @classmethod
    def from_json(cls, text: str) -> Seam:
        """Parse a seam from its JSON description.

        Parameters
        ----------
        text : str
            JSON seam description (see the module docstring).

        Returns
        -------
        Seam

        Raises
        ------
        SeamError
            If ``text`` is not valid JSON or not a valid seam.
        """
        return cls(cast(dict, jsontext.loads(text, SeamError, "seam")))    # checked by the constructor
