"""What a run's results say: tracking distance, joint range, wheel speeds and
the wheels' clearance to the seam.

Works on the DataFrame the master returns (columns ``time`` and
``<instance>.<variable>``, SI units).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Sequence

import numpy as np
from scipy.spatial import cKDTree

from .contract import ROLES
from .system import unit_of

if TYPE_CHECKING:
    import pandas as pd

    from .laws.seam import Seam
    from .verdict import Quality

__all__ = ["ReportContext", "wheel_clearances", "tracking_distance", "value_at", "wheel_contacts", "seam_distance", "seam_clearance", "crossings", "summarize",
           "wheel_speed_jumps", "format_summary", "settled", "torch_to_points", "measured_summary", "format_measured", "welding_rows", "column_units", "SAMPLE_TIMES",
           "SETTLED_AFTER", "SETTLED_BAND", "corner_summary", "format_corners"]

SAMPLE_TIMES = (2.0, 4.0, 8.0)     # s: the paper's convergence claims (1.2 mm at 2 s, 0.4 mm at 4 s)
"""Times [s] at which the summary reports the tracking distance (the paper's convergence claims)."""
SETTLED_AFTER = 10.0               # s
"""Time [s] after which the run counts as settled (late maxima, wheel-speed jumps)."""
SETTLED_BAND = (0.1, 1e-6)         # settled: within 10 % of the settled value plus 1 µm
"""(relative, absolute [m]): how close to its settled value |R-E| must stay to count as settled."""
SETTLED_WINDOW = 1.0               # s
"""A settled value needs rows over at least this long after :data:`SETTLED_AFTER` [s] (one sample is none)."""
SEAM_END_TOLERANCE = 1e-9          # m: the reference point has reached the seam end
CHUNK_ROWS = 16384
"""Rows a per-row measure works on at a time (:func:`seam_distance`): its temporaries stay this size."""


@dataclass(frozen=True)
class ReportContext:
    """What the summary, the verdict and the figures need to know about a run besides its results.

    Built once per run (:meth:`from_scenario`), so that the side of the seam, the
    half track and the limits are the same in all three.

    Attributes
    ----------
    seam : Seam or None
        The seam (clearances, seam end, the path figure).
    b : float or None
        Half track [m].
    side : str
        The platform's side of the seam, ``"right"`` or ``"left"`` (docs/model.md §1.1): a wheel
        on the other side is across the seam.
    links : (float, float, float)
        l_1, l_2, l_3 [m] (the arm in the path figure).
    quality : Quality or None
        The tolerances (:mod:`weldcosim.verdict`).
    plant_limits_deg : dict
        ``{"theta_1": (min, max), ...}`` [deg]: the plant's own joint stops (it refuses a step beyond).
    omega_W_max : float or None
        The platform's wheel-speed limit [rad/s] (``robot.omega_W_max``).
    curvature_jumps : tuple of float
        Times [s] at which the reference passes a curvature jump.
    stop_s : float or None
        The run's stop time [s].
    seam_end_s : float or None
        When the reference point reaches the seam end [s]: a stop before it is a deliberately short run.
    gains : (float, float)
        k_1, k_3 of the tracking law [1/s] (the verdict's settling allowance, docs/model.md §4.5).
    points : sequence or None
        Measured seam points [m] (the path figure).
    corners : tuple of dict
        Each corner the reference reaches and its dwell (:meth:`TimeLaw.corners
        <weldcosim.laws.timing.TimeLaw.corners>`).
    """
    seam: "Seam | None" = None
    b: float | None = None
    side: str = "right"
    links: tuple = (0.25, 0.15, 0.07)
    quality: "Quality | None" = None
    plant_limits_deg: dict = field(default_factory=dict)
    omega_W_max: float | None = None
    curvature_jumps: tuple = ()
    stop_s: float | None = None
    seam_end_s: float | None = None
    gains: tuple = (4.8, 0.521)
    points: Any = None
    corners: tuple = ()

    @classmethod
    def from_scenario(cls, scenario: Any) -> "ReportContext":
        """The context of a checked scenario.

        Parameters
        ----------
        scenario : Scenario
            The scenario (its seam, robot, components' parameters, quality, stop time).

        Returns
        -------
        ReportContext
        """
        plant = {**ROLES["plant"].defaults(), **scenario.parameters("plant")}
        limits = {f"theta_{i}": (math.degrees(plant[f"theta_{i}_min"]), math.degrees(plant[f"theta_{i}_max"]))
                  for i in (1, 2, 3) if f"theta_{i}_min" in plant and f"theta_{i}_max" in plant}
        pc = scenario.parameters("platform_controller")
        side = pc.get("side", "right")
        mc = {**ROLES["manipulator_controller"].defaults(), **scenario.parameters("manipulator_controller")}
        gains = tuple(float(mc[k]) if isinstance(mc.get(k), (int, float)) else d
                      for k, d in (("k_1", 4.8), ("k_3", 0.521)))
        fit = scenario.seam_fit or {}
        return cls(seam=scenario.seam, b=scenario.robot["b"], side=side if side in ("right", "left") else "right",
                   links=(scenario.robot["l_1"], scenario.robot["l_2"], scenario.robot["l_3"]),
                   quality=scenario.quality, plant_limits_deg=limits,
                   omega_W_max=scenario.robot.get("omega_W_max"),
                   curvature_jumps=tuple(scenario.curvature_jump_times()), stop_s=scenario.stop,
                   seam_end_s=scenario.time_law.end_time, gains=gains,
                   points=fit.get("points_xy"), corners=tuple(scenario.time_law.corners()))

    @property
    def short(self) -> bool:
        """True for a run deliberately stopped before the reference reaches the seam end (not judged).

        Returns
        -------
        bool
        """
        return self.stop_s is not None and self.seam_end_s is not None and \
            self.stop_s < self.seam_end_s * (1.0 - 1e-9) - 1e-9

    def joint_limits_deg(self) -> dict:
        """The joint range the verdict checks: the tighter of the tolerances and the plant's stops.

        Returns
        -------
        dict
            ``{"theta_1": (low, high), ...}`` [deg].
        """
        out = dict(self.plant_limits_deg)
        if self.quality is not None:
            for j, band in ((1, self.quality.theta_1_limits_deg), (2, self.quality.theta_2_band_deg),
                            (3, self.quality.theta_3_limits_deg)):
                lo, hi = out.get(f"theta_{j}", (-math.inf, math.inf))
                out[f"theta_{j}"] = (max(lo, band[0]), min(hi, band[1]))
        return out


def tracking_distance(df: pd.DataFrame) -> np.ndarray:
    """Distance |R - E| from the reference point to the torch tip, per row.

    Parameters
    ----------
    df : pandas.DataFrame
        The run (columns ``time`` [s] and ``<instance>.<variable>``, SI units).
        Needs ``sensor.x_R``, ``sensor.y_R``, ``plant.x_E``, ``plant.y_E``.

    Returns
    -------
    numpy.ndarray
        [m]
    """
    return np.hypot(df["sensor.x_R"].to_numpy() - df["plant.x_E"].to_numpy(),
                    df["sensor.y_R"].to_numpy() - df["plant.y_E"].to_numpy())


def value_at(df: pd.DataFrame, column_or_values: str | np.ndarray, t: float) -> float | None:
    """Value at the row nearest to time t.

    Parameters
    ----------
    df : pandas.DataFrame
        The run (columns ``time`` [s] and ``<instance>.<variable>``, SI units).
    column_or_values : str or numpy.ndarray
        A column name, or values per row.
    t : float
        Time [s].

    Returns
    -------
    float or None
        None beyond the end of the run.
    """
    time = df["time"].to_numpy()
    if t > time[-1] + 1e-9:
        return None
    vals = df[column_or_values].to_numpy() if isinstance(column_or_values, str) else column_or_values
    return float(vals[int(np.argmin(np.abs(time - t)))])


def wheel_contacts(df: pd.DataFrame, b: float) -> tuple[np.ndarray, np.ndarray]:
    """World positions of the right and left wheel contact points.

    Parameters
    ----------
    df : pandas.DataFrame
        The run (columns ``time`` [s] and ``<instance>.<variable>``, SI units).
        Needs ``plant.x_P``, ``plant.y_P``, ``plant.phi_P``.
    b : float
        Half track [m].

    Returns
    -------
    (right, left) : tuple of numpy.ndarray
        Each of shape (n, 2) [m].
    """
    x, y, phi = (df[f"plant.{k}"].to_numpy() for k in ("x_P", "y_P", "phi_P"))
    nx, ny = -np.sin(phi), np.cos(phi)            # platform's left
    return np.column_stack([x - b * nx, y - b * ny]), np.column_stack([x + b * nx, y + b * ny])


def seam_distance(points: np.ndarray, seam: Seam, spacing: float = 0.0005,
                  side: str = "right") -> tuple[np.ndarray, np.ndarray]:
    """Signed distance of points to the seam itself, and the arc length of their nearest seam point.

    The seam is sampled every ``spacing`` and each point measured to the nearest
    chord; a point beyond an end is measured to the end point (not to the
    extended tangent line) and counts as clear.  Positive on the platform's
    side (the seam's right by default, docs/model.md §1.1), negative on the
    other: across the seam.

    Parameters
    ----------
    points : numpy.ndarray
        Shape (n, 2), world coordinates [m].
    seam : Seam
        The seam.
    spacing : float
        Arc length between the seam samples [m].
    side : str
        The platform's side, ``"right"`` or ``"left"`` of the welding direction.

    Returns
    -------
    (distance, s) : tuple of numpy.ndarray
        Each of shape (n,): the signed distance [m] and the nearest point's arc length [m].
    """

    points = np.asarray(points, dtype=float).reshape(-1, 2)
    n = max(2, int(math.ceil(seam.length / spacing)))
    s_k = seam.length * np.arange(n + 1) / n
    samples = np.array([seam.at(s)[:2] for s in s_k])
    # the samples lie on a curve: a tree split at midpoints, its node boxes not shrunk, finds the
    # same nearest samples some 2.5x faster (wheel points lie far off the seam: many nodes visited)
    tree = cKDTree(samples, balanced_tree=False, compact_nodes=False)
    dist, s_near = np.zeros(len(points)), np.zeros(len(points))
    for i in range(0, len(points), CHUNK_ROWS):     # a chunk's temporaries, not the run's: memory flat in its length
        dist[i:i + CHUNK_ROWS], s_near[i:i + CHUNK_ROWS] = _seam_distance(points[i:i + CHUNK_ROWS], tree, samples,
                                                                           s_k, n, side)
    return dist, s_near


def _seam_distance(points: np.ndarray, tree: Any, samples: np.ndarray, s_k: np.ndarray, n: int,
                   side: str) -> tuple[np.ndarray, np.ndarray]:
    """:func:`seam_distance` of some points (each point's figures depend on it alone)."""
    _, idx = tree.query(points)
    best = np.full(len(points), np.inf)
    dist = np.zeros(len(points))
    s_near = np.zeros(len(points))
    for lo in (np.maximum(idx - 1, 0), np.minimum(idx, n - 1)):     # the chords on either side
        a, b = samples[lo], samples[lo + 1]
        ab = b - a
        u = np.clip(np.einsum("ij,ij->i", points - a, ab) / np.einsum("ij,ij->i", ab, ab), 0.0, 1.0)
        foot = a + u[:, None] * ab
        d = np.hypot(*(points - foot).T)
        cross = ab[:, 0] * (points[:, 1] - a[:, 1]) - ab[:, 1] * (points[:, 0] - a[:, 0])
        # nearest to an inner sample: its side by the mean of the chords' directions there (a sharp corner's
        # pseudo-normal), not by one chord's line, which the point may lie beyond
        v = np.where(u <= 0.0, lo, lo + 1)
        vertex = ((u <= 0.0) | (u >= 1.0)) & (v > 0) & (v < n)
        if vertex.any():
            vi = v[vertex]
            t_in = samples[vi] - samples[vi - 1]
            t_out = samples[vi + 1] - samples[vi]
            t = (t_in / np.hypot(*t_in.T)[:, None]) + (t_out / np.hypot(*t_out.T)[:, None])
            q = points[vertex] - samples[vi]
            cross[vertex] = t[:, 0] * q[:, 1] - t[:, 1] * q[:, 0]
        # left of the chord is negative; beyond an end no side is across the seam
        beyond = ((lo == 0) & (u <= 0.0)) | ((lo == n - 1) & (u >= 1.0))
        signed = np.where(beyond, d, (-1.0 if side == "right" else 1.0) * np.sign(cross) * d)
        better = d < best
        best[better] = d[better]
        dist[better] = signed[better]
        s_near[better] = (s_k[lo] + u * (s_k[lo + 1] - s_k[lo]))[better]
    return dist, s_near


def seam_clearance(points: np.ndarray, seam: Seam, spacing: float = 0.0005) -> np.ndarray:
    """Signed distance of points to the seam (see :func:`seam_distance`).

    Parameters
    ----------
    points : numpy.ndarray
        Shape (n, 2), world coordinates [m].
    seam : Seam
        The seam.
    spacing : float
        Arc length between the seam samples [m].

    Returns
    -------
    numpy.ndarray
        Shape (n,) [m]: positive on the seam's right, negative across it.
    """
    return seam_distance(points, seam, spacing)[0]


def wheel_clearances(df: pd.DataFrame, context: ReportContext) -> dict | None:
    """Each wheel's signed clearance to the seam, on the context's side, and its nearest seam point.

    The one place the summary, the verdict and the path figure measure the wheels.  Measured
    :data:`CHUNK_ROWS` rows at a time (each row's figures depend on it alone): what it holds besides
    its result does not grow with the run (the wheels' contact points, 17 MiB for 280 s recorded
    every step, are never held whole).

    Parameters
    ----------
    df : pandas.DataFrame
        The run (needs ``plant.x_P``, ``plant.y_P``, ``plant.phi_P``).
    context : ReportContext
        Its seam, half track and side.

    Returns
    -------
    dict or None
        ``{"right": (clearance, s_near), "left": (...)}`` (each of shape (n,); [m]); None without
        a seam, a half track or the platform's pose.
    """
    if context.seam is None or context.b is None or not {"plant.x_P", "plant.y_P", "plant.phi_P"} <= set(df.columns):
        return None
    n = len(df)
    out = {wheel: (np.empty(n), np.empty(n)) for wheel in ("right", "left")}
    for i in range(0, n, CHUNK_ROWS):
        for (clearance, s_near), pts in zip(out.values(), wheel_contacts(df.iloc[i:i + CHUNK_ROWS], context.b)):
            clearance[i:i + CHUNK_ROWS], s_near[i:i + CHUNK_ROWS] = seam_distance(pts, context.seam, side=context.side)
    return out


def crossings(t: np.ndarray, clearance: np.ndarray, s_near: np.ndarray,
              s_R: np.ndarray | None = None) -> list[dict]:
    """The intervals in which a wheel is across the seam (negative clearance).

    Parameters
    ----------
    t : numpy.ndarray
        Time [s], shape (n,).
    clearance : numpy.ndarray
        Signed clearance of the wheel [m] (:func:`seam_distance`).
    s_near : numpy.ndarray
        Arc length of the wheel's nearest seam point [m].
    s_R : numpy.ndarray, optional
        Arc length of the reference point [m]: to say whether the crossing is ahead of
        the torch (the seam not yet welded) or behind it.

    Returns
    -------
    list of dict
        ``start_s``, ``end_s``, ``duration_s`` [s], ``depth_m`` (the deepest, > 0) and,
        with ``s_R``, ``where`` (``"ahead"``, ``"behind"`` or ``"both"``).
    """
    out = []
    neg = clearance < 0.0
    edges = np.flatnonzero(np.diff(np.concatenate(([0], neg.astype(np.int8), [0]))))
    for i0, i1 in zip(edges[::2], edges[1::2]):
        c: dict[str, float | str] = {"start_s": float(t[i0]), "end_s": float(t[i1 - 1]), "duration_s": float(t[i1 - 1] - t[i0]),
             "depth_m": float(-clearance[i0:i1].min())}
        if s_R is not None:
            ahead = s_near[i0:i1] > s_R[i0:i1]
            c["where"] = "ahead" if ahead.all() else "behind" if not ahead.any() else "both"
        out.append(c)
    return out


def _distance_summary(df: pd.DataFrame, t: np.ndarray) -> dict[str, Any]:
    # summarize's |R - E| entries
    d = tracking_distance(df)
    late = _late(t)
    return {"distance_R_E_m": {f"{ts:g}s": value_at(df, d, ts) for ts in (0.0, *SAMPLE_TIMES)},
            "distance_R_E_after_10s_m": ({"max": float(d[late].max()), "rms": float(np.sqrt(np.mean(d[late] ** 2)))}
                                         if late is not None else None),
            "distance_R_E_settled": settled(t, d)}


def _joint_summary(df: pd.DataFrame, joint_limits: dict) -> dict[str, Any]:
    # summarize's theta_2 and joint ranges
    out: dict[str, Any] = {}
    if "plant.theta_2" in df:
        th2 = np.degrees(df["plant.theta_2"].to_numpy())
        out["theta_2_deg"] = {"min": float(th2.min()), "max": float(th2.max())}
    joints: dict[str, dict[str, float]] = {}
    for i in (1, 2, 3):
        col = f"plant.theta_{i}"
        if col in df:
            th = np.degrees(df[col].to_numpy())
            joints[f"theta_{i}"] = {"min": float(th.min()), "max": float(th.max())}
            if f"theta_{i}" in joint_limits and all(map(math.isfinite, joint_limits[f"theta_{i}"])):
                lo, hi = joint_limits[f"theta_{i}"]
                joints[f"theta_{i}"].update(limit_min=lo, limit_max=hi,
                                            margin=float(min(th.min() - lo, hi - th.max())))
    if joints:
        out["joint_range_deg"] = joints
    return out


def summarize(df: pd.DataFrame, context: ReportContext | None = None, wall_time: float | None = None,
              steps: int | None = None) -> dict:
    """The run's key figures as a JSON-ready dict (lengths in m, angles in deg).

    Figures whose columns are missing are left out.

    Parameters
    ----------
    df : pandas.DataFrame
        The run (columns ``time`` [s] and ``<instance>.<variable>``, SI units).
    context : ReportContext, optional
        The seam, half track, side and limits (:meth:`ReportContext.from_scenario`): for the
        wheels' clearance, whether the seam end was reached, each joint's range against the
        limits the verdict checks, the wheel-speed jumps.
    wall_time : float, optional
        Wall time of the loop [s].
    steps : int, optional
        Macro steps taken (with ``wall_time``: steps per second).

    Returns
    -------
    dict
        Keys ending in their unit (``distance_R_E_m``, ``theta_2_deg``, ``wall_time_s``, ...).
    """
    ctx = context or ReportContext()
    seam, b, side = ctx.seam, ctx.b, ctx.side
    joint_limits = ctx.joint_limits_deg()
    out: dict[str, Any] = {}
    t = df["time"].to_numpy()
    out["duration_s"] = float(t[-1] - t[0])
    # the measures of full-length columns in functions of their own: their columns are freed when they
    # return, so the summary holds a few columns of the run at a time (its peak memory)
    if {"sensor.x_R", "plant.x_E"} <= set(df.columns):
        out.update(_distance_summary(df, t))
    if "sensor.e_3" in df:
        late = _late(t)
        out["torch_angle_error_after_10s_deg"] = ({"max": float(np.degrees(np.abs(df["sensor.e_3"].to_numpy()[late])
                                                                           .max()))} if late is not None else None)
    out.update(_joint_summary(df, joint_limits))
    if "plant.det_J" in df:
        out["det_J_min_abs_m2"] = float(np.abs(df["plant.det_J"].to_numpy()).min())
    wheels: dict[str, dict[str, float]] = {}
    for wheel, col in (("right", "platform_controller.omega_rW"), ("left", "platform_controller.omega_lW")):
        if col in df:
            w = df[col].to_numpy()
            wheels[wheel] = {"min": float(w.min()), "max": float(w.max()), "peak_abs": float(np.abs(w).max())}
    if wheels:
        out["wheel_speed_rad_s"] = wheels
        welding = welding_rows(df)      # without the stop at the seam end
        out["wheel_speed_while_welding_rad_s"] = {
            wheel: {"min": float(df[col][welding].min()), "max": float(df[col][welding].max())}
            for wheel, col in (("right", "platform_controller.omega_rW"), ("left", "platform_controller.omega_lW"))
            if col in df}
        # the whole weld from rest, curvature jumps included (docs/model.md §6.6)
        out["wheel_speed_max_change_per_step_rad_s"] = wheel_speed_jumps(df, after=-math.inf, from_rest=True)
        if ctx.omega_W_max is not None:
            out["wheel_speed_limit_rad_s"] = ctx.omega_W_max
    wheels_c = wheel_clearances(df, ctx)
    if wheels_c is not None:
        clear: dict[str, dict[str, float]] = {}
        cross: list[dict[str, Any]] = []
        s_R = df["sensor.s_R"].to_numpy() if "sensor.s_R" in df else None
        for wheel, (c, s_near) in wheels_c.items():
            i = int(np.argmin(c))
            clear[wheel] = {"min_m": float(c[i]), "time_s": float(t[i])}
            cross += [{"wheel": wheel, **x} for x in crossings(t, c, s_near, s_R)]
        out["wheel_clearance_to_seam"] = clear
        out["wheel_crossed_seam"] = bool(cross)
        out["seam_crossings"] = sorted(cross, key=lambda x: x["start_s"])
    if ctx.corners:
        out["corners"] = corner_summary(ctx.corners, float(t[-1]))
    if "sensor.s_R" in df and seam is not None:
        out["seam_end_reached"] = bool(df["sensor.s_R"].iloc[-1] >= seam.length - SEAM_END_TOLERANCE)
    out.update(measured_summary(df, ctx))
    if wall_time is not None:
        out["wall_time_s"] = float(wall_time)
        if steps:
            out["macro_steps"] = int(steps)
            out["macro_steps_per_s"] = float(steps / wall_time) if wall_time > 0 else None
    return out


def corner_summary(corners: Sequence[dict], t_end: float) -> list[dict]:
    """Each corner of the seam and the reference's dwell there (docs/model.md §7.2), for summary.json.

    Parameters
    ----------
    corners : sequence of dict
        :meth:`TimeLaw.corners <weldcosim.laws.timing.TimeLaw.corners>`.
    t_end : float
        The run's last time [s]: a corner whose dwell starts later is not ``reached``.

    Returns
    -------
    list of dict
        ``s_m``, ``x_m``, ``y_m``, ``angle_deg`` (+ = left), ``dwell_start_s``, ``turn_end_s``,
        ``dwell_end_s``, ``reached``.
    """
    return [{**{k: float(c[k]) for k in ("s_m", "x_m", "y_m", "angle_deg", "dwell_start_s", "turn_end_s",
                                         "dwell_end_s")}, "reached": bool(c["dwell_start_s"] <= t_end)}
            for c in corners]


def format_corners(corners: Sequence[dict]) -> list[str]:
    """The terminal lines of :func:`corner_summary`: one a corner, at most 6 and a count.

    Parameters
    ----------
    corners : sequence of dict
        :func:`corner_summary`.

    Returns
    -------
    list of str
    """
    lines = [f"corner           s {c['s_m']:.4f} m at ({c['x_m']:.4f}, {c['y_m']:.4f}) m  {c['angle_deg']:+.1f} deg  "
             f"dwell {c['dwell_start_s']:.2f} .. {c['dwell_end_s']:.2f} s" + ("" if c["reached"] else "  (not reached)")
             for c in corners[:6]]
    if len(corners) > 6:
        lines.append(f"corners          {len(corners) - 6} more in summary.json")
    return lines


def welding_rows(df: pd.DataFrame) -> np.ndarray:
    """Rows while the reference point moves: before the seam end (all rows without ``sensor.seam_end``).

    Parameters
    ----------
    df : pandas.DataFrame
        The run (columns ``time`` [s] and ``<instance>.<variable>``).

    Returns
    -------
    numpy.ndarray of bool
    """
    if "sensor.seam_end" not in df:
        return np.ones(len(df), bool)
    keep = ~df["sensor.seam_end"].astype(bool).to_numpy()
    return keep if keep.any() else np.ones(len(df), bool)


def settled(t: np.ndarray, d: np.ndarray, after: float = SETTLED_AFTER,
            band: tuple[float, float] = SETTLED_BAND) -> dict | None:
    """The value a signal settles to and the time from which it stays near it.

    The settled value is the median after ``after``; the settling time is the
    first time from which the signal stays within ``band`` of it to the end.

    Parameters
    ----------
    t : numpy.ndarray
        Times [s].
    d : numpy.ndarray
        The signal (|R-E| [m]).
    after : float
        The settled value is taken from here on [s].
    band : (float, float)
        Relative and absolute tolerance [-, unit of d].

    Returns
    -------
    dict or None
        ``{"value_m", "settling_time_s"}`` (``settling_time_s`` None: still outside the band at the
        end); None when the rows after ``after`` span less than :data:`SETTLED_WINDOW`.
    """
    late = _late(t, after)
    if late is None:
        return None
    value = float(np.median(d[late]))
    outside = np.abs(d - value) > band[0] * abs(value) + band[1]
    last = int(np.nonzero(outside)[0][-1]) if outside.any() else -1
    return {"value_m": value, "settling_time_s": float(t[last + 1]) if last + 1 < len(t) else None}


def _late(t: np.ndarray, after: float = SETTLED_AFTER) -> np.ndarray | None:
    """Rows after ``after``, or None when they span less than SETTLED_WINDOW (one sample is no maximum)."""
    late = t > after
    if not late.any() or t[-1] - t[late][0] < SETTLED_WINDOW - 1e-9:
        return None
    return late


def column_units(instances: dict, columns: Sequence[str]) -> dict:
    """The unit of every ``instance.variable`` column (``time``: s), for the sidecar of results.csv.

    Parameters
    ----------
    instances : dict of str to weldcosim.system.Instance
        The system's instances.
    columns : sequence of str
        ``time`` and ``instance.variable`` names.

    Returns
    -------
    dict of str to str
        Column -> unit (``""`` for none, e.g. a Boolean).
    """
    units = {}
    for c in columns:
        if c == "time":
            units[c] = "s"
            continue
        inst, _, var = c.partition(".")
        v = instances[inst].variables.get(var) if inst in instances else None
        units[c] = (unit_of(v) or "") if v is not None else ""
    return units


def wheel_speed_jumps(df: pd.DataFrame, curvature_jumps: Sequence[float] = (), after: float = SETTLED_AFTER,
                      guard: float = 0.03, from_rest: bool = False) -> float:
    """Largest change of a wheel speed between consecutive rows: a chatter measure.

    Parameters
    ----------
    df : pandas.DataFrame
        The run (columns ``time`` [s] and ``<instance>.<variable>``, SI units).
    curvature_jumps : sequence of float
        Times [s] at which the seam's curvature jumps: ``guard`` after each
        is left out (even the exact solution steps there, docs/model.md §8.3).
    after : float
        Only rows after this time count [s].
    guard : float
        Time left out after each curvature jump [s].
    from_rest : bool
        Count the first row's step from 0 (the wheels at rest before the start).

    Returns
    -------
    float
        [rad/s]; 0 when no row counts.
    """
    t = df["time"].to_numpy()
    if from_rest:
        t = np.concatenate([[-math.inf], t])
    keep = t[1:] > after
    for tj in curvature_jumps:
        keep &= ~((t[1:] >= tj - 1e-9) & (t[1:] <= tj + guard + 1e-9))
    worst = 0.0
    for col in ("platform_controller.omega_rW", "platform_controller.omega_lW"):
        if col in df and keep.any():
            w = df[col].to_numpy()
            worst = max(worst, float(np.abs(np.diff(np.concatenate([[0.0], w]) if from_rest else w))[keep].max()))
    return worst


_WHERE = {"ahead": "ahead of", "behind": "behind", "both": "ahead of and behind"}


def format_summary(name: str, s: dict) -> str:
    """A short table for the terminal.

    Parameters
    ----------
    name : str
        The scenario's name (the heading).
    s : dict
        A :func:`summarize` result.

    Returns
    -------
    str
        Lines without a trailing newline.
    """
    mm = lambda v: "-" if v is None else f"{1e3 * v:.3f} mm"
    lines = [f"== {name} =="]
    if "distance_R_E_m" in s:
        lines.append("|R-E|            " + "  ".join(f"{k}: {mm(v)}" for k, v in s["distance_R_E_m"].items()))
        late = s.get("distance_R_E_after_10s_m")
        if late:
            lines.append(f"|R-E| after 10 s max {mm(late['max'])}  rms {mm(late['rms'])}")
        st = s.get("distance_R_E_settled")
        if st and st["settling_time_s"] is not None:
            lines.append(f"|R-E| settled    {1e3 * st['value_m']:.4f} mm, within 10 % + 1 um of it from "
                         f"{st['settling_time_s']:.1f} s on")
        elif st:
            lines.append(f"|R-E| not settled: the median after 10 s is {1e3 * st['value_m']:.4f} mm, and |R-E| is "
                         f"not within 10 % + 1 um of it at the end")
    if "theta_2_deg" in s:
        lines.append(f"theta_2          {s['theta_2_deg']['min']:.2f} .. {s['theta_2_deg']['max']:.2f} deg"
                     f"   min |det J| {s.get('det_J_min_abs_m2', float('nan')):.3g} m2")
    if "joint_range_deg" in s:
        lines.append("joints           " + "  ".join(
            f"{k}: {v['min']:.1f} .. {v['max']:.1f}" + (f" (limits {v['limit_min']:.0f} .. {v['limit_max']:.0f})"
                                                        if "limit_min" in v and math.isfinite(v["limit_min"])
                                                        and math.isfinite(v["limit_max"]) else "")
            for k, v in s["joint_range_deg"].items()) + " deg")
    if "wheel_speed_rad_s" in s:
        w = s.get("wheel_speed_while_welding_rad_s") or s["wheel_speed_rad_s"]
        lines.append("wheel speeds     "
                     + "  ".join(f"{k}: {v['min']:.3f} .. {v['max']:.3f} rad/s" for k, v in w.items())
                     + ("  (while welding)" if "wheel_speed_while_welding_rad_s" in s else "")
                     + (f"  limit {s['wheel_speed_limit_rad_s']:g} rad/s" if "wheel_speed_limit_rad_s" in s else ""))
    if "wheel_clearance_to_seam" in s:
        c = s["wheel_clearance_to_seam"]
        lines.append("wheel clearance  " + "  ".join(f"{k}: {1e3 * v['min_m']:.1f} mm at {v['time_s']:.1f} s"
                                                     for k, v in c.items()))
        for x in s.get("seam_crossings", ()):
            lines.append(f"seam crossing    {x['wheel']} wheel {x['start_s']:.1f} .. {x['end_s']:.1f} s "
                         f"({x['duration_s']:.1f} s), {1e3 * x['depth_m']:.1f} mm deep"
                         + (f", {_WHERE[x['where']]} the torch" if "where" in x else ""))
        if s.get("wheel_crossed_seam"):
            lines.append("WARNING: a wheel crossed the seam (negative clearance): the platform drove over the "
                         "workpiece. The singularity-avoiding law controls only the distance to the wrist, not "
                         "the direction; mode = \"seam_standoff\" keeps the platform on its side (docs/model.md §6.5).")
    lines += format_corners(s.get("corners", ()))
    lines += format_measured(s)
    if "seam_end_reached" in s:
        lines.append(f"seam end reached {'yes' if s['seam_end_reached'] else 'NO'}")
    if "wall_time_s" in s:
        rate = s.get("macro_steps_per_s")
        lines.append(f"wall time        {s['wall_time_s']:.2f} s"
                     + (f"  ({s['macro_steps']} macro steps, {rate:.0f} steps/s)" if rate else ""))
    return "\n".join(lines)


def _polyline_distance(points: np.ndarray, path: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distance of each point to a polyline (its nearest vertex's two chords), and that vertex's index."""
    _, idx = cKDTree(path).query(points)
    best = np.hypot(*(points - path[idx]).T)
    for lo in (np.maximum(idx - 1, 0), np.minimum(idx, len(path) - 2)):
        a, b = path[lo], path[lo + 1]
        ab = b - a
        den = np.einsum("ij,ij->i", ab, ab)
        u = np.clip(np.einsum("ij,ij->i", points - a, ab) / np.where(den > 0, den, 1.0), 0.0, 1.0)
        best = np.minimum(best, np.hypot(*(points - (a + u[:, None] * ab)).T))
    return best, idx


def torch_to_points(df: pd.DataFrame, points: Any, after: float = SETTLED_AFTER,
                    end_reached: bool = True) -> dict | None:
    """How far the torch's path passes from measured seam points (docs/model.md §7.3).

    |R-E| compares the torch with the fitted seam; this compares it with what was measured.
    Each point is measured to the torch path (the polyline of the recorded x_E, y_E); a point
    counts when the torch is nearest to it after ``after`` (the start allowance), so the points
    the torch passed while the start error decayed, and those it never reached, are left out.

    Parameters
    ----------
    df : pandas.DataFrame
        The run (needs ``time``, ``plant.x_E``, ``plant.y_E``).
    points : array_like or None
        Measured points, shape (n, 2) [m].
    after : float
        Start allowance [s].
    end_reached : bool
        Whether the torch reached the seam end (else points nearest to the last row are beyond it).

    Returns
    -------
    dict or None
        ``max_m``, ``rms_m``, ``points`` (counted), ``time_s`` (when the torch passed the farthest
        point), ``x_m``, ``y_m`` (that point); None without points, torch columns or counted points.
    """
    if points is None or not {"plant.x_E", "plant.y_E"} <= set(df.columns) or len(df) < 2:
        return None
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    path = np.column_stack([df["plant.x_E"].to_numpy(), df["plant.y_E"].to_numpy()])
    t = df["time"].to_numpy()
    d, idx = _polyline_distance(pts, path)
    # a point nearest to the last row lies beyond where the torch got to, unless it is the seam end
    keep = (t[idx] > after) & ((idx < len(path) - 1) | end_reached) & np.isfinite(d)
    if not keep.any():
        return None
    dk = d[keep]
    i = int(np.argmax(dk))
    return {"max_m": float(dk[i]), "rms_m": float(np.sqrt(np.mean(dk ** 2))), "points": int(keep.sum()),
            "time_s": float(t[idx[keep][i]]), "x_m": float(pts[keep][i, 0]), "y_m": float(pts[keep][i, 1])}


def measured_summary(df: pd.DataFrame, context: ReportContext) -> dict:
    """The summary's figures for a measured seam: the torch against the measured points.

    Parameters
    ----------
    df : pandas.DataFrame
        The run.
    context : ReportContext
        Its ``points`` (none: no figures) and ``quality.settle_s`` (the start allowance).

    Returns
    -------
    dict
        ``torch_to_measured_m`` (:func:`torch_to_points`) and ``torch_to_measured_max_m``, or {}.
    """
    after = context.quality.settle_s if context.quality is not None else SETTLED_AFTER
    end = bool(df["sensor.seam_end"].iloc[-1]) if "sensor.seam_end" in df else not context.short
    m = torch_to_points(df, context.points, after, end)
    if m is None:
        return {}
    return {"torch_to_measured_m": {**m, "after_s": after}, "torch_to_measured_max_m": m["max_m"]}


def format_measured(s: dict) -> list[str]:
    """The summary's lines on a measured seam: the fit to the points and the torch against them.

    Parameters
    ----------
    s : dict
        A summary (:func:`summarize`, with the runner's ``seam_fit``).

    Returns
    -------
    list of str
    """
    lines = []
    fit = s.get("seam_fit")
    if fit and "max_deviation_m" in fit:
        corners = fit.get("corners") or []
        lines.append(f"seam fit         {fit.get('points', '?')} points, farthest {1e3 * fit['max_deviation_m']:.3f} mm"
                     + (f" (tolerance {1e3 * fit['tolerance_m']:g} mm{'' if fit.get('tolerance_met', True) else ', NOT met'})"
                        if "tolerance_m" in fit else "")
                     + (f", {len(corners)} corner(s): " + ", ".join(f"{c['angle_deg']:+.1f} deg" for c in corners)
                        if corners else ""))
        if fit.get("note"):
            lines.append(f"                 {fit['note']}")
    m = s.get("torch_to_measured_m")
    if m:
        lines.append(f"torch to points  max {1e3 * m['max_m']:.3f} mm at {m['time_s']:.1f} s  rms {1e3 * m['rms_m']:.3f} mm"
                     f"  ({m['points']} measured points passed after {m['after_s']:g} s)")
    return lines
