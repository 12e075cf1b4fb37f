"""The plan a seam_standoff platform follows, as its controller reads it every step (docs/model.md §6.7).

:mod:`weldcosim.laws.placement` makes a plan from the seam while a scenario loads; this module is what
the platform controller evaluates at each step (compiled with the other laws, :mod:`weldcosim.compiled`,
where the planner is not: it never runs inside a step).
"""
from __future__ import annotations

import bisect
import math
from typing import Any

from .seam import Seam
from .timing import progress_law

__all__ = ["Plan", "ProgressPlan"]


class Plan:
    """A planned placement by arc length: bearing gamma, reach r and heading offset psi.

    Attributes
    ----------
    s : list of float
        Sample arc lengths [m].
    gamma : list of float
        Bearing of P about J3 from the seam tangent [rad] (continuous, not wrapped).
    r : list of float
        |P - J3| [m].
    psi : list of float
        Heading of the platform's planned path from the seam tangent [rad], within +/- PSI_MAX.
    points : list of (float, float)
        The planned P in the world [m].
    clearance : float
        The least signed distance of the planned P to the whole seam [m] (the wheels are at most b nearer).

    Parameters
    ----------
    s, gamma, r, psi, points, clearance :
        The attributes.
    """

    def __init__(self, s: list, gamma: list, r: list, psi: list, points: list, clearance: float) -> None:
        self.s, self.gamma, self.r, self.psi, self.points, self.clearance = s, gamma, r, psi, points, clearance

    def rebuilt(self, plans: Any, seam: Any) -> Any:
        """This plan as the same class of another copy of this module (the compiled laws, weldcosim.compiled).

        Parameters
        ----------
        plans : module
            That copy of this module.
        seam : Seam
            The seam, as that copy's laws have it.

        Returns
        -------
        Plan
            Of ``plans``: the same samples.
        """
        return plans.Plan(self.s, self.gamma, self.r, self.psi, self.points, self.clearance)

    def at(self, s: float) -> tuple[float, float, float, float, float, float]:
        """The plan at arc length s (linear between samples, held beyond the ends).

        Parameters
        ----------
        s : float
            Arc length of the reference point [m].

        Returns
        -------
        (gamma, r, psi, dgamma_ds, dr_ds, dpsi_ds) : tuple of float
            [rad], [m], [rad], [rad/m], [m/m], [rad/m].
        """
        s_k = self.s
        if s <= s_k[0]:
            return self.gamma[0], self.r[0], self.psi[0], 0.0, 0.0, 0.0
        if s >= s_k[-1]:
            return self.gamma[-1], self.r[-1], self.psi[-1], 0.0, 0.0, 0.0
        i = min(bisect.bisect_right(s_k, s) - 1, len(s_k) - 2)
        h = s_k[i + 1] - s_k[i]
        u = (s - s_k[i]) / h
        out = []
        for seq in (self.gamma, self.r, self.psi):
            out.append(seq[i] + u * (seq[i + 1] - seq[i]))
        for seq in (self.gamma, self.r, self.psi):
            out.append((seq[i + 1] - seq[i]) / h)
        return tuple(out)


class ProgressPlan(Plan):
    """A planned placement by R's progress (docs/model.md §6.7, through dwells): :class:`Plan` with ``s``
    the sample progresses sigma [m] (:func:`weldcosim.laws.timing.progress_law`), so :meth:`at` takes
    the sensor's sigma_R and gives the slopes per metre of progress (times dsigma_R: per second).

    gamma, r and psi are relative to R's pose at that progress (its heading turning during a corner's
    turn), so the world placement they give does not turn with the torch while R turns on the spot.
    Between the samples the world placement runs straight (gamma and r are taken from it and R's pose
    there), so it moves at most as fast as from sample to sample (:func:`slope`).

    Parameters
    ----------
    s, gamma, r, psi, points, clearance :
        As :class:`Plan` (``s``: progress [m]).
    seam : Seam
        The seam (R's pose at a progress).
    l_3 : float
        Length of link 3 [m].
    """

    def __init__(self, s: list, gamma: list, r: list, psi: list, points: list, clearance: float, seam: Seam,
                 l_3: float) -> None:
        super().__init__(s, gamma, r, psi, points, clearance)
        self.law, self.seam, self.l_3 = progress_law(seam), seam, l_3

    def rebuilt(self, plans: Any, seam: Any) -> Any:
        """As :meth:`Plan.rebuilt`.

        Parameters
        ----------
        plans : module
            That copy of this module.
        seam : Seam
            The seam, as that copy's laws have it.

        Returns
        -------
        ProgressPlan
            Of ``plans``: the same samples, on ``seam``.
        """
        return plans.ProgressPlan(self.s, self.gamma, self.r, self.psi, self.points, self.clearance, seam, self.l_3)

    def pose(self, sigma: float) -> tuple[float, float, float, float, float]:
        """R's pose at progress sigma and its rates per metre of progress.

        Parameters
        ----------
        sigma : float
            Progress [m].

        Returns
        -------
        (x, y, phi, ds_dsigma, dphi_dsigma) : tuple of float
            [m], [m], [rad], [m/m], [rad/m].
        """
        if self.law.uniform:            # sigma is arc length
            x, y, phi, kappa = self.seam.at(sigma)
            return x, y, phi, 1.0, kappa
        x, y, phi, _, v, w, _ = self.law.reference(sigma)
        return x, y, phi, v, w

    def at(self, s: float) -> tuple[float, float, float, float, float, float]:
        """The plan at progress s: gamma, r of the world placement straight between the samples, seen
        from R's wrist there; psi linear (held beyond the ends).

        Parameters
        ----------
        s : float
            Progress of the reference point [m].

        Returns
        -------
        (gamma, r, psi, dgamma_ds, dr_ds, dpsi_ds) : tuple of float
            [rad], [m], [rad], [rad/m], [m/m], [rad/m] (per metre of progress).
        """
        s_k = self.s
        if s <= s_k[0] or s >= s_k[-1]:
            return Plan.at(self, s)
        i = min(bisect.bisect_right(s_k, s) - 1, len(s_k) - 2)
        h = s_k[i + 1] - s_k[i]
        u = (s - s_k[i]) / h
        (ax, ay), (bx, by) = self.points[i], self.points[i + 1]
        x, y, phi, ds, dphi = self.pose(s)
        c, n = math.cos(phi), math.sin(phi)
        dx, dy = ax + u * (bx - ax) - (x + self.l_3 * n), ay + u * (by - ay) - (y - self.l_3 * c)   # P - J3
        # d(P - J3)/dsigma: the chord, less the wrist's motion (J3 = C - l_3 n, C moving along t)
        ddx = (bx - ax) / h - (c * ds + self.l_3 * c * dphi)
        ddy = (by - ay) / h - (n * ds + self.l_3 * n * dphi)
        r2 = dx * dx + dy * dy
        r = math.sqrt(r2)
        g_lin = self.gamma[i] + u * (self.gamma[i + 1] - self.gamma[i])
        g = math.atan2(dy, dx) - phi
        g += 2.0 * math.pi * round((g_lin - g) / (2.0 * math.pi))
        d_psi = (self.psi[i + 1] - self.psi[i]) / h
        return (g, r, self.psi[i] + u * h * d_psi, (dx * ddy - dy * ddx) / r2 - dphi, (dx * ddx + dy * ddy) / r,
                d_psi)
