"""The seam description of a scenario: segments, a seam file, or measured points."""
from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any

import numpy as np

from ..laws.seam import Seam, SeamError
from ..limits import MAX_MEASURED_POINTS, MAX_SEAM_FILE_READS, MAX_SEAM_PIECES
from .errors import Reader, ScenarioError, parse_toml
from .fit import CORNER_DEG, CORNER_WINDOW, MAX_CORNER_DEG, corner_segment, find_corners, fit_piece, noise_level

__all__ = ["read_seam", "measured_seam", "fit_measured_points", "placed", "polyline_spec", "read_polyline_csv",
           "MAX_FIT_DEVIATION", "MAX_KINK_DEG", "UNITS", "JOIN_TOLERANCE", "DEFAULT_TOLERANCE", "DEFAULT_SPACING"]

UNITS = {"m": 1.0, "mm": 1e-3}
"""Length units a measured CSV may be in -> metres per unit."""
MIN_SEAM_LENGTH = 0.005            # m: shorter is a units typo (mm read as m), not a weld
"""The shortest seam a scenario may have [m]."""
MAX_SEAM_LENGTH = 20.0             # m: longer is a units typo (mm given as m) for this platform
"""The longest seam a scenario may have [m]."""
JOIN_TOLERANCE = (0.0005, math.radians(1.0))
"""Largest gap [m] and heading step [rad] between pieces joined with ``join = "check"``."""

MAX_FIT_DEVIATION = 0.002       # m: a measured point farther from the fitted seam rejects it
"""A measured point farther than this from the fitted seam, at its own arc length, rejects the fit,
and the largest ``tolerance`` [m]."""
DEFAULT_TOLERANCE = 0.0001
"""The fit's default bound on the distance from every measured point to the seam [m] (docs/model.md §7.3)."""
DEFAULT_SPACING = 0.005
"""The default length of the fitted clothoids [m]."""
PROGRESS_SAMPLE_M = MAX_FIT_DEVIATION / 8
"""Sample spacing of the fitted seam for the points' monotone-progress check [m] (0.25 mm; at
the default spacing of 5 mm, 20 samples a segment)."""
MEASURED_LINE_BYTES = 200
"""Longest line of a measured-points CSV, on average [bytes] (with MAX_MEASURED_POINTS, the file size read)."""
MAX_KINK_DEG = 60.0
"""A turn of more than this between consecutive point-to-point directions rejects the points, unless
it is at a corner (:data:`~weldcosim.scenario.fit.MAX_CORNER_DEG`) [deg]."""


_CSV_KEYS = ["csv", "smoothing", "spacing", "columns", "unit", "phi0", "phi0_deg", "heading_tolerance_deg",
             "tolerance", "corners", "corner_deg", "corner_window"]


