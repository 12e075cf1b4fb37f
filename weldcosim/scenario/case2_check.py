"""The pre-run check of the platform's path: refuse a singularity_avoidance or seam_standoff run whose
wheels are predicted across the seam or nearer it than the clearance asked, or whose joints are predicted
beyond the verdict's limits (docs/model.md §6.9)."""
from __future__ import annotations

import functools
import math
from typing import TYPE_CHECKING

from .. import contract
from ..laws import case2_path, placement
from ..laws.parameters import SIDES, check_platform_controller
from ..laws.seam import Seam
from ..verdict import QUALITY_DEFAULTS
from .errors import ScenarioError

if TYPE_CHECKING:
    from .loading import Scenario

__all__ = ["check_case2_path"]

MODE_KEY = "components.platform_controller.parameters.mode"


@functools.lru_cache(maxsize=64)
def _predicted(seam_json: str, reference: tuple[float, float, float, float], t_end: float,
               start: tuple[float, float, float, float], params: tuple, side: float,
               mode: str = "singularity_avoidance") -> case2_path.Prediction:
    # cached by its arguments: a scenario loaded again with other run settings predicts once
    s_0, v_weld, omega_dwell, settle = reference
    p = dict(params)
    derived = check_platform_controller(p) if mode == "seam_standoff" else None    # its plan (cached)
    return case2_path.predict(Seam.from_json(seam_json), s_0, v_weld, omega_dwell, settle, t_end, start,
                              p, side, mode, derived)


def _standoff_works(seam_json: str, side: str, p: dict) -> str:
    """What to suggest: seam_standoff on this side or the other, if its placement check passes."""
    for s, d in ((side, p["standoff"] if side == p["side"] else None), ("left" if side == "right" else "right", None)):
        d = d if d is not None else placement.SUGGESTED_STANDOFF[s]
        try:
            placement.check(seam_json, s, d, p["l_1"], p["l_2"], p["l_3"], p["b"], p["wheel_clearance"],
                            placement.slope_max(p["v_turn_max"]))
        except placement.PlacementError:
            continue
        extra = "" if s == p["side"] else f', side = "{s}" with standoff = {d:g}'
        return f'set {MODE_KEY} = "seam_standoff"{extra} (its placement along the whole seam keeps the wheels off)'
    return ('no seam_standoff placement keeps the wheels off this seam either: weld it in parts, or with the '
            'platform moved between them')


