"""The seam description of a scenario: segments, a seam file, or measured points."""
from __future__ import annotations

import csv
import math
import tomllib
from pathlib import Path

from ..laws.seam import Seam, SeamError
from .errors import Reader, ScenarioError

__all__ = ["read_seam", "measured_seam", "MAX_FIT_DEVIATION", "MAX_KINK_DEG"]

MAX_FIT_DEVIATION = 0.002       # m: a measured point farther from the fitted seam rejects it
"""A measured point farther than this from the fitted seam, at its own arc length, rejects the fit [m]."""
MAX_KINK_DEG = 60.0
"""A turn of more than this between consecutive point-to-point directions rejects the points [deg]."""


def read_seam(r: Reader, depth: int = 0) -> tuple[Seam, dict | None]:
    """The ``[seam]`` table: segments, a ``file`` with a seam, or a measured ``csv``.

    Parameters
    ----------
    r : Reader
        The ``[seam]`` table.
    depth : int
        How many seam files led here (a chain longer than 8 is refused).

    Returns
    -------
    (seam, fit) : tuple of (Seam, dict or None)
        fit says how well a measured seam fits its points (None for other seams).

    Raises
    ------
    ScenarioError
        Naming the file and the key.
    """
    if "file" in r.table:
        r.check_keys(["file"])
        p = r.file("file")
        if depth > 8:
            raise r.err("file", f"seam files refer to each other more than 8 deep (a cycle?) at {p}")
        try:
            data = tomllib.loads(p.read_text(encoding="utf-8-sig"))
        except tomllib.TOMLDecodeError as exc:
            raise ScenarioError(f"{p}: not valid TOML: {exc}") from None
        except UnicodeDecodeError as exc:
            raise ScenarioError(f"{p}: not a UTF-8 text file ({exc.reason} at byte {exc.start}); "
                                f"expected a TOML seam") from None
        return read_seam(Reader(p, data.get("seam", data), "seam"), depth + 1)
    if "csv" in r.table:
        r.check_keys(["csv", "smoothing", "spacing"])
        return measured_seam(r.file("csv"), r.number("smoothing", 1e-7, nonneg=True),
                             r.number("spacing", 0.005, positive=True), r)
    try:
        return Seam(r.table), None
    except SeamError as exc:
        raise ScenarioError(f"{r.label}: {exc}") from None