def read_seam(r: Reader, depth: int = 0, budget: dict | None = None) -> tuple[Seam, dict | None]:
    """The ``[seam]`` table: segments, a ``file`` with a seam, or a measured ``csv``.

    Parameters
    ----------
    r : Reader
        The ``[seam]`` table.
    depth : int
        How many seam files led here (a chain longer than 8 is refused).
    budget : dict, optional
        Seam files read and segments built so far in this scenario (pieces that
        list files that list files multiply the work: both are limited,
        :data:`~weldcosim.limits.MAX_SEAM_FILE_READS`, :data:`~weldcosim.limits.MAX_SEAM_PIECES`).

    Returns
    -------
    (seam, fit) : tuple of (Seam, dict or None)
        fit says how well a measured seam fits its points (None for other seams).

    Raises
    ------
    ScenarioError
        Naming the file and the key.
    """
    budget = {"files": 0, "segments": 0} if budget is None else budget
    if "file" in r.table:
        r.check_keys(["file"])
        p = r.file("file")
        budget["files"] += 1
        if budget["files"] > MAX_SEAM_FILE_READS:
            raise r.err("file", f"more than MAX_SEAM_FILE_READS = {MAX_SEAM_FILE_READS} seam files read for one "
                                f"seam (pieces that list files that list files multiply): at {p}")
        if depth > 8:
            raise r.err("file", f"seam files refer to each other more than 8 deep (a cycle?) at {p}")
        try:
            data = parse_toml(p.read_text(encoding="utf-8-sig"), p)
        except UnicodeDecodeError as exc:
            raise ScenarioError(f"{p}: not a UTF-8 text file ({exc.reason} at byte {exc.start}); "
                                f"expected a TOML seam") from None
        return read_seam(Reader(p, data.get("seam", data), "seam"), depth + 1, budget)
    if "pieces" in r.table:
        return _pieces(r, depth, budget)
    if "points" in r.table or "polyline" in r.table:
        return _polyline(r, budget), None
    if "csv" in r.table:
        r.check_keys(_CSV_KEYS)
        cols = r.table.get("columns", ["x", "y"])
        if not (isinstance(cols, list) and len(cols) == 2 and all(isinstance(c, str) and c.strip() for c in cols)):
            raise r.err("columns", f"expected the names of the x and y columns, e.g. [\"x\", \"y\"], found {cols!r}")
        unit = r.string("unit", "m", choices=list(UNITS))
        corners = r.table.get("corners", True)
        if not isinstance(corners, bool):
            raise r.err("corners", f"expected true (detect corners and keep them sharp) or false, found {corners!r}")
        smoothing = r.number("smoothing", 0.0, nonneg=True) or None       # 0 or absent: the points' own noise
        seam, fit = measured_seam(r.file("csv"), smoothing, r.number("spacing", DEFAULT_SPACING, positive=True), r,
                                  columns=tuple(cols), unit=unit,
                                  tolerance=r.number("tolerance", DEFAULT_TOLERANCE, positive=True),
                                  corners=corners, corner_deg=r.number("corner_deg", CORNER_DEG, positive=True),
                                  corner_window=r.number("corner_window", CORNER_WINDOW, positive=True))
        if "phi0" in r.table or "phi0_deg" in r.table:
            declared, tol = r.angle("phi0"), math.radians(r.number("heading_tolerance_deg", 5.0, positive=True))
            found = Seam(seam).at(0.0)[2]
            diff = math.remainder(found - declared, 2.0 * math.pi)
            if abs(diff) > tol:
                raise r.err("phi0_deg" if "phi0_deg" in r.table else "phi0",
                            f"declared start heading {math.degrees(declared):.2f} deg, but the points start at "
                            f"{math.degrees(found):.2f} deg (more than {math.degrees(tol):g} deg off: are the points "
                            f"in welding order?)")
            fit["start_heading_deviation_deg"] = math.degrees(diff)
        budget["segments"] += len(seam.segments)
        if budget["segments"] > MAX_SEAM_PIECES:
            raise r.err("csv", f"more than MAX_SEAM_PIECES = {MAX_SEAM_PIECES} segments in one seam "
                               f"(all its pieces and files together)")
        return seam, fit
    segs = r.table.get("segments")
    budget["segments"] += len(segs) if isinstance(segs, list) else 0
    if budget["segments"] > MAX_SEAM_PIECES:
        raise r.err("segments", f"more than MAX_SEAM_PIECES = {MAX_SEAM_PIECES} segments in one seam "
                                f"(all its pieces and files together)")
    try:
        return Seam(r.table), None
    except SeamError as exc:
        raise ScenarioError(f"{r.label}: {exc}") from None


def measured_seam(csv_path: str | Path, smoothing: float | None = None, spacing: float = DEFAULT_SPACING,
                  reader: Reader | None = None, columns: tuple[str, str] = ("x", "y"),
                  unit: str = "m", tolerance: float = DEFAULT_TOLERANCE, corners: bool = True,
                  corner_deg: float = CORNER_DEG, corner_window: float = CORNER_WINDOW) -> tuple[Seam, dict]:
    """A seam from measured points (CSV with named x and y columns, in m or mm), docs/model.md §7.3.

    The points are split at corners (:func:`~weldcosim.scenario.fit.find_corners`), each piece
    is fitted within ``tolerance`` of every point and turned into a chain of clothoids
    (:func:`fit_measured_points`), and the pieces are joined by corner segments.

    Parameters
    ----------
    csv_path : str or Path
        CSV file with a header line naming its columns and one point per line.
    smoothing : float, optional
        Mean squared distance per point allowed [m^2] (default: the points' own noise).
    spacing : float
        The clothoids' length [m] (halved where the tolerance needs it).
    reader : Reader, optional
        The scenario table the CSV comes from, for messages.
    columns : (str, str)
        Names of the x and y columns in the header (case-insensitive); other columns are ignored.
    unit : str
        Unit of the coordinates: ``"m"`` or ``"mm"`` (:data:`UNITS`).
    tolerance : float
        Largest distance from a point to the seam [m] (at most :data:`MAX_FIT_DEVIATION`).
    corners : bool
        Detect corners and keep them sharp (False: a kink is refused, as before corners).
    corner_deg, corner_window : float
        The smallest corner [deg] and the one-sided fit length [m] of the detection.

    Returns
    -------
    (seam, fit) : tuple of (Seam, dict)
        fit: see :func:`fit_measured_points`.

    Raises
    ------
    ScenarioError
        When the file cannot be read, is malformed, has fewer than 6 points, a gap, a repeated
        point or a kink of more than :data:`MAX_KINK_DEG` that is not a corner (points that
        reverse), points whose nearest places on the curve do not progress monotonically (points
        that revisit), or when the fitted seam is farther than :data:`MAX_FIT_DEVIATION` from a
        point at its own arc length or from the last point at its end.
    """
    where = f"{csv_path}"
    pts, lines = _read_points(csv_path, reader, columns, unit)
    spec, fit = fit_measured_points(pts, tolerance, spacing, smoothing, corners, corner_deg, corner_window,
                                    lines=lines, where=where, reader=reader)
    try:
        seam = Seam(spec)
    except SeamError as exc:
        if fit["corners"]:
            where_c = ", ".join(f"line {c['line']} ({c['angle_deg']:+.1f} deg)" for c in fit["corners"])
            msg = (f"corners found at {where_c}, but the seam they make is refused ({exc}): set "
                   f"corners = false to round them, or raise corner_deg")
        else:
            msg = f"the fitted curve is not a valid seam ({exc}): check the points for a kink"
        raise (reader.err("csv", msg) if reader else ScenarioError(f"{where}: {msg}")) from None
    return seam, fit


