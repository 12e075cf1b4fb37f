"""The seam description of a scenario: segments, a seam file, or measured points."""
from __future__ import annotations

import csv
import math
from pathlib import Path

from ..laws.seam import Seam, SeamError
from ..limits import MAX_MEASURED_POINTS, MAX_SEAM_FILE_READS, MAX_SEAM_PIECES
from .errors import Reader, ScenarioError, parse_toml

__all__ = ["read_seam", "measured_seam", "placed", "polyline_spec", "read_polyline_csv", "MAX_FIT_DEVIATION", "MAX_KINK_DEG", "UNITS", "JOIN_TOLERANCE"]

UNITS = {"m": 1.0, "mm": 1e-3}
"""Length units a measured CSV may be in -> metres per unit."""
MIN_SEAM_LENGTH = 0.005            # m: shorter is a units typo (mm read as m), not a weld
"""The shortest seam a scenario may have [m]."""
MAX_SEAM_LENGTH = 20.0             # m: longer is a units typo (mm given as m) for this platform
"""The longest seam a scenario may have [m]."""
JOIN_TOLERANCE = (0.0005, math.radians(1.0))
"""Largest gap [m] and heading step [rad] between pieces joined with ``join = "check"``."""

MAX_FIT_DEVIATION = 0.002       # m: a measured point farther from the fitted seam rejects it
"""A measured point farther than this from the fitted seam, at its own arc length, rejects the fit [m]."""
PROGRESS_SAMPLE_M = MAX_FIT_DEVIATION / 8
"""Sample spacing of the fitted seam for the points' monotone-progress check [m] (0.25 mm; at
the default spacing of 5 mm, 20 samples a segment)."""
MEASURED_LINE_BYTES = 200
"""Longest line of a measured-points CSV, on average [bytes] (with MAX_MEASURED_POINTS, the file size read)."""
MAX_KINK_DEG = 60.0
"""A turn of more than this between consecutive point-to-point directions rejects the points [deg]."""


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
        r.check_keys(["csv", "smoothing", "spacing", "columns", "unit", "phi0", "phi0_deg", "heading_tolerance_deg"])
        cols = r.table.get("columns", ["x", "y"])
        if not (isinstance(cols, list) and len(cols) == 2 and all(isinstance(c, str) and c.strip() for c in cols)):
            raise r.err("columns", f"expected the names of the x and y columns, e.g. [\"x\", \"y\"], found {cols!r}")
        unit = r.string("unit", "m", choices=list(UNITS))
        seam, fit = measured_seam(r.file("csv"), r.number("smoothing", 1e-7, nonneg=True),
                                  r.number("spacing", 0.005, positive=True), r, columns=tuple(cols), unit=unit)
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


