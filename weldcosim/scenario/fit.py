"""Measured points -> a seam description within a tolerance of every point (docs/model.md §7.3).

Pure functions on arrays of points [m]; the CSV reading and the scenario's
messages are in :mod:`weldcosim.scenario.seams`.

1. :func:`find_corners`: kinks (a heading jump concentrated in a short distance) split the
   points into pieces that meet at a vertex.
2. :func:`fit_curve`: each piece is fitted with a penalized cubic B-spline (third-difference
   penalty, so arcs and lines are unbiased and the ends are free), the points' parameters are
   corrected to their foot points, and the penalty is the largest that keeps every point
   within the target distance and the RMS distance within the estimated noise
   (:func:`noise_level`).
3. :func:`heading_chain`: the curve's heading as a function of arc length is fitted by a C¹
   quadratic spline with a knot every ``spacing``: its derivative, the curvature, is piecewise
   linear and continuous, i.e. a chain of clothoids, and because the heading (not the curvature)
   is fitted, position errors do not accumulate along the chain.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, Callable

import numpy as np

if TYPE_CHECKING:
    from scipy.interpolate import BSpline

# scipy (interpolate, sparse) is imported in the functions that fit: it took 3.4 s to import on
# the loaded 2-core VM, and only scenarios with a measured seam need it

__all__ = ["find_corners", "noise_level", "fit_curve", "fit_piece", "heading_chain", "corner_segment", "FittedCurve",
           "MAX_REFINE", "MIN_SPACING", "HEADING_NOISE_MAX", "CORNER_DEG", "CORNER_WINDOW", "CORNER_SHARPNESS", "MAX_CORNER_DEG"]

CORNER_DEG = 15.0
"""A heading jump of at least this [deg], concentrated (:data:`CORNER_SHARPNESS`), is a corner."""
CORNER_WINDOW = 0.005
"""Length of the one-sided line fits either side of a candidate corner [m] (at least 4 point spacings)."""
CORNER_SHARPNESS = 0.75
"""A corner turns at least this share of its jump over half the window (a smooth bend: about 0.5)."""
MAX_CORNER_DEG = 135.0
"""A sharper turn is points that double back, not a corner [deg]."""
_SPAN = 1e-9            # m: a piece shorter than this has no direction
_VERTEX_SPACINGS = 8.0  # the vertex is fitted to the points within this many spacings a side, at least
_CURVED_T = 3.0         # a side's curvature this many standard errors from zero is kept (find_corners)


def _wrap(a):
    return (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi


def _window_lines(pts: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Heading [rad] of the least-squares line through points lo[i] .. hi[i]-1, oriented forward."""
    pts = pts - pts.mean(axis=0)        # running sums of squares: small coordinates lose less
    c = np.vstack([np.zeros((1, 5)), np.cumsum(np.column_stack([pts[:, 0], pts[:, 1], pts[:, 0] ** 2,
                                                                pts[:, 1] ** 2, pts[:, 0] * pts[:, 1]]), axis=0)])
    m = np.maximum(hi - lo, 1).astype(float)
    sx, sy, sxx, syy, sxy = ((c[hi, j] - c[lo, j]) for j in range(5))
    mx, my = sx / m, sy / m
    cxx, cyy, cxy = sxx / m - mx * mx, syy / m - my * my, sxy / m - mx * my
    theta = 0.5 * np.arctan2(2.0 * cxy, cxx - cyy)
    chord = pts[np.maximum(hi - 1, lo)] - pts[lo]
    flip = chord[:, 0] * np.cos(theta) + chord[:, 1] * np.sin(theta) < 0.0
    return np.where(flip, theta + np.pi, theta)


