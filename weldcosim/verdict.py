"""The weld verdict: did a run stay within the scenario's ``[quality]`` tolerances?

A run can complete (reach its stop time) and still be a defective weld: a
tight corner leaves a lateral error, a turn takes θ2 out of its safe band,
the arm flips to the other elbow branch, a wheel rolls across the seam.  The
verdict measures each tolerance on the recorded results, with the worst value
and when it happened; the command line exits 3 when a completed run is out
of tolerance.  The defaults are written once, in :data:`QUALITY_DEFAULTS`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from .results import (SEAM_END_TOLERANCE, SETTLED_AFTER, ReportContext, torch_to_points, tracking_distance,
                      wheel_clearances)

if TYPE_CHECKING:
    import pandas as pd


__all__ = ["QUALITY_DEFAULTS", "QUALITY_KEYS", "SINGULARITY_MARGIN_DEG", "Quality", "judge",
           "format_verdict", "settling_allowance", "measured_items", "VERDICT_STATUSES"]

VERDICT_STATUSES = ("PASS", "FAIL", "NOT JUDGED")
"""What a verdict can say: a good weld, a defective (or incomplete) one, a run too short to be a weld."""

QUALITY_DEFAULTS: dict[str, Any] = {
    "settle_s": SETTLED_AFTER,                 # s: tracking tolerances apply after this
    "tracking_error_max_m": 0.0005,            # |R - E| after settling
    "lateral_error_max_m": 0.0005,             # |e_2| after settling
    "torch_angle_error_max_deg": 1.0,          # |e_3| after settling
    "theta_1_limits_deg": [-170.0, 170.0],     # joint limits, the whole run
    "theta_2_band_deg": [30.0, 150.0],         # away from the stretched and folded singularities
    "theta_3_limits_deg": [-170.0, 170.0],
    "wheel_clearance_min_m": 0.0,              # no wheel across the seam line
    "expect": "pass",                          # "fail": the scenario demonstrates a failure
}
"""The ``[quality]`` keys and their defaults (lengths in m, angles in deg)."""
QUALITY_KEYS = tuple(QUALITY_DEFAULTS)
"""The keys a ``[quality]`` table may have."""
SINGULARITY_MARGIN_DEG = 5.0
"""A start with θ2 closer than this to 0 or 180 deg is refused [deg]."""


@dataclass
class Quality:
    """The tolerances of a scenario (see :data:`QUALITY_DEFAULTS` for each field's meaning and unit)."""
    settle_s: float
    tracking_error_max_m: float
    lateral_error_max_m: float
    torch_angle_error_max_deg: float
    theta_1_limits_deg: tuple[float, float]
    theta_2_band_deg: tuple[float, float]
    theta_3_limits_deg: tuple[float, float]
    wheel_clearance_min_m: float
    expect: str

    def as_dict(self) -> dict:
        """The tolerances as a JSON-ready dict.

        Returns
        -------
        dict
        """
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in self.__dict__.items()}


def _worst(t: np.ndarray, excess: np.ndarray, values: np.ndarray) -> tuple[float, float]:
    excess = np.where(np.isfinite(excess), excess, np.inf)      # a NaN is the worst value there is
    i = int(np.argmax(excess))
    return float(values[i]), float(t[i])


def settling_allowance(t: np.ndarray, start_error: float, rate: float) -> np.ndarray:
    """How far an error may exceed its tolerance while the tracking law removes the start error.

    docs/model.md §4.5: the law takes e_1 down at k_1 and e_3 at k_3, and moves e_2 only
    through the e_3 transient, so a start error may decay no slower than ``|start_error| ·
    exp(−min(k_1, k_3) t)``; a lasting lateral offset (the weak mode, §4.3) is not allowed for.

    Parameters
    ----------
    t : numpy.ndarray
        Time since the start [s].
    start_error : float
        The error in the first row (its unit).
    rate : float
        min(k_1, k_3) [1/s].

    Returns
    -------
    numpy.ndarray
        The allowance in the unit of ``start_error``, per row.
    """
    return abs(start_error) * np.exp(-rate * np.asarray(t, dtype=float))