def _read_points(csv_path: str | Path, reader: Reader | None, columns: tuple[str, str],
                 unit: str) -> tuple[np.ndarray, list[int]]:
    """The points [m] of a measured CSV and the file line of each (checked: header, numbers, units, count)."""
    where = f"{csv_path}"
    try:
        size = Path(csv_path).stat().st_size
        if size > MAX_MEASURED_POINTS * MEASURED_LINE_BYTES:
            raise ScenarioError(f"{where}: {size / 2**20:.1f} MiB: expected at most MAX_MEASURED_POINTS = "
                                f"{MAX_MEASURED_POINTS} points of at most {MEASURED_LINE_BYTES} bytes a line")
        with open(csv_path, newline="", encoding="utf-8-sig") as fh:
            rows = [(i, row) for i, row in enumerate(csv.reader(fh), start=1) if any(c.strip() for c in row)]
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise ScenarioError(f"{where}: cannot read: {exc}") from None
    if len(rows) - 1 > MAX_MEASURED_POINTS:
        raise ScenarioError(f"{where}: {len(rows) - 1} points: expected at most MAX_MEASURED_POINTS = "
                            f"{MAX_MEASURED_POINTS} (thin the points: the seam is smoothed anyway)")
    header = [c.strip().lower() for c in rows[0][1]] if rows else []
    want = [c.strip().lower() for c in columns]
    if not all(c in header for c in want):
        raise ScenarioError(f"{where}: expected a header line naming the columns {', '.join(columns)} ({unit}), "
                            f"found {rows[0][1] if rows else 'nothing'}")
    ix, iy = header.index(want[0]), header.index(want[1])
    scale = UNITS[unit]
    rows_xy: list[tuple[float, float]] = []
    lines = [i for i, _ in rows[1:]]
    for i, row in rows[1:]:
        try:
            x, y = float(row[ix]) * scale, float(row[iy]) * scale
        except (ValueError, IndexError):
            raise ScenarioError(f"{where}: line {i}: expected numbers in columns {', '.join(columns)}, "
                                f"found {row!r}") from None
        if not (math.isfinite(x) and math.isfinite(y)):
            raise ScenarioError(f"{where}: line {i}: non-finite value {row!r}")
        rows_xy.append((x, y))
    pts = np.array(rows_xy, dtype=float).reshape(-1, 2)
    if len(pts) and np.abs(pts).max() > 50.0:
        raise ScenarioError(f"{where}: coordinates up to {np.abs(pts).max():g} m: expected metres "
                            f"(is the file in mm? declare unit = \"mm\")")
    if unit == "mm" and len(pts) and np.ptp(pts, axis=0).max() < MIN_SEAM_LENGTH:
        msg = (f"unit = \"mm\", but the points span only {1e3 * np.ptp(pts, axis=0).max():.3g} mm "
               f"({where}): expected a seam of at least {1e3 * MIN_SEAM_LENGTH:g} mm (is the file in metres? "
               f"declare unit = \"m\")")
        raise reader.err("unit", msg) if reader is not None else ScenarioError(msg)
    return pts, lines


