"""The whole seam as short chords in a grid: the signed distance of a point to it (docs/model.md §6.8).

The placement planner (:mod:`weldcosim.laws.placement`), the prediction of the platform's path
(:mod:`weldcosim.laws.case2_path`) and the start on a side measure the wheels with it, thousands of
times per seam: it is compiled with the laws (:mod:`weldcosim.compiled`), where the planner is not.
"""
from __future__ import annotations

import math

from .seam import Seam

__all__ = ["SeamIndex", "INDEX_SPACING", "MAX_INDEX_CHORDS"]

INDEX_SPACING = 0.01        # m between the seam points the clearance is measured to (0.13 mm sag at R 0.1 m)
MAX_INDEX_CHORDS = 100_000
"""Chords of one seam's index at most (25 x placement.MAX_PLAN_SAMPLES: the spacing grows beyond)."""
_CELL = 0.05                # m: grid cell of the seam index


class SeamIndex:
    """The whole seam as short chords in a grid: signed distance of a point to it.

    Parameters
    ----------
    seam : Seam
        The seam.
    spacing : float
        Arc length between the seam points [m] (the chords' length).
    """

    def __init__(self, seam: Seam, spacing: float = INDEX_SPACING) -> None:
        n = max(2, min(int(math.ceil(seam.length / spacing)), MAX_INDEX_CHORDS))
        self.s = [seam.length * k / n for k in range(n + 1)]
        # a chord across a sharp corner (a kink, a fillet shorter than a chord) cuts it, and a point outside
        # the corner would be measured farther off than it is: its vertices are samples too
        sharp = {c[0] for c in seam.corners} | {
            z for a, z0 in zip(seam.junctions, seam.junctions[1:]) if z0 - a < spacing for z in (a, z0)}
        sharp = {z for z in sharp if 0.0 < z < seam.length and min(abs(z - t) for t in self.s) > 1e-9}
        if sharp:
            self.s = sorted(set(self.s) | sharp)
            n = len(self.s) - 1
        self.pts = [seam.at(s)[:2] for s in self.s]
        self.n = n
        self.grid: dict[tuple[int, int], list[tuple]] = {}
        for k in range(n):
            (ax, ay), (bx, by) = self.pts[k], self.pts[k + 1]
            abx, aby = bx - ax, by - ay
            chord = (ax, ay, abx, aby, abx * abx + aby * aby, k)
            for i in range(int(math.floor(min(ax, bx) / _CELL)), int(math.floor(max(ax, bx) / _CELL)) + 1):
                for j in range(int(math.floor(min(ay, by) / _CELL)), int(math.floor(max(ay, by) / _CELL)) + 1):
                    self.grid.setdefault((i, j), []).append(chord)

    def distance(self, x: float, y: float, side: float, reach: float = 0.5) -> tuple[float, float]:
        """Signed distance of (x, y) to the seam and the arc length of its nearest point.

        As ``results.seam_distance``: positive on the platform's side, negative across; a point
        nearest to an end beyond it is clear.  Points farther than ``reach`` from every chord
        give (reach, nan).

        Parameters
        ----------
        x, y : float
            World position [m].
        side : float
            -1: the platform on the right of the welding direction, +1: the left.
        reach : float
            Search radius [m].

        Returns
        -------
        (distance, s) : tuple of float
            [m], [m].
        """
        ci, cj = int(math.floor(x / _CELL)), int(math.floor(y / _CELL))
        best2 = math.inf
        hit: tuple | None = None
        grid = self.grid
        for ring in range(int(math.ceil(reach / _CELL)) + 1):
            lim = (ring - 1) * _CELL
            if lim > 0.0 and best2 <= lim * lim:
                break
            cells = ([(ci, cj)] if ring == 0 else
                     [(i, cj - ring) for i in range(ci - ring, ci + ring + 1)] +
                     [(i, cj + ring) for i in range(ci - ring, ci + ring + 1)] +
                     [(ci - ring, j) for j in range(cj - ring + 1, cj + ring)] +
                     [(ci + ring, j) for j in range(cj - ring + 1, cj + ring)])
            for cell in cells:
                for chord in grid.get(cell, ()):
                    ax, ay, abx, aby, ll, _ = chord
                    px, py = x - ax, y - ay
                    u = (px * abx + py * aby) / ll if ll > 0.0 else 0.0
                    u = 0.0 if u < 0.0 else (1.0 if u > 1.0 else u)
                    dx, dy = px - u * abx, py - u * aby
                    d2 = dx * dx + dy * dy
                    if d2 < best2:
                        best2, hit = d2, (chord, u)
        if hit is None or best2 > reach * reach:
            return reach, math.nan
        (ax, ay, abx, aby, _, k), u = hit
        d = math.sqrt(best2)
        beyond = (k == 0 and u <= 0.0) or (k == self.n - 1 and u >= 1.0)
        cross = abx * (y - ay) - aby * (x - ax)
        v = k if u <= 0.0 else (k + 1 if u >= 1.0 else None)
        if not beyond and v is not None:
            # nearest to a vertex: its side by the mean of the chords' directions there, not by one chord's
            # line, which the point may lie beyond at a sharp corner
            cross = _vertex_cross(self.pts, v, x, y)
        signed = d if beyond or side * cross >= 0.0 else -d
        return signed, self.s[k] + u * (self.s[k + 1] - self.s[k])


def _vertex_cross(pts: list, v: int, x: float, y: float) -> float:
    """The cross product of the mean unit direction of the chords meeting at seam point v with (x, y) - pts[v]:
    positive where (x, y) is left of the seam there (a sharp corner's pseudo-normal, docs/model.md §6.8)."""
    (ax, ay), (vx, vy), (bx, by) = pts[v - 1], pts[v], pts[v + 1]
    la, lb = math.hypot(vx - ax, vy - ay), math.hypot(bx - vx, by - vy)
    tx = (vx - ax) / la + (bx - vx) / lb if la > 0.0 and lb > 0.0 else bx - ax
    ty = (vy - ay) / la + (by - vy) / lb if la > 0.0 and lb > 0.0 else by - ay
    return tx * (y - vy) - ty * (x - vx)