def judge(df: "pd.DataFrame", quality: Quality, context: ReportContext | None = None,
          completed: bool = True) -> dict:
    """Measure every tolerance on a run's results.

    The tracking tolerances apply from the start: before ``settle_s`` each may be exceeded by
    the start error decaying at the law's slower gain (:func:`settling_allowance`), after it
    not at all.  A run that stopped early, or that was to reach the seam end and did not,
    fails; a run deliberately stopped before the seam end (``context.short``) is not judged.

    Parameters
    ----------
    df : pandas.DataFrame
        The run (columns ``time`` [s] and ``<instance>.<variable>``, SI units).
    quality : Quality
        The tolerances.
    context : ReportContext, optional
        The seam, side, half track, wheel-speed limit, stop time and gains
        (:meth:`ReportContext.from_scenario`).
    completed : bool
        Whether the run reached its stop time.

    Returns
    -------
    dict
        ``{"status": "PASS"|"FAIL"|"NOT JUDGED", "passed": bool, "judged": bool,
        "expected": "pass"|"fail", "as_expected": bool or None (not judged), "failed": [names],
        "items": [{"name", "limit", "worst", "time_s", "unit", "ok"}, ...]}``; an item whose
        columns are missing is left out.
    """
    ctx = context or ReportContext(quality=quality)
    t = df["time"].to_numpy()
    early = t < quality.settle_s
    rate = min(ctx.gains)
    items = []

    def add(name: str, limit: Any, worst: float, when: float, unit: str, ok: bool, **extra: Any) -> None:
        items.append({"name": name, "limit": limit, "worst": worst, "time_s": when, "unit": unit, "ok": bool(ok),
                      **extra})

    # each measure in a function of its own: its full-length temporaries are freed when it returns, so the
    # verdict holds a few columns of the run at a time (its peak memory, 280 s recorded every step)
    def tracking(name: str, values: np.ndarray, limit: float, unit: str) -> None:
        since = t - t[0]
        allowed = limit + np.where(early, settling_allowance(since, values[0], rate), 0.0)
        excess = values - allowed
        w, when = _worst(t, excess, values)
        i = int(np.argmin(np.abs(t - when)))
        add(name, limit, w, when, unit, np.isfinite(values).all() and excess.max() <= 0,
            allowed=float(allowed[i]))

    if {"sensor.x_R", "plant.x_E"} <= set(df.columns):
        tracking("tracking_error_m", tracking_distance(df), quality.tracking_error_max_m, "m")
    if "sensor.e_2" in df:
        tracking("lateral_error_m", np.abs(df["sensor.e_2"].to_numpy()), quality.lateral_error_max_m, "m")
    if "sensor.e_3" in df:
        tracking("torch_angle_error_deg", np.degrees(np.abs(df["sensor.e_3"].to_numpy())),
                 quality.torch_angle_error_max_deg, "deg")
    limits = ctx.joint_limits_deg() if ctx.quality is quality else ReportContext(
        quality=quality, plant_limits_deg=ctx.plant_limits_deg).joint_limits_deg()

    def joint(j: int) -> None:
        th = np.degrees(df[f"plant.theta_{j}"].to_numpy())
        lo, hi = limits[f"theta_{j}"]
        excess = np.maximum(lo - th, th - hi)
        w, when = _worst(t, excess, th)
        add(f"theta_{j}_deg", [lo, hi], w, when, "deg", np.isfinite(th).all() and excess.max() <= 0)

    def wheel_speed(wheels: list[str], limit: float) -> None:
        w_abs = np.abs(df[wheels[0]].to_numpy())
        for c in wheels[1:]:          # the larger of the two, without a stacked copy of both
            w_abs = np.maximum(w_abs, np.abs(df[c].to_numpy()))
        w, when = _worst(t, w_abs, w_abs)
        add("wheel_speed_rad_s", limit, w, when, "rad/s", np.isfinite(w_abs).all() and w <= limit)

    def wheel_clearance() -> None:
        wheels_c = wheel_clearances(df, ctx)
        if wheels_c is None:
            return
        clear = np.minimum(wheels_c["right"][0], wheels_c["left"][0])
        del wheels_c          # four columns of the run, freed before _worst's temporaries
        w, when = _worst(t, -clear, clear)
        add("wheel_clearance_m", quality.wheel_clearance_min_m, w, when, "m", w >= quality.wheel_clearance_min_m)

    for j in (1, 2, 3):
        if f"plant.theta_{j}" in df:
            joint(j)
    if "plant.theta_2" in df:
        th2 = df["plant.theta_2"].to_numpy()
        flip = np.flatnonzero(np.sign(th2) != np.sign(th2[0]))
        add("elbow_branch", "theta_2 keeps its start sign", float(np.degrees(th2[flip[0]])) if flip.size else
            float(np.degrees(th2[0])), float(t[flip[0]]) if flip.size else float(t[0]), "deg", flip.size == 0)
    wheels = [c for c in ("platform_controller.omega_rW", "platform_controller.omega_lW") if c in df]
    if wheels and ctx.omega_W_max is not None:
        wheel_speed(wheels, ctx.omega_W_max)
    wheel_clearance()
    add("run_completed", "reaches its stop time", float(t[-1]), float(t[-1]), "s", completed)
    if ctx.seam is not None and "sensor.s_R" in df and not ctx.short:
        s_end = float(df["sensor.s_R"].iloc[-1])
        add("seam_end_reached", ctx.seam.length, s_end, float(t[-1]), "m",
            s_end >= ctx.seam.length - SEAM_END_TOLERANCE)
    items += measured_items(df, quality, ctx)
    failed = [it["name"] for it in items if not it["ok"]]
    judged = bool(failed) or not ctx.short        # a defect in a short run is still a defect
    passed = judged and not failed
    status = "PASS" if passed else "FAIL" if judged else "NOT JUDGED"
    out = {"status": status, "passed": passed, "judged": judged, "expected": quality.expect,
           "as_expected": (passed == (quality.expect == "pass")) if judged else None,
           "failed": failed, "items": items}
    if not judged:
        out["note"] = (f"the run stops at {ctx.stop_s:g} s, before the reference reaches the seam end at "
                       f"{ctx.seam_end_s:g} s: too short to judge the weld")
    return out