def fit_measured_points(points: np.ndarray, tolerance: float = DEFAULT_TOLERANCE, spacing: float = DEFAULT_SPACING,
                        smoothing: float | None = None, corners: bool = True, corner_deg: float = CORNER_DEG,
                        corner_window: float = CORNER_WINDOW, lines: list[int] | None = None,
                        where: str = "points", reader: Reader | None = None) -> tuple[dict, dict]:
    """The seam description of measured points, and how well it fits them (docs/model.md §7.3).

    Each piece between corners is fitted within ``tolerance`` of every point
    (:func:`~weldcosim.scenario.fit.fit_piece`) and checked as a seam of its own, so this
    works whether or not the seam model knows the corner segment the pieces are joined by.

    Parameters
    ----------
    points : array_like
        Shape (n, 2) [m], in welding order.
    tolerance, spacing, smoothing, corners, corner_deg, corner_window
        As for :func:`measured_seam`.
    lines : list of int, optional
        The file line of each point (messages; default: 1-based point numbers + 1).
    where : str
        The file, for messages.
    reader : Reader, optional
        The scenario table, for messages.

    Returns
    -------
    (spec, fit) : tuple of dict
        spec: ``x0, y0, phi0, segments`` (clothoids; ``{"type": "corner", "angle"}`` between
        pieces). fit: ``points``, ``max_deviation_m`` and ``rms_deviation_m`` (each point
        against the seam at its own arc length), ``end_gap_m``, ``tolerance_m``,
        ``tolerance_met``, ``noise_m`` (the points' scatter), ``spacing_m`` (the finest used),
        ``pieces`` (per piece: points, max deviation, spacing), ``corners`` (``line``,
        ``angle_deg``, ``x_m``, ``y_m``), ``start_heading_deg``, ``points_xy``.

    Raises
    ------
    ScenarioError
        See :func:`measured_seam`.
    """
    def err(key: str, msg: str) -> ScenarioError:
        return reader.err(key, msg) if reader is not None else ScenarioError(f"{where}: {key}: {msg}"
                                                                            if key != "csv" else f"{where}: {msg}")
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    lines = list(lines) if lines is not None else [i + 2 for i in range(len(pts))]
    if not 0.0 < tolerance <= MAX_FIT_DEVIATION:
        raise err("tolerance", f"expected a distance in (0, {MAX_FIT_DEVIATION:g}] m (MAX_FIT_DEVIATION), "
                               f"found {tolerance!r}")
    if len(pts) < 6:
        raise ScenarioError(f"{where}: expected at least 6 points, found {len(pts)}")
    d = np.hypot(*np.diff(pts, axis=0).T)
    if np.any(d == 0):
        raise ScenarioError(f"{where}: line {lines[int(np.argmin(d)) + 1]}: repeated point")
    gap = int(np.argmax(d))
    if d[gap] > 5.0 * np.median(d):
        raise ScenarioError(f"{where}: the points are not continuous: a gap of {1e3 * d[gap]:.1f} mm between "
                            f"lines {lines[gap]} and {lines[gap + 1]} (median spacing {1e3 * np.median(d):.1f} mm)")
    n_est = int(round(float(d.sum()) / spacing))
    if n_est > MAX_SEAM_PIECES:
        raise err("spacing", f"{d.sum():.3g} m at a spacing of {spacing:g} m gives {n_est} segments: expected at "
                             f"most MAX_SEAM_PIECES = {MAX_SEAM_PIECES} (a larger spacing)")
    found = find_corners(pts, corner_deg, corner_window) if corners else []
    kept = [c for c in found if abs(c["angle"]) <= math.radians(MAX_CORNER_DEG)]
    at_corner = {c["index"] + j for c in kept for j in (-1, 0, 1)}
    seg = np.diff(pts, axis=0)
    heading = np.arctan2(seg[:, 1], seg[:, 0])
    turn = np.degrees(np.abs((np.diff(heading) + np.pi) % (2 * np.pi) - np.pi))
    turn[[k - 1 for k in at_corner if 1 <= k <= len(turn)]] = 0.0      # turn[k] is at point k + 1
    if len(turn) and turn.max() > MAX_KINK_DEG:
        k = int(np.argmax(turn))
        raise ScenarioError(f"{where}: line {lines[k + 1]}: the points turn by {turn[k]:.0f} deg there "
                            f"(more than {MAX_KINK_DEG:g} deg between neighbours): a kink, or points that "
                            f"double back; expected points in welding order along a smooth seam"
                            + ("" if corners else " (corners = false: corners are not detected)"))
    # pieces between corners: each ends at the corner's vertex (pinned); the corner point is in the
    # piece of its branch (left to the distance check when the vertex is the point itself)
    bounds = [0] + [c["index"] for c in kept] + [len(pts) - 1]
    pieces = []
    for j in range(len(bounds) - 1):
        a, b = bounds[j], bounds[j + 1]
        last = j == len(bounds) - 2
        idx = np.arange(a + (1 if j > 0 and kept[j - 1]["branch"] != 1 else 0),
                        b + (1 if last or kept[j]["branch"] == -1 else 0))
        p, wts = pts[idx], np.ones(len(idx))
        if j > 0:
            p, wts = np.vstack([kept[j - 1]["vertex"], p]), np.concatenate([[1e6], wts])
        if not last:
            p, wts = np.vstack([p, kept[j]["vertex"]]), np.concatenate([wts, [1e6]])
        if len(idx) < 3:
            raise ScenarioError(f"{where}: lines {lines[a]} and {lines[b]}: corners with {len(idx)} points "
                                f"between them: expected at least 3 (or corners = false)")
        pieces.append((idx, p, wts))
    rms = math.sqrt(smoothing) if smoothing else None
    # one scatter for all pieces: a piece of few points has too few for its own estimate
    sigma = noise_level(*(p[wts <= 1.0] for _, p, wts in pieces)) if len(pieces) > 1 else None
    specs, dist, seams, max_spacing_used = [], np.zeros(len(pts)), [], spacing
    fits = []
    for j, (idx, p, wts) in enumerate(pieces):
        def own(spec, curve, s_of_u, p=p):
            seam = Seam(spec)
            s_pt = np.interp(curve.u, s_of_u[0], s_of_u[1])
            at = np.array([seam.at(min(si, seam.length))[:2] for si in s_pt])
            return np.hypot(*(p - at).T)
        try:
            r = fit_piece(p, tolerance, spacing, rms, wts, check=own, noise=sigma)
        except SeamError as exc:
            msg = (f"the fitted curve is too tight ({exc}): raise 'tolerance' or 'smoothing' (noisy points), "
                   f"or check the points for a kink")
            raise err("smoothing" if smoothing else "tolerance", msg) from None
        seam = Seam(r["spec"])
        inner = wts <= 1.0
        dist[idx] = r["distance"][inner]
        specs.append(r["spec"])
        seams.append(seam)
        max_spacing_used = min(max_spacing_used, r["spacing_m"])
        fits.append({"points": int(len(idx)), "max_deviation_m": float(r["distance"][inner].max()),
                     "spacing_m": r["spacing_m"], "noise_m": r["noise_m"], "tolerance_met": r["tolerance_met"]})
        _check_progress(p[inner], seam, r["spacing_m"], [lines[i] for i in idx], err)
    for j, c in enumerate(kept):      # a corner point in neither piece: to the nearer, near the vertex
        if c["branch"]:
            continue
        a, b = seams[j], seams[j + 1]
        reach = min(0.01, a.length, b.length)
        near = np.array([a.at(a.length - x)[:2] for x in np.linspace(0.0, reach, 401)]
                        + [b.at(x)[:2] for x in np.linspace(0.0, reach, 401)])
        dist[c["index"]] = float(np.hypot(*(near - pts[c["index"]]).T).min())
    out = dict(specs[0])
    segments, turns = list(specs[0]["segments"]), []
    for j in range(1, len(specs)):
        # the turn between the fitted pieces (the detection's own estimate is noisier)
        turns.append(math.remainder(specs[j]["phi0"] - seams[j - 1].end[2], 2.0 * math.pi))
        segments += [corner_segment(turns[-1]), *specs[j]["segments"]]
    out["segments"] = segments
    i_worst = int(np.argmax(dist))
    end_gap = float(math.hypot(seams[-1].end[0] - pts[-1, 0], seams[-1].end[1] - pts[-1, 1]))
    fit: dict[str, Any]             # numbers, flags, lists and a note
    fit = {"points": int(len(pts)), "max_deviation_m": float(dist.max()),
           "rms_deviation_m": float(np.sqrt(np.mean(dist ** 2))), "end_gap_m": end_gap,
           "tolerance_m": float(tolerance), "tolerance_met": bool(dist.max() <= tolerance),
           "noise_m": float(max(f["noise_m"] for f in fits)), "spacing_m": float(max_spacing_used),
           "start_heading_deg": math.degrees(specs[0]["phi0"]),
           "corners": [{"line": lines[c["index"]], "angle_deg": math.degrees(a), "x_m": c["vertex"][0],
                        "y_m": c["vertex"][1]} for c, a in zip(kept, turns)]}
    if len(fits) > 1:
        fit["pieces"] = fits
    if fit["max_deviation_m"] > MAX_FIT_DEVIATION:
        raise err("csv", f"line {lines[i_worst]}: the fitted seam passes {1e3 * fit['max_deviation_m']:.2f} mm "
                         f"from this point at its own arc length (more than {1e3 * MAX_FIT_DEVIATION:g} mm): "
                         f"check the points, or lower 'smoothing'")
    if end_gap > MAX_FIT_DEVIATION:
        raise err("csv", f"the fitted seam ends {1e3 * end_gap:.2f} mm from the last point (line {lines[-1]}; more "
                         f"than {1e3 * MAX_FIT_DEVIATION:g} mm): check the points")
    if not fit["tolerance_met"]:
        fit["note"] = (f"the points scatter {1e3 * fit['noise_m']:.3f} mm (RMS) at a spacing of "
                       f"{1e3 * float(np.median(d)):.2f} mm: following each within {1e3 * tolerance:g} mm would "
                       f"put the noise into the heading, so the seam is smoothed to the noise; the farthest "
                       f"point (line {lines[i_worst]}) is {1e3 * fit['max_deviation_m']:.3f} mm away")
    fit["points_xy"] = pts.tolist()     # for the figures and the verdict
    return out, fit


