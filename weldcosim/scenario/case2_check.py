"""The pre-run check of the platform's path: refuse a singularity_avoidance or seam_standoff run whose
wheels are predicted across the seam or nearer it than the clearance asked, or whose joints are predicted
beyond the verdict's limits (docs/model.md §6.9)."""
from __future__ import annotations

import functools
import importlib
import math
from typing import TYPE_CHECKING

from .. import compiled, contract
from ..laws import arm, case2_path, placement
from ..laws.parameters import SIDES, ParameterError, check_platform_controller
from ..laws.seam import Seam
from ..verdict import QUALITY_DEFAULTS
from .errors import ScenarioError
from .start import start_on_side

if TYPE_CHECKING:
    from .loading import Scenario

__all__ = ["check_case2_path", "checked_placement_refusal"]

MODE_KEY = "components.platform_controller.parameters.mode"

THETA_2_MARGIN_DEG = 1.0
"""deg: the predicted theta_2 must stay this far inside the verdict's band: the prediction ran up to 0.4 deg
short of the closed loop (unseen boxes s22, s28 under Jacobi at 20 ms: predicted 149.8 and 149.7 deg, welded
150.1 deg; docs/model.md §6.9)."""


@functools.lru_cache(maxsize=64)
def _predicted(seam_json: str, reference: tuple[float, float, float, float], t_end: float,
               start: tuple[float, float, float, float], params: tuple, side: float,
               mode: str = "singularity_avoidance") -> case2_path.Prediction:
    # cached by its arguments: a scenario loaded again with other run settings predicts once
    s_0, v_weld, omega_dwell, settle = reference
    p = dict(params)
    derived = check_platform_controller(p) if mode == "seam_standoff" else None    # its plan (cached)
    # with the compiled laws where there are (bit-identical, the seam index ~10x faster)
    package = compiled.laws(mode)
    if package is None:
        return case2_path.predict(Seam.from_json(seam_json), s_0, v_weld, omega_dwell, settle, t_end, start,
                                  p, side, mode, derived)
    seam, derived = compiled.taken_in(package, seam_json, derived)
    return importlib.import_module(f"{package.__name__}.case2_path").predict(
        seam, s_0, v_weld, omega_dwell, settle, t_end, start, p, side, mode, derived)


def _prediction(sc: "Scenario", p: dict, start: tuple[float, float, float, float] | None = None
                ) -> case2_path.Prediction:
    """The run of ``sc`` with the platform controller's parameters ``p`` predicted (from ``start``, by default
    the scenario's)."""
    ps = {**contract.ROLES["sensor"].defaults(), **sc.parameters("sensor")}
    if start is None:
        pp = {**contract.ROLES["plant"].defaults(), **sc.parameters("plant")}
        start = (pp["x_P0"], pp["y_P0"], pp["phi_P0"], pp["theta_1_0"])
    # seam_standoff's law reads its plan, derived from every parameter (the strings too: side, the seam)
    # but not the coupling (no law it runs reads it): a scenario loaded under both schemes predicts once
    params = tuple(sorted((k, "gauss-seidel" if k == "coupling" else v) for k, v in p.items()
                          if isinstance(v, (int, float, str))
                          and (not isinstance(v, bool) or p["mode"] == "seam_standoff")))
    return _predicted(sc.seam.to_json(), (ps["s_0"], ps["v_weld"], ps["omega_dwell"], ps["dwell_settle"]), sc.stop,
                      start, params, SIDES.get(p["side"], -1.0), p["mode"])