def check_case2_path(sc: "Scenario") -> None:
    """Refuse a ``singularity_avoidance`` or ``seam_standoff`` scenario whose predicted run fails the verdict's
    wheel or joint items.

    Skipped for a replacement platform controller and for a scenario that demonstrates a failure
    (``quality.expect = "fail"``).

    Parameters
    ----------
    sc : Scenario
        The assembled scenario.

    Raises
    ------
    ScenarioError
        Naming the time, the seam position (s, x, y), the wheel or joint, and a mode that works.
    """
    comp = sc.components["platform_controller"]
    if comp.fmu is not None or comp.shipped != "platform_controller":
        return
    p = {**contract.ROLES["platform_controller"].defaults(), **sc.parameters("platform_controller")}
    if p["mode"] not in ("singularity_avoidance", "seam_standoff"):
        return
    q = sc.quality
    if (q.expect if q is not None else QUALITY_DEFAULTS["expect"]) == "fail":
        return
    # the wheels' least distance on the platform's side: the verdict's where the scenario sets it, else at
    # least the platform's own wheel_clearance (30 mm, issue 16), which seam_standoff keeps (docs/model.md §6.9)
    need = (q.wheel_clearance_min_m if "wheel_clearance_min_m" in (sc.data.get("quality") or {}) else
            max(QUALITY_DEFAULTS["wheel_clearance_min_m"], p["wheel_clearance"]))
    lim1 = q.theta_1_limits_deg if q is not None else tuple(QUALITY_DEFAULTS["theta_1_limits_deg"])
    lim3 = q.theta_3_limits_deg if q is not None else tuple(QUALITY_DEFAULTS["theta_3_limits_deg"])
    band = q.theta_2_band_deg if q is not None else tuple(QUALITY_DEFAULTS["theta_2_band_deg"])
    ps = {**contract.ROLES["sensor"].defaults(), **sc.parameters("sensor")}
    pp = {**contract.ROLES["plant"].defaults(), **sc.parameters("plant")}
    seam_json = sc.seam.to_json()
    # seam_standoff's law reads its plan, derived from every parameter (the strings too: side, the seam)
    # but not the coupling (no law it runs reads it): a scenario loaded under both schemes predicts once
    params = tuple(sorted((k, "gauss-seidel" if k == "coupling" else v) for k, v in p.items()
                          if isinstance(v, (int, float, str))
                          and (not isinstance(v, bool) or p["mode"] == "seam_standoff")))
    pred = _predicted(seam_json, (ps["s_0"], ps["v_weld"], ps["omega_dwell"], ps["dwell_settle"]), sc.stop,
                      (pp["x_P0"], pp["y_P0"], pp["phi_P0"], pp["theta_1_0"]), params, SIDES.get(p["side"], -1.0),
                      p["mode"])
    th1 = tuple(math.degrees(a) for a in pred.theta_1)
    th2 = tuple(math.degrees(a) for a in pred.theta_2)
    th3 = tuple(math.degrees(a) for a in pred.theta_3)
    where = (f"at t = {pred.t:.1f} s the {pred.wheel} wheel is {1e3 * abs(pred.clearance):.0f} mm "
             f"{'across' if pred.clearance < 0.0 else 'from'} the seam, nearest s = {pred.s:.3f} m "
             f"(x = {pred.x:.3f} m, y = {pred.y:.3f} m)")
    if pred.unreachable_t is not None:
        what = (f"at t = {pred.unreachable_t:.1f} s the torch is beyond the arm's reach; the least wheel clearance "
                f"until then: {where}")
    elif pred.clearance < need:
        what = (f"{where}; the check needs {1e3 * need:g} mm on the platform's side (quality.wheel_clearance_min_m, "
                f"by default components.platform_controller.parameters.wheel_clearance)")
    elif not (lim1[0] <= th1[0] and th1[1] <= lim1[1]):
        what = (f"joint 1 winds to {th1[0] if th1[0] < lim1[0] else th1[1]:.0f} deg, beyond the limits "
                f"{lim1[0]:g}..{lim1[1]:g} deg (quality.theta_1_limits_deg); the least wheel clearance: {where}")
    elif not (lim3[0] <= th3[0] and th3[1] <= lim3[1]):
        # the torch keeps its angle to the seam tangent, so joint 3 takes the turn the platform does not
        what = (f"joint 3 winds to {th3[0] if th3[0] < lim3[0] else th3[1]:.0f} deg, beyond the limits "
                f"{lim3[0]:g}..{lim3[1]:g} deg (quality.theta_3_limits_deg); the least wheel clearance: {where}")
    elif not (band[0] <= th2[0] and th2[1] <= band[1]):
        what = (f"theta_2 reaches {th2[0]:.0f}..{th2[1]:.0f} deg, outside {band[0]:g}..{band[1]:g} deg "
                f"(quality.theta_2_band_deg); the least wheel clearance: {where}")
    else:
        return
    if p["mode"] == "seam_standoff":
        other = "left" if p["side"] == "right" else "right"
        d = placement.SUGGESTED_STANDOFF[other]
        try:
            placement.check(seam_json, other, d, p["l_1"], p["l_2"], p["l_3"], p["b"], p["wheel_clearance"],
                            placement.slope_max(p["v_turn_max"]), (p["theta_1_verdict_min"], p["theta_1_verdict_max"]))
            hint = (f'try side = "{other}" with standoff = {d:g}, which has a plan (validate predicts it the '
                    f'same way)')
        except placement.PlacementError:
            hint = f'side = "{other}" has no plan either: weld this seam in parts, or with the platform moved between them'
        raise ScenarioError(
            f"{sc.path}: {MODE_KEY} = \"seam_standoff\": the platform following its planned placement at its "
            f"bounded speed and yaw rate, predicted over this seam (docs/model.md §6.9), {what}; {hint}; or set "
            f"quality.expect = \"fail\" to run it as a demonstration of the limit")
    raise ScenarioError(
        f"{sc.path}: {MODE_KEY} = \"singularity_avoidance\": the Case 2 law keeps only the distance to the "
        f"wrist, not its direction, and predicted over this seam (docs/model.md §6.9) {what}; "
        f"{_standoff_works(seam_json, p['side'], p)}; or set quality.expect = \"fail\" to run it as a "
        f"demonstration of the limit")