def _check_progress(pts: np.ndarray, seam: Seam, spacing: float, lines: list[int], err) -> None:
    """Refuse points whose nearest places on the fitted seam do not move forward (points that revisit)."""
    from scipy.spatial import cKDTree  # 0.3 s CPU (benchmarks/bench_imports.py): for a measured seam only

    # samples every spacing / k, k up to 20 but no finer than PROGRESS_SAMPLE_M: the check's
    # resolution, not the segment count, sets the work (a fine spacing asked for millions)
    k = int(min(20, max(1, round(spacing / PROGRESS_SAMPLE_M))))
    n = max(2, int(round(seam.length / spacing)))
    s_samples = np.linspace(0, seam.length, k * n + 1)
    samples = np.array([seam.at(s)[:2] for s in s_samples])
    # the nearest sample of each point by a k-d tree: memory and time in points + samples, not
    # their product (a 10 m seam at 1 mm asked for 15 GiB)
    near = s_samples[cKDTree(samples).query(pts)[1]]
    back = np.diff(near)
    if len(back) and back.min() < -MAX_FIT_DEVIATION:
        k = int(np.argmin(back))
        raise err("csv", f"line {lines[k + 1]}: the point lies {1e3 * -back[k]:.1f} mm of arc length behind the "
                         f"one before it on the fitted seam: the points revisit or reverse; expected points in "
                         f"welding order")