def _failure(sc: "Scenario", p: dict, pred: case2_path.Prediction) -> str | None:
    """What of the verdict's wheel and joint items the prediction fails, in words; None where it passes."""
    q = sc.quality
    # the wheels' least distance on the platform's side: the verdict's where the scenario sets it, else at
    # least the platform's own wheel_clearance (30 mm, issue 16), which seam_standoff keeps (docs/model.md §6.9)
    need = (q.wheel_clearance_min_m if "wheel_clearance_min_m" in (sc.data.get("quality") or {}) else
            max(QUALITY_DEFAULTS["wheel_clearance_min_m"], p["wheel_clearance"]))
    lim1 = q.theta_1_limits_deg if q is not None else tuple(QUALITY_DEFAULTS["theta_1_limits_deg"])
    lim3 = q.theta_3_limits_deg if q is not None else tuple(QUALITY_DEFAULTS["theta_3_limits_deg"])
    band = q.theta_2_band_deg if q is not None else tuple(QUALITY_DEFAULTS["theta_2_band_deg"])
    th1 = tuple(math.degrees(a) for a in pred.theta_1)
    th2 = tuple(math.degrees(a) for a in pred.theta_2)
    th3 = tuple(math.degrees(a) for a in pred.theta_3)
    where = (f"at t = {pred.t:.1f} s the {pred.wheel} wheel is {1e3 * abs(pred.clearance):.0f} mm "
             f"{'across' if pred.clearance < 0.0 else 'from'} the seam, nearest s = {pred.s:.3f} m "
             f"(x = {pred.x:.3f} m, y = {pred.y:.3f} m)")
    if pred.unreachable_t is not None:
        return (f"at t = {pred.unreachable_t:.1f} s the torch is beyond the arm's reach; the least wheel clearance "
                f"until then: {where}")
    if pred.clearance < need:
        return (f"{where}; the check needs {1e3 * need:g} mm on the platform's side (quality.wheel_clearance_min_m, "
                f"by default components.platform_controller.parameters.wheel_clearance)")
    if not (lim1[0] <= th1[0] and th1[1] <= lim1[1]):
        return (f"joint 1 winds to {th1[0] if th1[0] < lim1[0] else th1[1]:.0f} deg, beyond the limits "
                f"{lim1[0]:g}..{lim1[1]:g} deg (quality.theta_1_limits_deg); the least wheel clearance: {where}")
    if not (lim3[0] <= th3[0] and th3[1] <= lim3[1]):
        # the torch keeps its angle to the seam tangent, so joint 3 takes the turn the platform does not
        return (f"joint 3 winds to {th3[0] if th3[0] < lim3[0] else th3[1]:.0f} deg, beyond the limits "
                f"{lim3[0]:g}..{lim3[1]:g} deg (quality.theta_3_limits_deg); the least wheel clearance: {where}")
    m = THETA_2_MARGIN_DEG
    if not (band[0] + m <= th2[0] and th2[1] <= band[1] - m):
        outside = not (band[0] <= th2[0] and th2[1] <= band[1])
        return (f"theta_2 reaches {th2[0]:.{0 if outside else 1}f}..{th2[1]:.{0 if outside else 1}f} deg, "
                f"{'outside' if outside else f'within {m:g} deg of'} {band[0]:g}..{band[1]:g} deg "
                f"(quality.theta_2_band_deg{'' if outside else ', less the prediction margin'}); the least "
                f"wheel clearance: {where}")
    return None


def _alternative(sc: "Scenario", p: dict, changes: list[dict]) -> tuple[dict | None, list[str]]:
    """The first of ``changes`` to the platform controller's parameters ``p`` with which seam_standoff has a
    plan (the platform controller's own check, docs/model.md §6.8) and its run, from a start on its side
    (:func:`~weldcosim.scenario.start.start_on_side`), is predicted to pass (§6.9); and for each change tried
    before it (all, where none works), why not, in words.  Used by every refusal of the loader that suggests
    what works, so that it suggests only what its own prediction accepts."""
    why = []
    for change in changes:
        q = {**p, **change, "mode": "seam_standoff"}
        if not _has_plan(q):
            why.append(f"{_described(change, p)}: no plan")
            continue
        try:
            start = start_on_side(sc, q["side"])
        except arm.UnreachableError:
            why.append(f"{_described(change, p)}: the arm cannot hold the torch from that side at the start")
            continue
        failed = _failure(sc, q, _prediction(sc, q, start))
        if failed is None:
            return change, why
        why.append(f"{_described(change, p)}: a plan, but its run is predicted to fail ({failed.split('; ')[0]})")
    return None, why


def _has_plan(q: dict) -> bool:
    """Whether the platform controller's own check (its plan, docs/model.md §6.8) passes with parameters ``q``."""
    try:
        check_platform_controller(q)
    except ParameterError:
        return False
    return True


def _described(change: dict, p: dict) -> str:
    """The change in words, without the phrase ``side = "..." with standoff = ...`` that a working suggestion
    uses (benchmarks read it as one)."""
    if "side" in change and change["side"] != p["side"]:
        return f"the {change['side']} side (standoff {change['standoff']:g} m)"
    if "v_turn_max" in change:
        return f"v_turn_max = {change['v_turn_max']:g} m/s"
    return f"this side ({p['side']}, standoff {change.get('standoff', p['standoff']):g} m)"


def _faster(p: dict) -> dict:
    """The change to a faster platform on this side that a refusal tries (``placement.faster_v_turn_max``)."""
    return {"v_turn_max": placement.faster_v_turn_max(p["v_turn_max"])}


def _other_side(p: dict) -> dict:
    other = "left" if p["side"] == "right" else "right"
    return {"side": other, "standoff": placement.suggested_standoff(other, p["l_1"], p["l_2"], p["l_3"])}


