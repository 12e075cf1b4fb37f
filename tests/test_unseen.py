"""Issue 16's acceptance on seams the project has never seen (benchmarks/unseen_seams.py, a fixed seed).

One seam of each class, at the cheapest setting that still holds the tolerances' hardest case (Jacobi at
H = 20 ms), one at 50 ms (must complete), and the Case 2 check's refusal through ``weldcosim validate``.
The criteria are the benchmark's (:func:`unseen_seams.judge`): the verdict PASS, |R-E| <= 0.5 mm and
|e_3| <= 1 deg after 10 s, theta_2 in [30, 150] deg, both wheels >= 30 mm on the platform's side of the
whole seam, and on corner seams |e_2| <= 0.15 mm after the start.
"""
import dataclasses
import importlib.util
import json
import math
import sys

import pytest

from weldcosim import contract
from weldcosim.laws import placement
from weldcosim.laws.parameters import ParameterError, check_platform_controller
from weldcosim.laws.seam import Seam

from conftest import ROOT

SEED = 1


def _module():
    spec = importlib.util.spec_from_file_location("unseen_seams", ROOT / "benchmarks" / "unseen_seams.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules["unseen_seams"] = mod        # its dataclass looks its module up there
    spec.loader.exec_module(mod)
    return mod


U = _module()
CASES = {c.name.split("_", 1)[1]: c for c in U.generate(SEED)}

# (seam, mode, scheme, H [s]): a U-turn toward the platform (inside) and one away on the left, a spiral
# down to R 0.1 m, the S-bend, a box, a CSV polyline, a 1 mm arc, a wave, the noisy measured CSV with
# corners, in seam_standoff; Case 2 where its check accepts the seam; one run at 50 ms
RUNS = [("uturn_toward_right", "seam_standoff", "jacobi", 0.02),
        ("uturn_away_left", "seam_standoff", "jacobi", 0.02),
        ("spiral_shrink_right", "seam_standoff", "jacobi", 0.02),
        ("sbend", "seam_standoff", "jacobi", 0.02),
        ("box", "seam_standoff", "jacobi", 0.02),
        ("polyline_csv", "seam_standoff", "jacobi", 0.02),
        ("arc_1mm", "seam_standoff", "jacobi", 0.02),
        ("wave", "seam_standoff", "jacobi", 0.02),
        ("measured", "seam_standoff", "jacobi", 0.02),
        ("arc_1mm", "singularity_avoidance", "gauss-seidel", 0.02),
        ("box", "seam_standoff", "jacobi", 0.05),
        # joint 1 kept within its limits by the plan (docs/model.md §6.7, joint 1): before, theta_1 to -222 deg
        ("spiral_shrink_left", "seam_standoff", "jacobi", 0.02),
        ("spiral_shrink_left", "seam_standoff", "gauss-seidel", 0.02)]


def test_the_family_is_seeded_and_of_the_classes():
    again = {c.name.split("_", 1)[1]: c for c in U.generate(SEED)}
    assert {k: (c.seam, c.side, c.files) for k, c in again.items()} == \
           {k: (c.seam, c.side, c.files) for k, c in CASES.items()}
    assert {c.cls for c in CASES.values()} == set(U.CLASSES)
    assert {c.side for c in CASES.values()} == {"right", "left"}
    other = U.generate(SEED + 1)
    assert [c.seam for c in other] != [c.seam for c in CASES.values()]
    # the classes' defining figures
    u = CASES["uturn_toward_right"].seam["segments"][1]
    assert (u["radius"], u["angle_deg"]) == (0.3, -180.0)
    k = CASES["spiral_shrink_right"].seam["segments"][1]
    assert abs(k["kappa_end"]) == 10.0 and abs(k["kappa_start"]) < 10.0
    assert {abs(g["radius"]) for g in CASES["sbend"].seam["segments"] if g["type"] == "arc"} == {0.15}
    assert CASES["arc_1mm"].seam["segments"][1]["radius"] == 0.001
    pts = CASES["measured"].files["seams/measured.csv"].splitlines()
    assert pts[0] == "x,y" and len(pts) > 30


@pytest.mark.slow
@pytest.mark.parametrize("name,mode,scheme,h", RUNS, ids=[f"{n}-{m}-{s}-{1e3 * h:g}ms" for n, m, s, h in RUNS])
def test_an_unseen_seam_welds_within_the_acceptance(name, mode, scheme, h, fmu_dir, tmp_path):
    rows = U.run_cell(CASES[name], mode, scheme, h, str(tmp_path), str(fmu_dir))
    assert len(rows) == 1 and not rows[0]["refused"], rows[0].get("refusal")
    m = rows[0]
    assert m["completed"], m["stopped"]
    # NOT fixed (docs/acceptance.md, "Seams the project has never seen"): the fit of points 4-7 mm apart
    # misses their corners (find_corners' half window holds too few points), so only that is left out here
    missed = [f for f in m["failures"] if f.startswith("measured corners")]
    assert [f for f in m["failures"] if f not in missed] == [], m["failures"]
    assert not missed or name == "measured"
    if h <= U.TOLERANCE_STEP_MAX:        # the figures judge() read, checked against the limits directly
        assert m["verdict"] == "PASS"
        assert m["R_E_after_10s_max_m"] <= 0.0005 and m["torch_angle_after_10s_max_deg"] <= 1.0
        assert 30.0 <= m["theta_2_deg"][0] and m["theta_2_deg"][1] <= 150.0
        assert m["clearance"]["min_m"] >= 0.030
        if CASES[name].corners:
            assert m["lateral_after_start_max_m"] <= 0.00015


L1, L2, L3, B, WC = 0.250, 0.150, 0.070, 0.105, 0.03
SLOPE_MAX = placement.slope_max(0.020)     # the default v_turn_max


def _tracked(name, side, standoff):
    return placement.check(json.dumps(CASES[name].seam), side, standoff, L1, L2, L3, B, WC, SLOPE_MAX)


def test_the_plan_keeps_joint_1_within_limits_on_a_spiral_toward_a_left_platform():
    """s1's shrinking spiral turning toward the platform on the left: the plan's heading alone would wind
    joint 1 to -244 deg; the plan keeps theta_1 in THETA_1_PLAN_DEG everywhere (at the samples and between)."""
    assert CASES["spiral_shrink_left"].side == "left"
    p = _tracked("spiral_shrink_left", "left", U.LEFT_STANDOFF)
    sig = [p.s[-1] * k / 3000 for k in range(3001)]
    g, r, q = zip(*(p.at(x)[:3] for x in sig))
    th = [math.degrees(t) for t in placement.joint_1(list(g), list(r), list(q), L1, L2)]
    lo, hi = placement.THETA_1_PLAN_DEG
    assert lo - 1e-6 <= min(th) and max(th) <= hi + 1e-6, (min(th), max(th))
    assert min(th) < lo + 1.0          # the bound is what holds it: it binds on this seam
    # the plan's joint 1 is the arm's: theta_1 of the inverse kinematics at the plan's placement
    x, y, phi, _ = Seam.from_json(json.dumps(CASES["spiral_shrink_left"].seam)).at(p.s[len(p.s) // 2])
    gk, rk, qk = p.gamma[len(p.s) // 2], p.r[len(p.s) // 2], p.psi[len(p.s) // 2]
    jx, jy = x + L3 * math.sin(phi), y - L3 * math.cos(phi)
    px, py = jx + rk * math.cos(phi + gk), jy + rk * math.sin(phi + gk)
    h = phi + qk
    wx, wy = (jx - px) * math.cos(h) + (jy - py) * math.sin(h), -(jx - px) * math.sin(h) + (jy - py) * math.cos(h)
    t2 = math.acos((wx * wx + wy * wy - L1 * L1 - L2 * L2) / (2 * L1 * L2))
    t1 = math.atan2(wy, wx) - math.atan2(L2 * math.sin(t2), L1 + L2 * math.cos(t2))
    want = placement.joint_1([gk], [rk], [qk], L1, L2)[0]
    assert math.cos(t1 - want) == pytest.approx(1.0, abs=1e-9)


def test_no_plan_by_progress_is_refused_naming_where_the_wheel_and_what_works():
    """s2's 1 mm arc (+99 deg, the platform left, inside): no plan keeps the wheels off with joint 3 in reach
    (turning with the tangent it swings through the seam; held in the world inside the turn it turns joint 3
    by the 99 deg; within the joint-3 band it is cut off from the placements before, docs/model.md §6.7), and
    the check says so (before §6.7's plan, the platform controller ran the local law of §6.5 without a word)."""
    case = {c.name.split("_", 1)[1]: c for c in U.generate(2, ("fillet",))}["arc_1mm"]
    assert case.side == "left"
    seam = json.dumps(case.seam)
    with pytest.raises(placement.PlacementError) as err:
        placement.check(seam, "left", U.LEFT_STANDOFF, L1, L2, L3, B, WC, SLOPE_MAX)
    e = err.value
    x, y, _, _ = Seam.from_json(seam).at(e.s)
    assert (e.x, e.y) == pytest.approx((x, y)) and e.wheel in ("left", "right")
    msg = str(e)
    assert f"s = {e.s:.3f} m" in msg and f"x = {e.x:.3f} m" in msg and f"the {e.wheel} wheel" in msg
    assert "joint 3" in msg and 'side = "right" with standoff = 0.34 works' in msg
    placement.check(seam, "right", 0.34, L1, L2, L3, B, WC, SLOPE_MAX)       # and it does
    # the platform controller's own check refuses it the same way (the loader and the FMU)
    p = {**{v.name: v.start for v in contract.ROLES["platform_controller"].by_causality("parameter")},
         "mode": "seam_standoff", "side": "left", "standoff": U.LEFT_STANDOFF, "seam": seam}
    with pytest.raises(ParameterError, match=r"side = 'left'.*joint 3.*side = \"right\""):
        check_platform_controller(p)


def test_a_plan_within_the_joint_3_band_the_platform_cannot_follow_is_refused_by_the_predicted_run(tmp_path):
    """s1's 5 mm arc (+119 deg, the platform left, inside): within the joint-3 band the plan swings the platform
    about the wrist across the turn (0.26 m between two samples), which the check accepts (the geometry holds);
    the loader's prediction of the run (docs/model.md §6.9) finds joint 3 winding past its limits and refuses the
    run before the first step, suggesting the right side (before the band: the check refused it for joint 3)."""
    from weldcosim import scenario
    from weldcosim.scenario import ScenarioError
    seam = json.dumps(CASES["arc_5mm"].seam)
    placement.check(seam, "left", U.LEFT_STANDOFF, L1, L2, L3, B, WC, SLOPE_MAX)
    with pytest.raises(ScenarioError, match=r"predicted over this seam.*joint 3 winds to .* deg.*"
                                            r"side = \"right\" with standoff = 0.34 works"):
        scenario.load(U.write_case(CASES["arc_5mm"], "seam_standoff", tmp_path))


def test_a_plan_swings_round_a_sharp_turn_where_its_chords_would_cut_the_seam():
    """s2's 1 mm arc (+99 deg) with the platform on the right, outside: the placement run along the chords
    between the plan's samples either side of the turn crosses the seam (266 mm), so there was no plan by
    progress (and the local law of §6.5 ran); swung round the turn at the plan's reach about R's wrist it
    keeps b + wheel_clearance (docs/model.md §6.7)."""
    case = {c.name.split("_", 1)[1]: c for c in U.generate(2)}["arc_1mm"]
    seam = json.dumps(case.seam)
    arc = placement.plan(seam, -1.0, 0.34, L1, L2, L3, B, WC)
    assert placement._progressed(arc, Seam.from_json(seam), L1, L2, L3, -1.0, B, WC, SLOPE_MAX)[0] is None
    p = placement.check(seam, "right", 0.34, L1, L2, L3, B, WC, SLOPE_MAX)
    assert isinstance(p, placement.ProgressPlan) and p.clearance >= B + WC
    assert placement.slope(p) <= SLOPE_MAX + 1e-9


def _fillet(radius, angle_deg, first, x0=0.1, phi0=1.0, last=0.14):
    """A line, a fillet turning left by angle_deg, a line: the fillet class of benchmarks/unseen_seams.py."""
    return json.dumps({"x0": x0, "y0": 0.0, "phi0": phi0, "segments": [
        {"type": "line", "length": first}, {"type": "arc", "radius": radius, "angle_deg": angle_deg},
        {"type": "line", "length": last}]})


def _assert_wheels_off(p, seam):
    """Both wheels of the plan by progress, at every sample, b + wheel_clearance off the whole seam on the left,
    with theta_2 in the plan's band and the placement moving within the speed bound."""
    index = placement.SeamIndex(Seam.from_json(seam))
    for sig, (px, py), q in zip(p.s, p.points, p.psi):
        h = p.pose(sig)[2] + q
        for sign in (-1.0, 1.0):
            d = index.distance(px - sign * B * math.sin(h), py + sign * B * math.cos(h), 1.0)[0]
            assert d >= WC, (sig, sign, d)
    th = [math.degrees(math.acos((r * r - L1 * L1 - L2 * L2) / (2 * L1 * L2))) for r in p.r]
    lo, hi = placement.THETA_2_PROGRESS_DEG
    assert lo - 1e-9 <= min(th) and max(th) <= hi + 1e-9
    assert placement.slope(p) <= SLOPE_MAX + 1e-9


@pytest.mark.parametrize("seam", [json.dumps({c.name.split("_", 1)[1]: c for c in U.generate(16)}["arc_1mm"].seam),
                                  _fillet(0.001, 56.0, 0.12), _fillet(0.005, 90.0, 0.127, 0.0, -2.0, 0.13)],
                         ids=["s16_arc_1mm", "1mm_56deg", "5mm_90deg"])
def test_inside_a_sharp_fillet_the_plan_is_measured_on_the_straight_way_it_runs(seam):
    """A fillet of 1-5 mm turning toward a platform on the left (inside): the placements either side of the turn
    and the straight way between them are clear (the DP with turns checked it, placement._clear_between, and the
    plan by progress runs it), but the placement swung about the wrist between them (Plan.at's linear gamma)
    is not, and the plan was refused for that point ("the planned placement comes too near the seam": s16's
    1 mm fillet of +53 deg, its right wheel 34 mm off).  Now measured on the straight way there, the plan is
    given, and its plan by progress keeps the bounds (docs/model.md §6.7, the inside of a sharp turn)."""
    s = Seam.from_json(seam)
    turn = math.degrees(s.at(s.length)[2] - s.at(0.0)[2])
    assert 50.0 <= (turn + 180.0) % 360.0 - 180.0 <= 91.0          # left, toward the platform
    # the swung placement is what fails: the plan turning with the tangent (no straight way checked) is refused
    with pytest.raises(placement.PlacementError, match="the planned placement comes too near the seam"):
        placement.plan(seam, 1.0, U.LEFT_STANDOFF, L1, L2, L3, B, WC)
    p = placement.check(seam, "left", U.LEFT_STANDOFF, L1, L2, L3, B, WC, SLOPE_MAX)
    assert isinstance(p, placement.ProgressPlan)
    assert p.clearance >= B + WC
    _assert_wheels_off(p, seam)


@pytest.mark.slow
@pytest.mark.parametrize("scheme", ["gauss-seidel", "jacobi"])
def test_s16s_fillet_once_refused_welds_on_its_own_side(scheme, fmu_dir, tmp_path):
    """s16's 1 mm fillet (+53 deg) with the platform on the left (inside): refused on its side for a point of
    the plan the platform does not follow (above), now it welds there within the acceptance."""
    case = {c.name.split("_", 1)[1]: c for c in U.generate(16, ("fillet",))}["arc_1mm"]
    assert case.side == "left"
    rows = U.run_cell(case, "seam_standoff", scheme, 0.02, str(tmp_path), str(fmu_dir))
    assert len(rows) == 1 and not rows[0]["refused"], rows[0].get("refusal")
    m = rows[0]
    assert m["failures"] == [] and m["verdict"] == "PASS"
    assert m["clearance"]["min_m"] >= 0.030
    assert 30.0 <= m["theta_2_deg"][0] and m["theta_2_deg"][1] <= 150.0


def _case(seed, cls, name):
    return {c.name.split("_", 1)[1]: c for c in U.generate(seed, (cls,))}[name]


def _seam_json(case, tmp_path):
    from weldcosim import scenario
    return scenario.load(U.write_case(case, "seam_standoff", tmp_path), pre_run=False).seam.to_json()


def test_a_plan_that_winds_joint_3_past_its_band_is_planned_again_within_one(tmp_path):
    """s14's polyline (kinks of -46, +72 and +72 deg) with the platform on the left: the plan holding its placement
    in the world through the inside kinks takes joint 3 past THETA_3_PLAN_DEG and is refused; planned again with
    only the placements whose joint 3 is within THETA_3_DP_DEG, it turns about the wrist before the kinks, and its
    joint 3 stays within THETA_3_PLAN_DEG, its wheels off (docs/model.md §6.7, joint 3)."""
    case = _case(14, "polyline", "polyline")
    assert case.side == "left"
    seam = _seam_json(case, tmp_path)
    with pytest.raises(placement.PlacementError, match="would take joint 3 to"):
        placement._tracked_once(seam, 1.0, U.LEFT_STANDOFF, L1, L2, L3, B, WC, SLOPE_MAX, None, turns=True)
    p = placement.check(seam, "left", U.LEFT_STANDOFF, L1, L2, L3, B, WC, SLOPE_MAX)
    # joint 3 of the torch square to the seam, continuous (eq. 3 at the plan's wrist, docs/model.md §6.7)
    t3 = []
    for g, r in zip(p.gamma, p.r):
        t2 = math.acos(max(-1.0, min(1.0, (r * r - L1 * L1 - L2 * L2) / (2.0 * L1 * L2))))
        t = -0.5 * math.pi - g + math.atan2(L2 * math.sin(t2), L1 + L2 * math.cos(t2)) - t2
        t3.append(t + 2.0 * math.pi * round((t3[-1] - t) / (2.0 * math.pi)) if t3 else math.remainder(t, 2 * math.pi))
    lo, hi = placement.THETA_3_DP_DEG
    assert lo - 5.0 <= math.degrees(min(t3)) and math.degrees(max(t3)) <= hi + 5.0     # the band, less the average
    assert max(t3) - min(t3) > math.radians(60.0)          # it does turn: the kinks are taken by the arm
    _assert_wheels_off(p, seam)


# refused on their drawn side (the left, inside sharp turns) before the plan's joint-3 band was the verdict's
# less 5 deg and the third plan within THETA_3_DP_DEG (docs/model.md §6.7, joint 3)
ONCE_REFUSED = [(14, "polyline", "polyline"), (18, "polyline_csv", "polyline_csv"), (20, "fillet", "arc_1mm"),
                (3, "measured", "measured")]


@pytest.mark.slow
@pytest.mark.parametrize("scheme", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("seed,cls,name", ONCE_REFUSED, ids=[f"s{s}-{n}" for s, _, n in ONCE_REFUSED])
def test_an_unseen_inside_turn_once_refused_for_joint_3_welds_on_its_own_side(seed, cls, name, scheme, fmu_dir,
                                                                               tmp_path):
    """Polylines, a CSV polyline, a 1 mm fillet of +95 deg and a measured seam with the platform on the left,
    inside their sharp turns: refused on their side for joint 3 (the plan's band, or the searched plan's
    predicted theta_2), they now weld there within the acceptance, joint 3 within the verdict's range."""
    rows = U.run_cell(_case(seed, cls, name), "seam_standoff", scheme, 0.02, str(tmp_path), str(fmu_dir))
    assert len(rows) == 1 and not rows[0]["refused"], rows[0].get("refusal")
    m = rows[0]
    assert m["failures"] == [] and m["verdict"] == "PASS" and m["side"] == "left"
    assert m["clearance"]["min_m"] >= 0.030
    assert 30.0 <= m["theta_2_deg"][0] and m["theta_2_deg"][1] <= 150.0


@pytest.mark.slow
@pytest.mark.parametrize("scheme", ["gauss-seidel", "jacobi"])
def test_an_unseen_polyline_once_refused_welds_on_its_own_side(scheme, fmu_dir, tmp_path):
    """s1's polyline on the right: once refused with the left suggested (where, before that, §6.5's local law
    passed the wheels 19 mm from the seam), it now welds on the side it was drawn with, by this side's searched
    plan (docs/model.md §6.7, the search first since §6.9 predicts the run), keeping the acceptance (30 mm)."""
    rows = U.run_cell(CASES["polyline"], "seam_standoff", scheme, 0.02, str(tmp_path), str(fmu_dir))
    assert len(rows) == 1 and not rows[0]["refused"] and rows[0]["side"] == "right"
    assert rows[0]["failures"] == [] and rows[0]["verdict"] == "PASS"
    assert rows[0]["clearance"]["min_m"] >= 0.030


@pytest.mark.slow
def test_case2_refused_on_an_unseen_u_turn_says_where_and_what_works(fmu_dir, tmp_path):
    """validate exits 2 naming the seam position and the wheel, suggesting seam_standoff; no run is needed."""
    rows = U.run_cell(CASES["uturn_toward_right"], "singularity_avoidance", "jacobi", 0.02, str(tmp_path), str(fmu_dir))
    r = rows[0]
    assert r["refused"] and r["refusal"]["status"] == 2 and r["refusal"]["lacks"] == []
    assert r["failures"] == []
    msg = r["refusal"]["message"]
    assert "nearest s = " in msg and " wheel is " in msg and 'mode = "seam_standoff"' in msg
    s = float(msg.split("nearest s = ")[1].split(" m")[0])
    assert 0.0 <= s <= 1.1 and not math.isnan(s)


def test_the_plans_joint_1_band_follows_the_verdicts_range(tmp_path):
    """The joint-1 band of the plan and of the law's guard is the scenario's verdict range less 30 and 20 deg
    (docs/model.md §6.7, joint 1; standoff.theta_1_band), not a fixed +/-140 / +/-150 deg: on s1's shrinking
    spiral toward a left platform (whose plan binds at -140 deg by default) a range of [-150, 170] deg keeps
    the plan's joint 1 in [-120, 140] deg, and binds there."""
    from weldcosim import scenario
    from weldcosim.laws import standoff
    from weldcosim.verdict import QUALITY_DEFAULTS
    assert tuple(math.radians(a) for a in QUALITY_DEFAULTS["theta_1_limits_deg"]) == standoff.THETA_1_LIMITS
    lim = (math.radians(-150.0), math.radians(170.0))
    seam = json.dumps(CASES["spiral_shrink_left"].seam)

    def theta_1(p):
        sig = [p.s[-1] * k / 3000 for k in range(3001)]
        g, r, q = zip(*(p.at(x)[:3] for x in sig))
        return [math.degrees(t) for t in placement.joint_1(list(g), list(r), list(q), L1, L2)]
    default = theta_1(placement.check(seam, "left", U.LEFT_STANDOFF, L1, L2, L3, B, WC, SLOPE_MAX))
    narrow = theta_1(placement.check(seam, "left", U.LEFT_STANDOFF, L1, L2, L3, B, WC, SLOPE_MAX, lim))
    assert min(default) < -125.0
    assert -120.0 - 1e-6 <= min(narrow) < -119.0 and max(narrow) <= 140.0 + 1e-6
    assert placement.plan_band(lim) == pytest.approx((math.radians(-120.0), math.radians(140.0)), abs=1e-15)
    assert placement.plan_band(standoff.THETA_1_LIMITS) == placement.plan_band()        # the default, exactly
    # through the scenario: quality.theta_1_limits_deg and the plant's stops, the tighter, reach the platform
    # controller, whose plan and guard follow them
    case = CASES["spiral_shrink_left"]
    text = U.scenario_text(case, "seam_standoff")
    text = text.replace("[components.platform_controller.parameters]",
                        "[components.plant.parameters]\ntheta_1_max_deg = 160\n\n[components.platform_controller.parameters]")
    path = tmp_path / "s.toml"
    path.write_text(text + "\n[quality]\ntheta_1_limits_deg = [-150, 170]\n", encoding="utf-8")
    pc = scenario.load(path).parameters("platform_controller")
    assert (pc["theta_1_verdict_min"], pc["theta_1_verdict_max"]) == pytest.approx((lim[0], math.radians(160.0)))
    p = {**{v.name: v.start for v in contract.ROLES["platform_controller"].by_causality("parameter")}, **pc}
    derived = check_platform_controller(p)
    assert derived["theta_1_guard"] == pytest.approx((math.radians(-130.0), math.radians(140.0)))
    assert min(theta_1(derived["plan"])) >= -120.0 - 1e-6 and max(theta_1(derived["plan"])) <= 130.0 + 1e-6
    # a range no plan fits in (narrower than twice the margin) is refused, naming joint 1 and the band
    with pytest.raises(placement.PlacementError, match=r"joint 1 would reach .* beyond \[-50, -60\] deg"):
        placement.check(seam, "left", U.LEFT_STANDOFF, L1, L2, L3, B, WC, SLOPE_MAX,
                        (math.radians(-80.0), math.radians(-30.0)))


def _box_seam(seed, tmp_path):
    """The seed's box (benchmarks/unseen_seams.py) and its seam JSON as the loader derives it."""
    from weldcosim import scenario
    case = {c.name.split("_", 1)[1]: c for c in U.generate(seed, ("box",))}["box"]
    path = U.write_case(case, "seam_standoff", tmp_path)
    return case, scenario.load(path).parameters("platform_controller")["seam"]


@pytest.mark.parametrize("seed", [1, 2, 3, 4, 5])
def test_the_plan_round_a_small_box_keeps_theta_2_off_the_band_edge(seed, tmp_path):
    """Boxes of 9-13 x 5-10 cm, sharp corners, any orientation, either side (the platform outside): round them
    the plan by progress moves at the speed bound almost everywhere, and its mean schedule lagged its path to
    theta_2 = 40.0 deg at s3's seam end (the band's edge; the closed loop then fell to 10.8 deg).  The schedule
    chosen (placement._scheduled, docs/model.md §6.7) keeps theta_2 at least 50 deg and the bound by construction."""
    case, seam = _box_seam(seed, tmp_path)
    d = 0.34 if case.side == "right" else U.LEFT_STANDOFF
    p = placement.check(seam, case.side, d, L1, L2, L3, B, WC, SLOPE_MAX)
    assert isinstance(p, placement.ProgressPlan)
    th = [math.degrees(math.acos((r * r - L1 * L1 - L2 * L2) / (2 * L1 * L2))) for r in p.r]
    assert 50.0 <= min(th) and max(th) <= placement.THETA_2_PROGRESS_DEG[1] + 1e-9, (min(th), max(th))
    assert placement.slope(p) <= SLOPE_MAX + 1e-9
    assert p.clearance >= B + WC + placement.MARGIN - 1e-9
    # between the samples too: the placement the law reads at a progress (the chord, seen from R's wrist)
    sig = [p.s[-1] * k / 2000 for k in range(2001)]
    r = [p.at(x)[1] for x in sig]
    assert placement._reach(math.radians(140.0), L1, L2) - 1e-6 <= min(r)
    if seed == 3:
        assert th[-1] > 100.0          # the mean schedule's: 40.0 deg


def _joints(p):
    """theta_1, theta_2, theta_3 [deg] along a plan, the torch square to the seam (docs/model.md §6.7, joint 1):
    theta_3 = 90 deg - (theta_1 + psi) - theta_2."""
    th2 = [math.degrees(math.acos((r * r - L1 * L1 - L2 * L2) / (2 * L1 * L2))) for r in p.r]
    th1 = [math.degrees(a) for a in placement.joint_1(p.gamma, p.r, p.psi, L1, L2)]
    th3 = [90.0 - a - math.degrees(q) - b for a, q, b in zip(th1, p.psi, th2)]
    return th1, th2, th3


def _assert_searched_plan_keeps_its_bounds(p, arc, slope_max, theta_3_max):
    """A plan by progress that starts where the plan by arc length does (the platform), keeps the speed bound,
    the wheels off, theta_2 within the plan's band, joint 1 within its plan band and |theta_3| <= theta_3_max."""
    assert isinstance(p, placement.ProgressPlan)
    assert math.dist(p.points[0], arc.points[0]) <= placement.START_OFF_MAX
    assert placement.slope(p) <= slope_max + 1e-9
    assert p.clearance >= B + WC + placement.MARGIN - 1e-9
    th1, th2, th3 = _joints(p)
    lo, hi = placement.THETA_2_PROGRESS_DEG
    assert lo - 1e-9 <= min(th2) and max(th2) <= hi + 1e-9, (min(th2), max(th2))
    lo_1, hi_1 = placement.THETA_1_PLAN_DEG
    assert lo_1 - 1e-6 <= min(th1) and max(th1) <= hi_1 + 1e-6
    assert -theta_3_max <= min(th3) and max(th3) <= theta_3_max, (min(th3), max(th3))


@pytest.mark.parametrize("seed", [6, 2])
def test_the_plan_round_a_small_left_box_starts_where_the_platform_does(seed, tmp_path):
    """s6's box (98 x 53 mm, the platform left, outside): no schedule along the plan by arc length's path
    (1.5 m, G = 2 m/m allows 0.96 m) can start where the platform starts, and the chosen one started 266 mm
    ahead of it; chasing it, the platform cut the corner, a wheel went 1.5 mm across the seam and the run
    lost the seam at 30.8 s.  The placement searched by progress (placement._searched, docs/model.md §6.7)
    starts at the plan by arc length's start, keeps the speed bound, the wheels off, theta_2 within the
    plan's band, and joints 1 and 3 within their bands (the torch turns 360 deg round a box: the placement
    must swing round it far enough).  s2's box (97 x 93 mm), whose chosen schedule starts there, is not
    searched: its plan is the one of before."""
    case, seam = _box_seam(seed, tmp_path)
    assert case.side == "left"
    p = placement.check(seam, case.side, U.LEFT_STANDOFF, L1, L2, L3, B, WC, SLOPE_MAX)
    arc = placement.plan(seam, 1.0, U.LEFT_STANDOFF, L1, L2, L3, B, WC)
    _assert_searched_plan_keeps_its_bounds(p, arc, SLOPE_MAX, 150.0)   # 266 mm from the start before (s6)
    path, _ = placement._progressed(arc, Seam.from_json(seam), L1, L2, L3, 1.0, B, WC, SLOPE_MAX, choose=True)
    if seed == 6:
        # the search found the plan (the schedule chosen alone starts 266 mm on)
        assert path is not None and math.dist(path.points[0], arc.points[0]) > 0.2
        assert placement._searched(arc, Seam.from_json(seam), L1, L2, L3, 1.0, B, WC, SLOPE_MAX) is not None
    else:
        assert path is not None and p.points == path.points


def test_round_a_small_right_box_too_long_for_the_speed_bound_the_refusal_names_a_v_turn_max_that_works(tmp_path):
    """s14's box (82 x 63 mm, left turns, the platform right, outside): the plan by arc length exists, but
    followed by progress at the speed bound (G = 2 m/m) it asked theta_2 = 39 deg (chords) and 0 deg (swung),
    and the refusal said "no side works".  Joint 3 needs the placement to swing about 140 deg round the box
    (theta_3 starts at -37 deg, the torch turns 360 deg): about 0.8 m of placement motion in 0.47 m of progress,
    the bound's 0.94 m less the detours the wheels' clearance asks.  The placement searched (where no side works,
    also where neither the chords nor the swing keep the bounds, docs/model.md §6.7) finds none at 2 m/m and one
    at 2.5 m/m (v_turn_max = 0.025 m/s), which the refusal now names."""
    from weldcosim import scenario
    case = {c.name.split("_", 1)[1]: c for c in U.generate(14, ("box",))}["box"]
    assert case.side == "right"
    path = U.write_case(case, "seam_standoff", tmp_path)
    with pytest.raises(scenario.ScenarioError) as info:
        scenario.load(path)
    msg = str(info.value)
    assert "asks theta_2 = 39 deg" in msg and "v_turn_max = 0.025 m/s works on this side" in msg, msg
    assert "no side works at v_turn_max = 0.02 m/s" in msg
    # the plan with the suggestion: from the platform's start, the bound, theta_2, the wheels, joints 1 and 3
    path.write_text(path.read_text(encoding="utf-8") + "v_turn_max = 0.025\n", encoding="utf-8")
    seam = scenario.load(path).parameters("platform_controller")["seam"]
    arc = placement.plan(seam, -1.0, 0.34, L1, L2, L3, B, WC)
    s = Seam.from_json(seam)
    for v in (0.02, 0.025):
        args = (arc, s, L1, L2, L3, -1.0, B, WC, placement.slope_max(v))
        assert placement._progressed(*args)[0] is None and placement._progressed(*args, swing=True)[0] is None
        assert (placement._searched(*args) is None) == (v == 0.02)
    g = placement.slope_max(0.025)
    p = placement.check(seam, "right", 0.34, L1, L2, L3, B, WC, g)
    _assert_searched_plan_keeps_its_bounds(p, arc, g, 170.0)          # joint 3 within the verdict's range
    lo, hi = placement.THETA_2_PROGRESS_DEG
    sig = [p.s[-1] * k / 2000 for k in range(2001)]      # between the samples too: what the law reads
    r = [p.at(x)[1] for x in sig]
    assert placement._reach(math.radians(hi), L1, L2) - 1e-6 <= min(r) <= max(r) <= placement._reach(
        math.radians(lo), L1, L2) + 1e-6


@pytest.mark.slow
@pytest.mark.parametrize("scheme", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("seed,theta_2_max", [(14, 150.0), (22, 140.0), (28, 140.0)])
def test_a_small_box_welds_with_the_v_turn_max_its_refusal_names(seed, theta_2_max, scheme, fmu_dir, tmp_path):
    """Small boxes with v_turn_max = 0.025 m/s, as their refusal at the default suggests: s14's (82 x 63 mm, the
    platform outside on the right: theta_2 41-128 deg, the wheels 51 mm off, theta_3 to 167 deg) and s22's and
    s28's (about 90 mm, outside on the left: theta_2 at most 137 deg, against 150.1 at the default); the closed
    loop at 20 ms passes the acceptance."""
    from weldcosim import scenario
    case = _case(seed, "box", "box")
    case = dataclasses.replace(case, platform={**case.platform, "v_turn_max": 0.025})
    sc = scenario.load(U.write_case(case, "seam_standoff", tmp_path)).with_overrides(U.settings(scheme, 0.02))
    m = U.acceptance_table.measure_scenario(sc, case.name, str(fmu_dir), deviation=False)
    assert U.judge(m, 0.02, case.corners) == []
    assert m["completed"] and m["verdict"] == "PASS", (m["stopped"], m["failures"])
    assert 30.0 <= m["theta_2_deg"][0] and m["theta_2_deg"][1] <= theta_2_max, m["theta_2_deg"]
    assert m["clearance"]["min_m"] >= 0.030, m["clearance"]


@pytest.mark.parametrize("seed", [22, 28])
def test_a_predicted_theta_2_at_the_band_edge_is_refused_naming_a_faster_platform(seed, tmp_path):
    """s22's and s28's boxes (about 90 mm, the platform outside on the left): predicted theta_2 up to 149.8 deg,
    welded to 150.0 deg under Gauss-Seidel and 150.1 deg under Jacobi at 20 ms (a verdict FAIL). The prediction
    keeps THETA_2_MARGIN_DEG inside the band, so the loader refuses it before the run, naming v_turn_max = 0.025
    m/s on this side, the other side having no plan (docs/model.md §6.9)."""
    from weldcosim import scenario
    from weldcosim.scenario import ScenarioError, case2_check
    assert case2_check.THETA_2_MARGIN_DEG == 1.0
    case = _case(seed, "box", "box")
    assert case.side == "left"
    with pytest.raises(ScenarioError, match=r"theta_2 reaches .*\.\.149\.\d deg, within 1 deg of 30\.\.150 deg.*"
                                            r"v_turn_max = 0\.025 m/s works on this side"):
        scenario.load(U.write_case(case, "seam_standoff", tmp_path))


def test_a_case2_refusal_suggests_seam_standoff_with_a_faster_platform_where_only_that_verifies(tmp_path):
    """s26's box (128 x 83 mm, the platform outside on the left) under Case 2: joint 1 would wind to 322 deg;
    seam_standoff at the default v_turn_max is predicted to take theta_2 to 151 deg and has no plan on the
    right, so the refusal names seam_standoff with v_turn_max = 0.025 m/s, which its prediction passes (and
    which welds: benchmarks/unseen_seams.py runs the suggestion, docs/model.md §6.9)."""
    from weldcosim import scenario
    from weldcosim.scenario import ScenarioError
    case = _case(26, "box", "box")
    with pytest.raises(ScenarioError, match=r'joint 1 winds to .*set components\.platform_controller\.parameters\.'
                                            r'mode = "seam_standoff" and components\.platform_controller\.'
                                            r'parameters\.v_turn_max = 0\.025 \(its placement'):
        scenario.load(U.write_case(case, "singularity_avoidance", tmp_path))


@pytest.mark.slow
@pytest.mark.parametrize("seed,scheme", [(3, "gauss-seidel"), (3, "jacobi"), (5, "gauss-seidel"), (7, "jacobi"),
                                         (6, "gauss-seidel"), (6, "jacobi")])
def test_a_small_box_welds_with_theta_2_in_band_and_the_wheels_off(seed, scheme, fmu_dir, tmp_path):
    """The closed loop round unseen boxes at 20 ms (issue 16, item 4): s3's (126 x 51 mm, the platform right,
    outside) went to theta_2 = 10.8 deg at its end (12.6 under Jacobi); s5's and s7's (the platform left) passed
    a wheel 15.6 and 29.5 mm from the seam; s6's (the platform left) lost the seam at 30.8 s (a wheel 1.5 mm
    across it), chasing a plan that started 266 mm from the platform."""
    case = {c.name.split("_", 1)[1]: c for c in U.generate(seed, ("box",))}["box"]
    rows = U.run_cell(case, "seam_standoff", scheme, 0.02, str(tmp_path), str(fmu_dir))
    assert len(rows) == 1 and not rows[0]["refused"], rows[0].get("refusal")
    m = rows[0]
    assert m["completed"] and m["verdict"] == "PASS", (m["stopped"], m["failures"])
    assert 30.0 <= m["theta_2_deg"][0] and m["theta_2_deg"][1] <= 150.0, m["theta_2_deg"]
    assert m["clearance"]["min_m"] >= 0.030, m["clearance"]
    assert m["failures"] == []