def measured_seam(csv_path: str | Path, smoothing: float = 1e-7, spacing: float = 0.005,
                  reader: Reader | None = None, columns: tuple[str, str] = ("x", "y"),
                  unit: str = "m") -> tuple[Seam, dict]:
    """A seam from measured points (CSV with named x and y columns, in m or mm).

    A smoothing parametric spline (scipy) is fitted through the points, and
    its curvature, sampled every ``spacing`` m of arc length, becomes a chain
    of clothoids: curvature piecewise linear and continuous, heading
    continuous.

    Parameters
    ----------
    csv_path : str or Path
        CSV file with a header line naming its columns and one point per line.
    smoothing : float
        The spline's mean squared residual per point [m^2].
    spacing : float
        Arc length between curvature samples, i.e. the clothoids' length [m].
    reader : Reader, optional
        The scenario table the CSV comes from, for messages.
    columns : (str, str)
        Names of the x and y columns in the header (case-insensitive); other columns are ignored.
    unit : str
        Unit of the coordinates: ``"m"`` or ``"mm"`` (:data:`UNITS`).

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
    pts, lines = [], [i for i, _ in rows[1:]]
    for i, row in rows[1:]:
        try:
            x, y = float(row[ix]) * scale, float(row[iy]) * scale
        except (ValueError, IndexError):
            raise ScenarioError(f"{where}: line {i}: expected numbers in columns {', '.join(columns)}, "
                                f"found {row!r}") from None
        if not (math.isfinite(x) and math.isfinite(y)):
            raise ScenarioError(f"{where}: line {i}: non-finite value {row!r}")
        pts.append((x, y))
    pts = np.array(pts)
    if len(pts) and np.abs(pts).max() > 50.0:
        raise ScenarioError(f"{where}: coordinates up to {np.abs(pts).max():g} m: expected metres "
                            f"(is the file in mm? declare unit = \"mm\")")
    if unit == "mm" and len(pts) and np.ptp(pts, axis=0).max() < MIN_SEAM_LENGTH:
        msg = (f"unit = \"mm\", but the points span only {1e3 * np.ptp(pts, axis=0).max():.3g} mm "
               f"({where}): expected a seam of at least {1e3 * MIN_SEAM_LENGTH:g} mm (is the file in metres? "
               f"declare unit = \"m\")")
        raise reader.err("unit", msg) if reader is not None else ScenarioError(msg)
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
    if n > MAX_SEAM_PIECES:
        msg = (f"{s_of_u[-1]:.3g} m at a spacing of {spacing:g} m gives {n} segments: expected at most "
               f"MAX_SEAM_PIECES = {MAX_SEAM_PIECES} (a larger spacing)")
        raise reader.err("spacing", msg) if reader else ScenarioError(f"{where}: spacing: {msg}")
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
    from scipy.spatial import cKDTree
    # samples every spacing / k, k up to 20 but no finer than PROGRESS_SAMPLE_M: the check's
    # resolution, not the segment count, sets the work (a fine spacing asked for millions)
    k = int(min(20, max(1, round(spacing / PROGRESS_SAMPLE_M))))
    s_samples = np.linspace(0, seam.length, k * n + 1)
    samples = np.array([seam.at(s)[:2] for s in s_samples])
    # the nearest sample of each point by a k-d tree: memory and time in points + samples, not
    # their product (a 10 m seam at 1 mm asked for 15 GiB)
    near = s_samples[cKDTree(samples).query(pts)[1]]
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
    segments, heading = [], None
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
    where = f"{csv_path}"
    try:
        size = Path(csv_path).stat().st_size
        if size > MAX_MEASURED_POINTS * MEASURED_LINE_BYTES:
            raise ScenarioError(f"{where}: {size / 2**20:.1f} MiB: expected at most MAX_MEASURED_POINTS = "
                                f"{MAX_MEASURED_POINTS} vertices of at most {MEASURED_LINE_BYTES} bytes a line")
        with open(csv_path, newline="", encoding="utf-8-sig") as fh:
            rows = [(i, row) for i, row in enumerate(csv.reader(fh), start=1) if any(c.strip() for c in row)]
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise ScenarioError(f"{where}: cannot read: {exc}") from None
    if len(rows) - 1 > MAX_MEASURED_POINTS:
        raise ScenarioError(f"{where}: {len(rows) - 1} vertices: expected at most MAX_MEASURED_POINTS = "
                            f"{MAX_MEASURED_POINTS}")
    header = [c.strip().lower() for c in rows[0][1]] if rows else []
    want = [c.strip().lower() for c in columns]
    if not all(c in header for c in want):
        raise ScenarioError(f"{where}: expected a header line naming the columns {', '.join(columns)} ({unit}), "
                            f"found {rows[0][1] if rows else 'nothing'}")
    ix, iy = header.index(want[0]), header.index(want[1])
    pts = []
    for i, row in rows[1:]:
        try:
            x, y = float(row[ix]) * UNITS[unit], float(row[iy]) * UNITS[unit]
        except (ValueError, IndexError):
            raise ScenarioError(f"{where}: line {i}: expected numbers in columns {', '.join(columns)}, "
                                f"found {row!r}") from None
        if not (math.isfinite(x) and math.isfinite(y)):
            raise ScenarioError(f"{where}: line {i}: non-finite value {row!r}")
        pts.append((x, y))
    return pts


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
               "unit", "heading_tolerance_deg", "translate", "rotate", "rotate_deg", "join", "points", "polyline"]


def _pieces(r: Reader, depth: int, budget: dict) -> tuple[Seam, dict | None]:
    """A seam assembled from ``pieces``: inline segments, seam files and measured CSVs."""
    r.check_keys(["pieces"])
    pieces = r.table["pieces"]
    if not isinstance(pieces, list) or not pieces:
        raise r.err("pieces", f"expected a non-empty list of tables, found {pieces!r}")
    segments, start, fits, end = [], None, [], None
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
        if fit:
            fits.append({"piece": i, **fit})
        if join != "tangent":
            t = table.get("translate", [0.0, 0.0])
            if not (isinstance(t, list) and len(t) == 2 and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                                                and math.isfinite(v) for v in t)):
                raise p.err("translate", f"expected [dx, dy] in m, found {t!r}")
            seam = placed(seam, (float(t[0]), float(t[1])), p.angle("rotate", 0.0))
        if join == "start":
            start = seam.at(0.0)[:3]
        elif join == "check":
            x0, y0, phi0, _ = seam.at(0.0)
            xe, ye, phie = end
            gap, turn = math.hypot(x0 - xe, y0 - ye), abs(math.remainder(phi0 - phie, 2.0 * math.pi))
            if gap > JOIN_TOLERANCE[0] or turn > JOIN_TOLERANCE[1]:
                raise p.err("join", f"the piece starts {1e3 * gap:.2f} mm and {math.degrees(turn):.2f} deg from the "
                                    f"end of the previous one ({xe:.4f}, {ye:.4f}) m, {math.degrees(phie):.2f} deg; "
                                    f"expected at most {1e3 * JOIN_TOLERANCE[0]:g} mm and "
                                    f"{math.degrees(JOIN_TOLERANCE[1]):g} deg (or join = \"tangent\")")
        segments += list(seam.spec["segments"])
        # the end so far, from the previous end: the same floats as the whole seam's, without
        # rebuilding it for every piece (quadratic in the pieces)
        x, y, phi = end if end is not None else start
        end = Seam({"x0": x, "y0": y, "phi0": phi, "segments": list(seam.spec["segments"])}).end
    prev = Seam({"x0": start[0], "y0": start[1], "phi0": start[2], "segments": segments})
    fit = None
    if fits:
        fit = {"pieces": fits, "max_deviation_m": max(f["max_deviation_m"] for f in fits)}
    return prev, fit