def measured_seam(csv_path: str | Path, smoothing: float = 1e-7, spacing: float = 0.005,
                  reader: Reader | None = None) -> tuple[Seam, dict]:
    """A seam from measured points (CSV with columns x, y in m).

    A smoothing parametric spline (scipy) is fitted through the points, and
    its curvature, sampled every ``spacing`` m of arc length, becomes a chain
    of clothoids: curvature piecewise linear and continuous, heading
    continuous.

    Parameters
    ----------
    csv_path : str or Path
        CSV file with a header ``x,y`` and one point per line [m].
    smoothing : float
        The spline's mean squared residual per point [m^2].
    spacing : float
        Arc length between curvature samples, i.e. the clothoids' length [m].
    reader : Reader, optional
        The scenario table the CSV comes from, for messages.

    Returns
    -------
    (seam, fit) : tuple of (Seam, dict)
        fit gives the number of points and the largest and RMS distance [m]
        from each point to the seam at that point's own arc length (its
        chord length along the points mapped onto the curve), and the
        distance from the last point to the seam's end.

    Raises
    ------
    ScenarioError
        When the file cannot be read, is malformed, has fewer than 6 points,
        a gap, a repeated point or a kink of more than :data:`MAX_KINK_DEG`
        (points that reverse), points whose nearest places on the curve do
        not progress monotonically (points that revisit), or when the fitted
        seam is too tight, or farther than :data:`MAX_FIT_DEVIATION` from a
        point at its own arc length or from the last point at its end.
    """
    import numpy as np
    from scipy.interpolate import make_splprep

    where = f"{csv_path}"
    try:
        with open(csv_path, newline="", encoding="utf-8-sig") as fh:
            rows = [(i, row) for i, row in enumerate(csv.reader(fh), start=1) if any(c.strip() for c in row)]
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"{where}: cannot read: {exc}") from None
    if not rows or [c.strip().lower() for c in rows[0][1][:2]] != ["x", "y"]:
        raise ScenarioError(f"{where}: expected a header line 'x,y' (metres), found {rows[0][1] if rows else 'nothing'}")
    pts, lines = [], [i for i, _ in rows[1:]]
    for i, row in rows[1:]:
        try:
            x, y = float(row[0]), float(row[1])
        except (ValueError, IndexError):
            raise ScenarioError(f"{where}: line {i}: expected two numbers x,y, found {row!r}") from None
        if not (math.isfinite(x) and math.isfinite(y)):
            raise ScenarioError(f"{where}: line {i}: non-finite value {row!r}")
        pts.append((x, y))
    pts = np.array(pts)
    if len(pts) and np.abs(pts).max() > 50.0:
        raise ScenarioError(f"{where}: coordinates up to {np.abs(pts).max():g}: expected metres (is the file in mm?)")
    if len(pts) < 6:
        raise ScenarioError(f"{where}: expected at least 6 points, found {len(pts)}")
    d = np.hypot(*np.diff(pts, axis=0).T)
    if np.any(d == 0):
        raise ScenarioError(f"{where}: line {lines[int(np.argmin(d)) + 1]}: repeated point")
    gap = int(np.argmax(d))
    if d[gap] > 5.0 * np.median(d):
        raise ScenarioError(f"{where}: the points are not continuous: a gap of {1e3 * d[gap]:.1f} mm between "
                            f"lines {lines[gap]} and {lines[gap + 1]} (median spacing {1e3 * np.median(d):.1f} mm)")
    seg = np.diff(pts, axis=0)
    heading = np.arctan2(seg[:, 1], seg[:, 0])
    turn = np.degrees(np.abs((np.diff(heading) + np.pi) % (2 * np.pi) - np.pi))
    if len(turn) and turn.max() > MAX_KINK_DEG:
        k = int(np.argmax(turn))
        raise ScenarioError(f"{where}: line {lines[k + 1]}: the points turn by {turn[k]:.0f} deg there "
                            f"(more than {MAX_KINK_DEG:g} deg between neighbours): a kink, or points that "
                            f"double back; expected points in welding order along a smooth seam")
    u = np.concatenate([[0], np.cumsum(d)])
    spl, _ = make_splprep(pts.T, u=u, k=5, s=smoothing * len(pts))
    # arc length of the spline, then curvature at equal arc-length spacing
    uu = np.linspace(0, u[-1], 20 * len(pts) + 1)
    dx, dy = spl(uu, 1)
    speed = np.hypot(dx, dy)
    s_of_u = np.concatenate([[0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(uu))])
    n = max(2, int(round(s_of_u[-1] / spacing)))
    s_k = np.linspace(0, s_of_u[-1], n + 1)
    u_k = np.interp(s_k, s_of_u, uu)
    (dx, dy), (ddx, ddy) = spl(u_k, 1), spl(u_k, 2)
    kappa = (dx * ddy - dy * ddx) / np.hypot(dx, dy) ** 3
    x0, y0 = spl(0.0)
    spec = {"x0": float(x0), "y0": float(y0), "phi0": float(math.atan2(dy[0], dx[0])),
            "segments": [{"type": "clothoid", "length": float(s_k[i + 1] - s_k[i]),
                          "kappa_start": float(kappa[i]), "kappa_end": float(kappa[i + 1])} for i in range(n)]}
    try:
        seam = Seam(spec)
    except SeamError as exc:
        msg = (f"the smoothed curve is too tight ({exc}): raise 'smoothing' (noisy points) or check the "
               f"points for a kink")
        raise (reader.err("smoothing", msg) if reader else ScenarioError(f"{where}: {msg}")) from None
    # honest fit: each point against the seam at its own arc length (its chord length mapped
    # onto the curve), so points that double back or revisit cannot hide near another part
    s_pt = np.interp(u, uu, s_of_u)
    at_own = np.array([seam.at(min(si, seam.length))[:2] for si in s_pt])
    dist = np.hypot(*(pts - at_own).T)
    i_worst = int(np.argmax(dist))
    end_gap = float(math.hypot(seam.end[0] - pts[-1, 0], seam.end[1] - pts[-1, 1]))
    fit = {"points": int(len(pts)), "max_deviation_m": float(dist.max()),
           "rms_deviation_m": float(np.sqrt(np.mean(dist ** 2))), "end_gap_m": end_gap}

    def refuse(msg: str) -> ScenarioError:
        return reader.err("csv", msg) if reader else ScenarioError(f"{where}: {msg}")
    # monotone progress: the nearest place on the curve of each point moves forward
    samples = np.array([seam.at(s)[:2] for s in np.linspace(0, seam.length, 20 * n + 1)])
    s_samples = np.linspace(0, seam.length, 20 * n + 1)
    near = s_samples[np.argmin(np.hypot(pts[:, None, 0] - samples[None, :, 0],
                                        pts[:, None, 1] - samples[None, :, 1]), axis=1)]
    back = np.diff(near)
    if len(back) and back.min() < -MAX_FIT_DEVIATION:
        k = int(np.argmin(back))
        raise refuse(f"line {lines[k + 1]}: the point lies {1e3 * -back[k]:.1f} mm of arc length behind the "
                     f"one before it on the fitted seam: the points revisit or reverse; expected points in "
                     f"welding order")
    if fit["max_deviation_m"] > MAX_FIT_DEVIATION:
        raise refuse(f"line {lines[i_worst]}: the smoothed seam passes {1e3 * fit['max_deviation_m']:.2f} mm "
                     f"from this point at its own arc length (more than {1e3 * MAX_FIT_DEVIATION:g} mm): "
                     f"adjust 'smoothing' (larger smooths noise, smaller follows the points) or 'spacing', "
                     f"or check the points")
    if end_gap > MAX_FIT_DEVIATION:
        raise refuse(f"the fitted seam ends {1e3 * end_gap:.2f} mm from the last point (line {lines[-1]}; more "
                     f"than {1e3 * MAX_FIT_DEVIATION:g} mm): check the points")
    fit["points_xy"] = pts.tolist()     # for the figures
    return seam, fit