def polyline_spec(points: list, where: str) -> dict:
    """The seam description of a polyline: lines between the vertices, a corner at each inner vertex.

    Parameters
    ----------
    points : list of (x, y)
        The vertices in welding order [m].
    where : str
        What the points are, for messages (``"seam.points"``, a file).

    Returns
    -------
    dict
        ``{"x0", "y0", "phi0", "segments"}``; collinear vertices join their lines.

    Raises
    ------
    ScenarioError
        Fewer than 2 points, a repeated vertex, or one where the polyline doubles back (180 deg).
    """
    if len(points) < 2:
        raise ScenarioError(f"{where}: expected at least 2 vertices [x, y], found {len(points)}")
    segments: list[dict[str, Any]] = []
    heading: float | None = None
    for i in range(1, len(points)):
        dx, dy = points[i][0] - points[i - 1][0], points[i][1] - points[i - 1][1]
        length = math.hypot(dx, dy)
        if length == 0.0:
            raise ScenarioError(f"{where}[{i}]: repeated vertex {list(points[i])}: expected a line of positive "
                                f"length between consecutive vertices")
        phi = math.atan2(dy, dx)
        if heading is not None:
            turn = math.remainder(phi - heading, 2.0 * math.pi)
            if abs(turn) >= math.pi - 1e-9:
                raise ScenarioError(f"{where}[{i - 1}]: the polyline doubles back at vertex {list(points[i - 1])} "
                                    f"(a 180 deg turn): expected a corner of less than 180 deg")
            if abs(turn) > 1e-9:        # a straight-on vertex is no corner
                segments.append({"type": "corner", "angle": turn})
            else:
                segments[-1]["length"] += length
                heading = phi
                continue
        segments.append({"type": "line", "length": length})
        heading = phi
    x0, y0 = points[0]
    first = math.atan2(points[1][1] - y0, points[1][0] - x0)
    return {"x0": float(x0), "y0": float(y0), "phi0": first, "segments": segments}