def checked_placement_refusal(sc: "Scenario", exc: ParameterError) -> str:
    """The platform controller's refusal for want of a placement (``exc``, from ``placement.check``), its
    suggestion kept where the loader's prediction of the run accepts it, else replaced by the next that it
    does accept (the other side, then a faster v_turn_max on this side), else by what was tried and why not
    (docs/model.md §6.9).

    Parameters
    ----------
    sc : Scenario
        The assembled scenario.
    exc : ParameterError
        The platform controller's refusal (its ``placement`` set).

    Returns
    -------
    str
        The refusal's message.
    """
    pe = exc.placement
    if pe is None or pe.suggestion is None or pe.hint is None:
        return str(exc)
    p = {**contract.ROLES["platform_controller"].defaults(), **sc.parameters("platform_controller")}
    changes = [pe.suggestion]
    if "side" in pe.suggestion:
        changes.append(_faster(p))
    found, why = _alternative(sc, p, changes)
    if found == pe.suggestion:
        return str(exc)
    if found is not None:
        hint = (f"{'; '.join(why)}; v_turn_max = {found['v_turn_max']:g} m/s works on this side (its plan, and its "
                f"run predicted, docs/model.md §6.9)")
    else:
        hint = (f"{'; '.join(why)} (docs/model.md §6.9): no side verified: weld this seam in parts, or with the "
                f"platform moved between them")
    return str(exc).replace(pe.hint, hint)


def check_case2_path(sc: "Scenario") -> None:
    """Refuse a ``singularity_avoidance`` or ``seam_standoff`` scenario whose predicted run fails the verdict's
    wheel or joint items.

    Skipped for a replacement platform controller and for a scenario that demonstrates a failure
    (``quality.expect = "fail"``).  The refusal suggests a mode or side only where its own prediction of
    that run passes (:func:`_alternative`), else says what was tried and why not.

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
    what = _failure(sc, p, _prediction(sc, p))
    if what is None:
        return
    if p["mode"] == "seam_standoff":
        other = _other_side(p)
        # the other side, else this side with a faster platform (its placement lags less: docs/model.md §6.9)
        found, why = _alternative(sc, p, [other, _faster(p)])
        if found == other:
            hint = (f'side = "{other["side"]}" with standoff = {other["standoff"]:g} works (its plan, and its run '
                    f'predicted from a start on that side)')
        elif found is not None:
            hint = (f"{'; '.join(why)}; v_turn_max = {found['v_turn_max']:g} m/s works on this side (its plan, and "
                    f"its run predicted, docs/model.md §6.9)")
        else:
            hint = f"{'; '.join(why)}: weld this seam in parts, or with the platform moved between them"
        raise ScenarioError(
            f"{sc.path}: {MODE_KEY} = \"seam_standoff\": the platform following its planned placement at its "
            f"bounded speed and yaw rate, predicted over this seam (docs/model.md §6.9), {what}; {hint}; or set "
            f"quality.expect = \"fail\" to run it as a demonstration of the limit")
    # on this side the scenario's standoff where it sets one, else the one suggested there (0.34 m right, 0.20 m left)
    d = (p["standoff"] if "standoff" in sc.components["platform_controller"].parameters else
         placement.suggested_standoff(p["side"], p["l_1"], p["l_2"], p["l_3"]))
    # this side, the other side, then, where this side has a plan whose run is predicted to fail, this side with
    # a faster platform (as a seam_standoff refusal, above; the plan is cached, so asking again is free)
    found, why = _alternative(sc, p, [{"standoff": d}, _other_side(p)])
    if found is None and _has_plan({**p, "standoff": d, "mode": "seam_standoff"}):
        found, more = _alternative(sc, p, [{"standoff": d, **_faster(p)}])
        why += more
    if found is None:
        hint = (f"no seam_standoff placement keeps the wheels off this seam either ({'; '.join(why)}): weld it in "
                f"parts, or with the platform moved between them")
    else:
        extra = ("" if found.get("side", p["side"]) == p["side"] and found["standoff"] == p["standoff"] else
                 f', side = "{found.get("side", p["side"])}" with standoff = {found["standoff"]:g}')
        if "v_turn_max" in found:
            extra += f" and components.platform_controller.parameters.v_turn_max = {found['v_turn_max']:g}"
        hint = (f'set {MODE_KEY} = "seam_standoff"{extra} (its placement along the whole seam keeps the wheels off, '
                f'and its run is predicted to pass)')
    raise ScenarioError(
        f"{sc.path}: {MODE_KEY} = \"singularity_avoidance\": the Case 2 law keeps only the distance to the "
        f"wrist, not its direction, and predicted over this seam (docs/model.md §6.9) {what}; "
        f"{hint}; or set quality.expect = \"fail\" to run it as a demonstration of the limit")