def _line(pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(a point on, unit direction of) the least-squares line through pts, oriented first -> last."""
    mean = pts.mean(axis=0)
    _, _, vt = np.linalg.svd(pts - mean, full_matrices=False)
    d = vt[0] if np.dot(vt[0], pts[-1] - pts[0]) >= 0.0 else -vt[0]
    return mean, d


def _side_curve(pts: np.ndarray, sigma: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One side of a corner: (origin, direction, (a, b, c)) of y = a + b·x + c·x² in the frame of
    the side's least-squares line; c = 0 (a line) unless the curvature is significant (|c| above
    :data:`_CURVED_T` standard errors of the noise ``sigma``), as on an arc fitted over a long window."""
    o, e = _line(pts)
    n = np.array([-e[1], e[0]])
    x, y = (pts - o) @ e, (pts - o) @ n
    if len(pts) >= 4 and sigma > 0.0:
        X = np.column_stack([np.ones_like(x), x, x * x])
        cov = np.linalg.pinv(X.T @ X)
        coef = cov @ (X.T @ y)
        if abs(coef[2]) > _CURVED_T * sigma * math.sqrt(max(cov[2, 2], 0.0)):
            return o, e, coef
    return o, e, np.zeros(3)


def _vertex(sides: list, guess: np.ndarray) -> "tuple[np.ndarray, float, float] | None":
    """Where the two side curves meet (Newton from the lines' crossing), and their tangents'
    headings there [rad]; None when they are (nearly) parallel."""
    t = np.zeros(2)

    def at(k, x):
        o, e, (a, b, c) = sides[k]
        n = np.array([-e[1], e[0]])
        return o + x * e + (a + x * (b + c * x)) * n, e + (b + 2.0 * c * x) * n
    for k in range(2):
        t[k] = float((guess - sides[k][0]) @ sides[k][1])
    for _ in range(8):
        (p0, d0), (p1, d1) = at(0, t[0]), at(1, t[1])
        den = d0[0] * -d1[1] - d0[1] * -d1[0]
        if abs(den) < 1e-6 * math.hypot(*d0) * math.hypot(*d1):
            return None
        r = p1 - p0
        t += np.array([r[0] * -d1[1] - r[1] * -d1[0], d0[0] * r[1] - d0[1] * r[0]]) / den
    (p0, d0), (p1, d1) = at(0, t[0]), at(1, t[1])
    if not np.all(np.isfinite(p0)) or math.hypot(*(p1 - p0)) > 1e-9:
        return None
    return p0, float(math.atan2(d0[1], d0[0])), float(math.atan2(d1[1], d1[0]))


def _gauss_newton(fun: Callable, q: np.ndarray, iterations: int = 40) -> np.ndarray:
    """Least squares of the residuals ``fun(q)`` (a few parameters of order 1) by damped Gauss-Newton
    steps with a forward-difference Jacobian (scipy's least_squares: 14 ms a call here, 0.5 s to import)."""
    r = fun(q)
    cost, mu = float(r @ r), 1e-3
    for _ in range(iterations):
        J = np.column_stack([(fun(q + h) - r) / 1e-7 for h in 1e-7 * np.eye(len(q))])
        A, g = J.T @ J, J.T @ r
        while mu < 1e8:
            step = np.linalg.solve(A + mu * np.diag(np.diag(A) + 1e-12), -g)
            r_new = fun(q + step)
            if float(r_new @ r_new) < cost:
                break
            mu *= 4.0
        else:
            return q
        q, r, gain = q + step, r_new, cost - float(r_new @ r_new)
        cost, mu = float(r @ r), mu / 3.0
        if gain <= 1e-9 * max(cost, 1e-30) or float(np.abs(step).max()) < 1e-9:
            break
    return q


def _kink_fit(before: np.ndarray, point: np.ndarray, after: np.ndarray, sides: list,
              scale: float) -> "tuple[np.ndarray, float, int] | None":
    """The vertex and turn of the kinked curve nearest the points: two branches (a line, or a
    parabola where :func:`_side_curve` found curvature) that meet at one vertex, fitted together by
    least squares to the points either side and the corner point (on the branch that fits it better:
    the third value, -1 before the vertex, +1 after).
    Fitting both at once, the corner point included, halves the vertex's scatter of two separate
    extrapolations (sparse points: the nearest lie half a spacing or more from the vertex)."""
    met = _vertex(sides, point)
    if met is None:
        return None
    v0, th_in, th_out = met
    curved = [bool(sides[k][2][2] != 0.0) for k in range(2)]
    best = None
    for with_in in (True, False):
        b = np.vstack([before, point]) if with_in else before
        a = after if with_in else np.vstack([point, after])
        pb, pa = (b - v0) / scale, (a - v0) / scale

        def res(q, pb=pb, pa=pa):
            out = []        # each point from its branch; one past the vertex from the vertex itself
            for p, th, c, sign in ((pb, q[2], q[4], -1.0), (pa, q[3], q[5], 1.0)):
                e = np.array([math.cos(th), math.sin(th)])
                x, y = (p - q[:2]) @ e, (p - q[:2]) @ np.array([-e[1], e[0]])
                out.append(np.where(sign * x >= 0.0, y - c * x * x, np.hypot(x, y)))
            return np.concatenate(out)
        q0 = np.array([0.0, 0.0, th_in, th_out, sides[0][2][2] * scale, sides[1][2][2] * scale])
        lo = np.array([-np.inf] * 4 + [0.0 if not c else -np.inf for c in curved])
        hi = np.array([np.inf] * 4 + [0.0 if not c else np.inf for c in curved])
        keep = [k for k in range(6) if lo[k] < hi[k]]
        q = q0.copy()

        def sub(qk, q=q, keep=keep):
            q[keep] = qk
            return res(q)
        q[keep] = _gauss_newton(sub, q0[keep])
        cost = float(np.sum(res(q) ** 2))
        if best is None or cost < best[0]:
            best = (cost, q.copy(), -1 if with_in else 1)
    assert best is not None
    q = best[1]
    return v0 + scale * q[:2], float(_wrap(q[3] - q[2])), best[2]


def find_corners(points: np.ndarray, min_angle_deg: float = CORNER_DEG, window: float = CORNER_WINDOW,
                 sharpness: float = CORNER_SHARPNESS) -> list[dict]:
    """Kinks in measured points: heading jumps concentrated in a short distance.

    At every point the heading of the line fitted to the points within ``w`` before it is
    compared with that of the line within ``w`` after it (``w`` = ``window``, at least 4 median
    point spacings; the point itself is in neither, so a kink between two samples is seen whole
    even by the two points nearest it). On a smooth curve of curvature κ the jump is about κ·w
    and halves with a half window (at least 2 points a side: 0.6 of it at 4 spacings); at a kink
    of angle α it is α at both. A corner is a local maximum of the jump of at least
    ``min_angle_deg`` that keeps at least ``sharpness`` of it over the half window.

    Parameters
    ----------
    points : array_like
        Shape (n, 2) [m], in welding order.
    min_angle_deg : float
        The smallest corner [deg].
    window : float
        One-sided fit length [m].
    sharpness : float
        Share of the jump kept over half the window (0.5 .. 1).

    Returns
    -------
    list of dict
        In order along the points: ``index`` (the point nearest the vertex), ``angle`` (signed
        turn [rad], + = left, between the branches' tangents at the vertex), ``vertex`` ((x, y)
        [m]), ``branch`` (the corner point lies on the branch before the vertex: -1, after: +1;
        0: within a quarter spacing of the vertex, or no vertex fitted). The vertex is that of two branches (lines, or parabolas where the points'
        curvature is significant) meeting at one point, fitted together to the points within
        max(w, 8 spacings) either side and the corner point (:func:`_kink_fit`).
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    n = len(pts)
    if n < 5:
        return []
    d = np.hypot(*np.diff(pts, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(d)])
    d_med = float(np.median(d))
    w = max(window, 4.0 * d_med)
    idx = np.arange(n)

    def sides(width):
        return (np.searchsorted(s, s - width - 1e-12, side="left"),
                np.searchsorted(s, s + width + 1e-12, side="right"))

    def jump(width):
        lo_in, hi_out = sides(width)
        lo_in = np.minimum(lo_in, idx - 2)              # at least 2 points a side (sparse points)
        hi_out = np.maximum(hi_out, idx + 3)
        ok = (lo_in >= 0) & (hi_out <= n)
        lo_c, hi_c = np.clip(lo_in, 0, n), np.clip(hi_out, 0, n)
        h_in = _window_lines(pts, lo_c, idx)
        h_out = _window_lines(pts, np.minimum(idx + 1, n - 1), hi_c)
        return np.where(ok, _wrap(h_out - h_in), 0.0)

    full, half = jump(w), jump(0.5 * w)
    a = np.abs(full)
    lo_nb, hi_nb = sides(0.5 * w)
    lo_v, hi_v = sides(max(w, _VERTEX_SPACINGS * d_med))
    sigma = noise_level(pts)
    found: list[int] = []
    for i in np.flatnonzero(a >= math.radians(min_angle_deg)):
        nb = a[lo_nb[i]:hi_nb[i]]
        if a[i] < nb.max() or (a[i] == nb.max() and i != lo_nb[i] + int(np.argmax(nb))):
            continue                                    # not the (first) local maximum
        if abs(half[i]) < sharpness * a[i] or np.sign(half[i]) != np.sign(full[i]):
            continue                                    # a bend spread over the window: smooth
        if not found or i - found[-1] > 2:      # else the same corner from a neighbour (at a point: 3 see it whole)
            found.append(int(i))
    out: list[dict] = []
    for m, c0 in enumerate(found):
        j, angle, vertex, branch = c0, float(full[c0]), pts[c0], 0
        first = found[m - 1] + 1 if m else 0            # the sides stop short of the neighbouring corners
        stop = found[m + 1] if m + 1 < len(found) else n
        for k in range(2):      # the vertex without the corner point; again if another point is nearer
            before = pts[max(first, min(int(lo_v[j]), j - 2)):j]
            after = pts[j + 1:min(stop, max(int(hi_v[j]), j + 3))]
            if len(before) < 2 or len(after) < 2:
                break
            met = _kink_fit(before, pts[j], after, [_side_curve(before, sigma), _side_curve(after, sigma)], w)
            if met is None or not np.all(np.isfinite(met[0])) or math.hypot(*(met[0] - pts[j])) > 0.5 * w:
                break
            vertex, angle, branch = met
            lo = max(first, j - 1)
            near = lo + int(np.argmin(np.hypot(*(pts[lo:min(stop, j + 2)] - vertex).T)))
            if near == j or k == 1:
                break
            j = near
        if math.hypot(*(pts[j] - vertex)) < 0.25 * d_med:
            branch = 0          # at the vertex: in a piece it would set the piece's end heading
        out.append({"index": j, "angle": angle, "vertex": (float(vertex[0]), float(vertex[1])), "branch": branch})
    return out


def noise_level(points: np.ndarray, *more: np.ndarray) -> float:
    """The points' scatter across the curve [m] (robust standard deviation).

    Each point is compared with the cubic through its two neighbours either side (chord-length
    parameter), across the local direction; the median absolute difference is scaled to a
    standard deviation of one point (the neighbours' own scatter divided out). Further arrays
    (the other pieces of a seam split at corners) are pooled into the one median: a sparse piece
    has too few points for its own (measured: 0.04–0.11 mm for σ = 0.05 mm at 15 points).

    Parameters
    ----------
    points, *more : array_like
        Shape (n, 2) [m].

    Returns
    -------
    float
        0 with fewer than 5 points in every array.
    """
    rs, ws = [], []
    for p in (points, *more):
        pts = np.asarray(p, dtype=float).reshape(-1, 2)
        if len(pts) < 5:
            continue
        u = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])
        i = np.arange(2, len(pts) - 2)
        nb = [i - 2, i - 1, i + 1, i + 2]
        pred = np.zeros((len(i), 2))
        wsum = np.zeros(len(i))
        for j in nb:
            lj = np.ones(len(i))
            for m in nb:
                if m is not j:
                    lj *= (u[i] - u[m]) / (u[j] - u[m])
            pred += lj[:, None] * pts[j]
            wsum += lj ** 2
        tang = pts[i + 1] - pts[i - 1]
        tang /= np.maximum(np.hypot(*tang.T), _SPAN)[:, None]
        rs.append((pts[i, 1] - pred[:, 1]) * tang[:, 0] - (pts[i, 0] - pred[:, 0]) * tang[:, 1])
        ws.append(wsum)
    if not rs:
        return 0.0
    r, wsum = np.concatenate(rs), np.concatenate(ws)
    return float(1.4826 * np.median(np.abs(r)) / math.sqrt(1.0 + float(np.median(wsum))))


class FittedCurve:
    """A planar cubic B-spline curve C(u) = (x(u), y(u)) on [u0, u1] (:func:`fit_curve`).

    Parameters
    ----------
    x, y : BSpline
        The coordinates [m] against u.
    u : numpy.ndarray
        Each point's parameter [m].
    distance : numpy.ndarray
        Each point's distance to C(u) [m].
    lam : float
        The penalty weight (relative).

    Attributes
    ----------
    x, y : BSpline
        The coordinates [m] against the parameter u [m, about arc length].
    u : numpy.ndarray
        Each point's parameter (its foot point on the curve).
    distance : numpy.ndarray
        Each point's distance to C(u) [m].
    lam : float
        The penalty weight (relative).
    """

    def __init__(self, x: "BSpline", y: "BSpline", u: np.ndarray, distance: np.ndarray, lam: float) -> None:
        self.x, self.y, self.u, self.distance, self.lam = x, y, u, distance, lam
        k = x.k
        self.u0, self.u1 = float(x.t[k]), float(x.t[-k - 1])

    def __call__(self, u, nu: int = 0) -> np.ndarray:
        """Points (nu = 0) or derivatives, shape (len(u), 2)."""
        return np.column_stack([self.x(u, nu), self.y(u, nu)])


def _project(curve_x: "BSpline", curve_y: "BSpline", pts: np.ndarray, u: np.ndarray, u0: float, u1: float,
             fixed_ends: bool) -> np.ndarray:
    """Foot-point parameters by Newton steps from u (local: a point cannot jump to another part)."""
    u0_u, u = u, u.copy()
    for _ in range(4):
        c = np.column_stack([curve_x(u), curve_y(u)])
        d1 = np.column_stack([curve_x(u, 1), curve_y(u, 1)])
        d2 = np.column_stack([curve_x(u, 2), curve_y(u, 2)])
        r = c - pts
        g = np.einsum("ij,ij->i", r, d1)
        h = np.einsum("ij,ij->i", d1, d1) + np.einsum("ij,ij->i", r, d2)
        step = np.where(h > 0.0, g / np.where(h > 0.0, h, 1.0), 0.0)
        lim = np.maximum(np.abs(np.gradient(u0_u)), _SPAN)     # a step stays near the point's own place
        u = np.clip(u - np.clip(step, -lim, lim), u0, u1)
    if fixed_ends:
        u[0], u[-1] = u0, u1
    return u


def fit_curve(points: np.ndarray, target_max: float, target_rms: float, knot_spacing: float,
              weights: "np.ndarray | None" = None) -> FittedCurve:
    """The smoothest cubic B-spline curve within ``target_max`` of every point.

    Knots every ``knot_spacing`` (or closer, to fit the length); a third-difference penalty on
    the coefficients (its null space: quadratics, so neither a line nor an arc is bent). The
    penalty weight is the largest (bisection on its logarithm) for which every point lies within
    ``target_max`` and the RMS distance within ``target_rms``; the points' parameters are then
    moved to their foot points and the weight chosen again (three rounds).

    Parameters
    ----------
    points : array_like
        Shape (n, 2) [m], n >= 2, in order.
    target_max, target_rms : float
        Largest and RMS distance allowed [m].
    knot_spacing : float
        [m].
    weights : array_like, optional
        Per point (a large weight pins a point, e.g. a corner's vertex).

    Returns
    -------
    FittedCurve
    """
    # scipy.interpolate and .sparse: 0.5-0.8 s CPU (benchmarks/bench_imports.py), for a measured seam only
    from scipy import sparse
    from scipy.interpolate import BSpline
    from scipy.sparse.linalg import splu
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    w = np.ones(len(pts)) if weights is None else np.asarray(weights, dtype=float)
    u = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])
    u0, u1 = 0.0, float(u[-1])
    k = 3
    m = max(1, int(math.ceil(u1 / knot_spacing)))
    # uniform knots continued past both ends (not clamped): every basis function is a shift of
    # one, so the third difference of the coefficients is the third derivative and a quadratic
    # is free of penalty up to the ends (clamped end knots bent the start heading by 0.8 deg)
    t = u0 + (u1 - u0) / m * np.arange(-k, m + k + 1)
    t[k], t[-k - 1] = u0, u1            # the domain's ends exactly (u[-1] must not fall outside by rounding)
    ncoef = m + k
    order = min(3, ncoef - 1)
    D = sparse.eye(ncoef, format="csr")
    for _ in range(order):
        D = D[1:] - D[:-1]
    P = (D.T @ D).tocsc()
    W = sparse.diags(w)
    free = w <= 1.0     # pinned points are not judged by the targets (they are met by the weight)

    def solve(u, lam):
        B = BSpline.design_matrix(np.clip(u, u0, u1), t, k)
        A = (B.T @ W @ B).tocsc()
        scale = A.diagonal().mean() / max(P.diagonal().mean(), 1e-300)
        A = A + (lam * scale) * P + 1e-12 * scale * sparse.eye(ncoef, format="csc")
        c = splu(A.tocsc()).solve(np.asarray(B.T @ (w[:, None] * pts)))
        bx, by = BSpline(t, c[:, 0], k), BSpline(t, c[:, 1], k)
        r = np.hypot(bx(u) - pts[:, 0], by(u) - pts[:, 1])
        return bx, by, r

    def ok(r):
        rf = r[free] if free.any() else r
        return rf.max() <= target_max and math.sqrt(float(np.mean(rf ** 2))) <= target_rms

    lo, hi = -12.0, 8.0          # log10 of the relative penalty
    best: tuple | None = None    # (bx, by, r, lam): set by the first round
    for round_ in range(3):
        bx, by, r = solve(u, 10.0 ** hi)
        if ok(r):
            best = (bx, by, r, 10.0 ** hi)
        else:
            a, b = lo, hi
            cand = solve(u, 10.0 ** a)
            for _ in range(22 if round_ == 0 else 14):
                mid = 0.5 * (a + b)
                trial = solve(u, 10.0 ** mid)
                if ok(trial[2]):
                    a, cand = mid, trial
                else:
                    b = mid
            best = (*cand[:3], 10.0 ** a)
            lo, hi = max(-12.0, a - 3.0), min(8.0, a + 3.0)
        u = _project(best[0], best[1], pts, u, u0, u1, fixed_ends=True)
    assert best is not None
    bx, by, _, lam = best
    r = np.hypot(bx(u) - pts[:, 0], by(u) - pts[:, 1])
    return FittedCurve(bx, by, u, r, lam)


def heading_chain(curve: FittedCurve, spacing: float, samples_per_segment: int = 16) -> tuple[dict, np.ndarray]:
    """A clothoid chain (a seam description) following the curve, and the arc length of u.

    The heading φ(s) of the curve, sampled densely in arc length s, is fitted by least squares
    with a C¹ quadratic spline with knots every L/n (n = round(L / spacing)); its derivative
    is the curvature, piecewise linear and continuous: segment i is a clothoid from
    φ'(s_i) to φ'(s_i+1). The start is the curve's start, the start heading the fitted φ(0).

    Parameters
    ----------
    curve : FittedCurve
        The curve.
    spacing : float
        The clothoids' length [m] (about).
    samples_per_segment : int
        Heading samples per clothoid.

    Returns
    -------
    (spec, s_of_u) : (dict, numpy.ndarray)
        The seam description, and (u grid, s grid) stacked as shape (2, m) for mapping a
        parameter to arc length.
    """
    # arc length on a fine grid (Gauss-Legendre per grid interval would be overkill: the speed is ~1)
    length_u = curve.u1 - curve.u0
    n_est = max(1, int(round(length_u / spacing)))
    m = max(2001, samples_per_segment * n_est * 2 + 1)
    uu = np.linspace(curve.u0, curve.u1, m)
    d1 = curve(uu, 1)
    speed = np.hypot(*d1.T)
    # Simpson on pairs of intervals would need an odd count; trapezoid on a grid this fine errs < 1e-9 m
    s = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(uu))])
    phi = np.unwrap(np.arctan2(d1[:, 1], d1[:, 0]))
    L = float(s[-1])
    n = max(1, int(round(L / spacing)))
    knots = np.linspace(0.0, L, n + 1)
    t = np.concatenate([[0.0, 0.0], knots, [L, L]])
    spl = _lsq_spline(s, phi, t, 2)
    kappa = spl(knots, 1)
    x0, y0 = curve(np.array([curve.u0]))[0]
    spec = {"x0": float(x0), "y0": float(y0), "phi0": float(spl(0.0)),
            "segments": [{"type": "clothoid", "length": float(knots[i + 1] - knots[i]),
                          "kappa_start": float(kappa[i]), "kappa_end": float(kappa[i + 1])} for i in range(n)]}
    return spec, np.vstack([uu, s])


def _lsq_spline(x: np.ndarray, y: np.ndarray, t: np.ndarray, k: int) -> "BSpline":
    """Least-squares B-spline by its banded normal equations (scipy's make_lsq_spline QR took
    86 s for a 10 m seam at 1 mm; this takes well under one)."""
    from scipy import sparse  # as in fit_curve: 0.5-0.8 s CPU, for a measured seam only
    from scipy.interpolate import BSpline
    from scipy.sparse.linalg import splu
    B = BSpline.design_matrix(x, t, k)
    A = (B.T @ B).tocsc()
    c = splu(A + 1e-14 * A.diagonal().mean() * sparse.eye(A.shape[0], format="csc")).solve(np.asarray(B.T @ y))
    return BSpline(t, c, k)


def corner_segment(angle: float) -> dict:
    """The seam segment of a corner: a turn on the spot by ``angle`` [rad, + = left].

    Parameters
    ----------
    angle : float

    Returns
    -------
    dict
    """
    return {"type": "corner", "angle": float(angle)}


MAX_REFINE = 3
"""How many times the spacing may be halved to bring every point within the tolerance."""
MIN_SPACING = 0.0005
"""The clothoids are never shorter than this [m] (nor than the points' median spacing)."""
HEADING_NOISE_MAX = 0.01
"""Points scattered more than this times their spacing are smoothed to their noise, not followed
within the tolerance (it would put more than about 0.6 deg of noise into the heading) [rad]."""


def fit_piece(points: np.ndarray, tolerance: float, spacing: float, rms: float | None = None,
              weights: "np.ndarray | None" = None, check: "Callable | None" = None,
              noise: float | None = None) -> dict:
    """One piece between corners: the fitted curve, its clothoid chain and the distances.

    The targets: every point within ``0.95 · tolerance`` (the chain's own error is the rest)
    and within ``max(4 σ, tolerance / 10)`` where the noise σ (:func:`noise_level`) allows; the
    RMS distance within ``rms`` (default: σ, at least tolerance / 10). A chain that still
    leaves a point farther than ``tolerance`` is fitted again with half the spacing (at most
    :data:`MAX_REFINE` times, not below :data:`MIN_SPACING` or the points' median spacing).

    Parameters
    ----------
    points : array_like
        Shape (n, 2) [m].
    tolerance : float
        Largest distance from a point to the chain [m].
    spacing : float
        Clothoid length [m] (knots of the curve every half of it).
    rms : float, optional
        RMS distance allowed [m] (the old ``smoothing`` is its square).
    weights : array_like, optional
        Per point (a pinned vertex).
    check : callable, optional
        ``check(spec, curve, s_of_u) -> distances``: each point's distance to the chain (the
        caller's seam evaluation); default: the curve's own distances.
    noise : float, optional
        The points' scatter σ [m] (default: :func:`noise_level` of these points; a seam split
        at corners passes that of all its pieces).

    Returns
    -------
    dict
        ``spec`` (seam description), ``curve`` (:class:`FittedCurve`), ``s_of_u``, ``distance``
        (per point [m]), ``noise_m``, ``spacing_m`` (the one used), ``tolerance_met``.
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    sigma = noise_level(pts) if noise is None else noise
    d_med = float(np.median(np.hypot(*np.diff(pts, axis=0).T))) if len(pts) > 1 else spacing
    # following every point within the tolerance puts about sigma / d_med of noise into the
    # heading: beyond HEADING_NOISE_MAX the fit smooths to the noise instead (and says so)
    chase = sigma <= HEADING_NOISE_MAX * d_med
    target_max = min(0.95 * tolerance, max(4.0 * sigma, 0.1 * tolerance)) if chase else 4.0 * sigma
    target_rms = rms if rms is not None else max(sigma, 0.1 * tolerance)
    floor = max(MIN_SPACING, min(d_med, spacing))
    best: dict[str, Any] | None = None
    for _ in range(MAX_REFINE + 1):
        curve = fit_curve(pts, target_max, target_rms, 0.5 * spacing, weights)
        spec, s_of_u = heading_chain(curve, spacing)
        dist = check(spec, curve, s_of_u) if check is not None else curve.distance
        out: dict[str, Any] = {"spec": spec, "curve": curve, "s_of_u": s_of_u, "distance": dist, "noise_m": sigma,
               "spacing_m": spacing, "tolerance_met": bool(dist.max() <= tolerance)}
        if best is None or dist.max() < best["distance"].max():
            best = out
        if out["tolerance_met"] or not chase or spacing <= floor * (1 + 1e-9):
            break
        spacing = max(floor, 0.5 * spacing)
    assert best is not None          # the loop runs at least once
    return best