def read_polyline_csv(csv_path: str | Path, columns: tuple[str, str] = ("x", "y"), unit: str = "m") -> list:
    """The vertices of a polyline CSV: a header naming the columns, one vertex a line.

    Parameters
    ----------
    csv_path : str or Path
        The file.
    columns : (str, str)
        Names of the x and y columns (case-insensitive); other columns are ignored.
    unit : str
        ``"m"`` or ``"mm"`` (:data:`UNITS`).

    Returns
    -------
    list of (x, y)
        [m].

    Raises
    ------
    ScenarioError
        Naming the file and line.
    """
    pts, _ = _read_points(csv_path, None, columns, unit)      # the measured CSV's rules: one reader
    return [(float(x), float(y)) for x, y in pts]


def _polyline(r: Reader, budget: dict) -> Seam:
    """``[seam] points = [[x, y], ...]`` or ``polyline = "file.csv"``: a polyline seam."""
    key = "points" if "points" in r.table else "polyline"
    r.check_keys([key, "unit"] + (["columns"] if key == "polyline" else []))
    unit = r.string("unit", "m", choices=list(UNITS))
    if key == "points":
        raw = r.table["points"]
        if not isinstance(raw, list) or not all(
                isinstance(p, list) and len(p) == 2 and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                                            and math.isfinite(v) for v in p) for p in raw):
            raise r.err("points", f"expected a list of vertices [x, y] ({unit}), found {raw!r}")
        if len(raw) > MAX_MEASURED_POINTS:
            raise r.err("points", f"{len(raw)} vertices: expected at most MAX_MEASURED_POINTS = {MAX_MEASURED_POINTS}")
        pts, where = [(p[0] * UNITS[unit], p[1] * UNITS[unit]) for p in raw], f"{r.label}: {r.prefix}.points"
    else:
        cols = r.table.get("columns", ["x", "y"])
        if not (isinstance(cols, list) and len(cols) == 2 and all(isinstance(c, str) and c.strip() for c in cols)):
            raise r.err("columns", f"expected the names of the x and y columns, e.g. [\"x\", \"y\"], found {cols!r}")
        path = r.file("polyline")
        pts, where = read_polyline_csv(path, tuple(cols), unit), f"{path}: vertex"
    spec = polyline_spec(pts, where)
    budget["segments"] += len(spec["segments"])
    if budget["segments"] > MAX_SEAM_PIECES:
        raise r.err(key, f"more than MAX_SEAM_PIECES = {MAX_SEAM_PIECES} segments in one seam "
                         f"(all its pieces and files together)")
    try:
        return Seam(spec)
    except SeamError as exc:
        raise r.err(key, str(exc)) from None


def placed(seam: Seam, translate: tuple[float, float] = (0.0, 0.0), rotate: float = 0.0) -> Seam:
    """The seam rotated by ``rotate`` about the world origin, then translated.

    Parameters
    ----------
    seam : Seam
        The seam.
    translate : (float, float)
        Translation [m].
    rotate : float
        Rotation about the origin [rad], counter-clockwise.

    Returns
    -------
    Seam
        The same segments from the moved start pose.
    """
    x, y, phi, _ = seam.at(0.0)
    c, s = math.cos(rotate), math.sin(rotate)
    return Seam({"x0": c * x - s * y + translate[0], "y0": s * x + c * y + translate[1], "phi0": phi + rotate,
                 "segments": list(seam.spec["segments"])})


_PIECE_KEYS = ["segments", "x0", "y0", "phi0", "phi0_deg", "file", "csv", "smoothing", "spacing", "columns",
               "unit", "heading_tolerance_deg", "tolerance", "corners", "corner_deg", "corner_window",
               "translate", "rotate", "rotate_deg", "join", "points", "polyline"]