def measured_items(df: "pd.DataFrame", quality: Quality, context: ReportContext) -> list[dict]:
    """The verdict on a measured seam: the torch against the measured points, not only the fit.

    |R-E| and e_2 compare the torch with the fitted seam; a fit that strays from the points
    would pass them. So the distance from each measured point to the torch path, for the points
    the torch passes after ``settle_s`` (:func:`~weldcosim.results.torch_to_points`), must stay
    within the lateral tolerance (docs/model.md §7.3).

    Parameters
    ----------
    df : pandas.DataFrame
        The run.
    quality : Quality
        The tolerances (``settle_s``, ``lateral_error_max_m``).
    context : ReportContext
        Its measured ``points`` (none: no item).

    Returns
    -------
    list of dict
        One item ``torch_to_measured_m``, or none.
    """
    end = bool(df["sensor.seam_end"].iloc[-1]) if "sensor.seam_end" in df else not context.short
    m = torch_to_points(df, context.points, quality.settle_s, end)
    if m is None:
        return []
    ok = m["max_m"] <= quality.lateral_error_max_m
    return [{"name": "torch_to_measured_m", "limit": quality.lateral_error_max_m, "worst": m["max_m"],
             "time_s": m["time_s"], "unit": "m", "ok": bool(ok), "points": m["points"]}]


def format_verdict(v: dict) -> str:
    """The verdict's lines for the terminal: PASS, or FAIL and each failed item.

    Parameters
    ----------
    v : dict
        A :func:`judge` result.

    Returns
    -------
    str
        Lines without a trailing newline.
    """
    def show(it: dict) -> str:
        scale, unit = (1e3, "mm") if it["unit"] == "m" else (1.0, it["unit"])
        lim = it["limit"]
        lim_s = (f"{scale * lim:g} {unit}" if isinstance(lim, (int, float)) else
                 f"[{lim[0]:g}, {lim[1]:g}] {unit}" if isinstance(lim, list) else str(lim))
        if it.get("allowed", lim) > lim:       # before settle_s: the start error's allowance
            lim_s += f", {scale * it['allowed']:.3f} {unit} allowed then while the start error decays"
        return f"  {it['name']:24s} worst {scale * it['worst']:.3f} {unit} at {it['time_s']:.2f} s (limit {lim_s})"
    if v.get("status") == "NOT JUDGED":
        return f"verdict          NOT JUDGED ({v['note']})"
    if v["passed"]:
        line = "verdict          PASS"
        if v["expected"] == "fail":
            line += "  (UNEXPECTED: this scenario is meant to demonstrate a failure)"
        return line
    lines = ["verdict          FAIL" + ("  (expected: this scenario demonstrates a failure)"
                                        if v["expected"] == "fail" else "")]
    lines += [show(it) for it in v["items"] if not it["ok"]]
    return "\n".join(lines)