def _pieces(r: Reader, depth: int, budget: dict) -> tuple[Seam, dict | None]:
    """A seam assembled from ``pieces``: inline segments, seam files and measured CSVs."""
    r.check_keys(["pieces"])
    pieces = r.table["pieces"]
    if not isinstance(pieces, list) or not pieces:
        raise r.err("pieces", f"expected a non-empty list of tables, found {pieces!r}")
    segments: list[Any] = []
    fits: list[dict] = []
    points: list[Any] = []
    start: tuple[float, float, float] | None = None      # the first piece's start pose
    end: tuple[float, float, float] | None = None        # the end so far
    for i, table in enumerate(pieces):
        if not isinstance(table, dict):
            raise r.err(f"pieces[{i}]", f"expected a table (segments, file or csv), found {table!r}")
        p = Reader(r.path, table, f"{r.prefix}.pieces[{i}]", r.label)
        p.check_keys(_PIECE_KEYS)
        join = p.string("join", "start" if i == 0 else "tangent",
                        choices=["start"] if i == 0 else ["tangent", "check"])
        own = {k: v for k, v in table.items() if k not in ("translate", "rotate", "rotate_deg", "join")}
        if join == "tangent":
            for k in ("x0", "y0", "phi0", "phi0_deg", "translate", "rotate", "rotate_deg"):
                if k in table and not ("csv" in table and k in ("phi0", "phi0_deg")):
                    raise p.err(k, "a piece joined tangentially starts where the previous one ends: give no "
                                   "start pose or placement (or join = \"check\")")
            if "segments" in own:      # only its segments are used: any start pose parses them
                own = {"x0": 0.0, "y0": 0.0, "phi0": 0.0, **own}
        elif "segments" in own:
            for k in ("x0", "y0"):
                if k not in own:
                    raise p.err(k, "missing: an inline piece placed on its own needs x0, y0 and phi0 (or phi0_deg)")
            if "phi0" not in own and "phi0_deg" not in own:
                raise p.err("phi0", "missing: an inline piece placed on its own needs x0, y0 and phi0 (or phi0_deg)")
        seam, fit = read_seam(Reader(p.path, own, p.prefix, p.label), depth + 1, budget)
        own_start = seam.at(0.0)[:3]
        if join != "tangent":
            t = table.get("translate", [0.0, 0.0])
            if not (isinstance(t, list) and len(t) == 2 and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                                                and math.isfinite(v) for v in t)):
                raise p.err("translate", f"expected [dx, dy] in m, found {t!r}")
            seam = placed(seam, (float(t[0]), float(t[1])), p.angle("rotate", 0.0))
        if join == "start":
            x_s, y_s, phi_s, _ = seam.at(0.0)
            start = (x_s, y_s, phi_s)
        elif join == "check":
            x0, y0, phi0, _ = seam.at(0.0)
            assert end is not None            # a "check" piece is never the first
            xe, ye, phie = end
            gap, turn = math.hypot(x0 - xe, y0 - ye), abs(math.remainder(phi0 - phie, 2.0 * math.pi))
            if gap > JOIN_TOLERANCE[0] or turn > JOIN_TOLERANCE[1]:
                raise p.err("join", f"the piece starts {1e3 * gap:.2f} mm and {math.degrees(turn):.2f} deg from the "
                                    f"end of the previous one ({xe:.4f}, {ye:.4f}) m, {math.degrees(phie):.2f} deg; "
                                    f"expected at most {1e3 * JOIN_TOLERANCE[0]:g} mm and "
                                    f"{math.degrees(JOIN_TOLERANCE[1]):g} deg (or join = \"tangent\")")
        if fit:
            # the measured points where the piece is welded: moved as its segments are (for the verdict)
            pts = fit.pop("points_xy", None)
            if pts is not None:
                to = start if join == "start" else end
                assert to is not None         # this piece's start, or the previous piece's end
                points += _moved(pts, own_start, to)
            fit.pop("pieces", None)
            fits.append({"piece": i, **fit})
        segments += list(seam.spec["segments"])
        # the end so far, from the previous end: the same floats as the whole seam's, without
        # rebuilding it for every piece (quadratic in the pieces)
        here = end if end is not None else start
        assert here is not None               # the first piece set start
        x, y, phi = here
        end = Seam({"x0": x, "y0": y, "phi0": phi, "segments": list(seam.spec["segments"])}).end
    assert start is not None
    prev = Seam({"x0": start[0], "y0": start[1], "phi0": start[2], "segments": segments})
    fit = None
    if fits:
        fit = {"pieces": fits, "max_deviation_m": max(f["max_deviation_m"] for f in fits)}
        if points:
            fit["points_xy"] = points
    return prev, fit


def _moved(points: list, frm: tuple, to: tuple) -> list:
    """Points moved rigidly so that pose ``frm`` (x, y, phi) lands on pose ``to``."""
    a = to[2] - frm[2]
    c, s = math.cos(a), math.sin(a)
    return [[to[0] + c * (x - frm[0]) - s * (y - frm[1]), to[1] + s * (x - frm[0]) + c * (y - frm[1])]
            for x, y in points]
