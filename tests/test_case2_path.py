"""The Case 2 pre-run check (docs/model.md §6.9; issue 16 item 4): the predicted path of the
singularity_avoidance platform against the closed loop, and the refusal before the first step."""
import math

import numpy as np
import pytest

from test_placement import SHAPES
from weldcosim import contract, monolithic, results, scenario
from weldcosim.cli import main
from weldcosim.laws import case2_path
from weldcosim.laws.parameters import SIDES, check_platform_controller
from weldcosim.paths import SCENARIO_DIR
from weldcosim.scenario import ScenarioError

MODE = "components.platform_controller.parameters.mode"
DEMO = {MODE: "singularity_avoidance", "quality.expect": "fail"}     # exempt: run as a demonstration


def _load(base, shape=None, **over):
    o = dict(over)
    if shape is not None:
        o["seam"] = SHAPES[shape]
    return scenario.load(SCENARIO_DIR / f"{base}.toml").with_overrides(o)


def _predict(s):
    p = {**contract.ROLES["platform_controller"].defaults(), **s.parameters("platform_controller")}
    pp = {**contract.ROLES["plant"].defaults(), **s.parameters("plant")}
    ps = {**contract.ROLES["sensor"].defaults(), **s.parameters("sensor")}
    return case2_path.predict(s.seam, ps["s_0"], ps["v_weld"], ps["omega_dwell"], ps["dwell_settle"], s.stop,
                              (pp["x_P0"], pp["y_P0"], pp["phi_P0"], pp["theta_1_0"]), p, -1.0)


def _closed_loop(s, simulate=monolithic.simulate):
    df = simulate(s, 0.01, record_interval=0.01)
    wheels = [results.seam_distance(w, s.seam)[0] for w in results.wheel_contacts(df, s.robot["b"])]
    return (min(w.min() for w in wheels), ("right", "left")[int(np.argmin([w.min() for w in wheels]))],
            np.degrees(df["plant.theta_1"].to_numpy()))


@pytest.mark.parametrize("base,shape,tol", [("box_standoff", None, 1e-3), ("uturn_right_standoff", None, 1e-3),
                                            ("uturn_right_standoff", "uturn_left", 1e-3),
                                            ("paper_case2", None, 0.015)])
def test_the_prediction_is_the_closed_loop_with_the_torch_on_the_seam(base, shape, tol, monolithic_run):
    """The least wheel clearance, its wheel and joint 1's winding as the monolithic loop (bit-identical to
    the FMUs) measures them: to 1 mm where the torch starts on the seam; on the paper's start (e_3 = 15
    deg, tracked away in the first seconds) the prediction is 13 mm less conservative, far from 0."""
    s = _load(base, shape, **DEMO)
    pred = _predict(s)
    least, wheel, th1 = _closed_loop(s, monolithic_run)       # paper_case2: tests/test_coupling.py's run too
    assert pred.clearance == pytest.approx(least, abs=tol) and pred.unreachable_t is None
    if tol < 0.01:
        assert pred.wheel == wheel
        assert math.degrees(pred.theta_1[0]) == pytest.approx(th1.min(), abs=1.0)
        assert math.degrees(pred.theta_1[1]) == pytest.approx(th1.max(), abs=1.0)


@pytest.mark.parametrize("base,shape,wheel,suggest", [
    ("box_standoff", None, "right wheel is 95 mm across the seam, nearest s = 0.055 m", 'mode = "seam_standoff"'),
    ("uturn_right_standoff", None, "left wheel is 327 mm across", 'mode = "seam_standoff" (its'),
    ("spiral_standoff", None, "right wheel is 130 mm across", 'mode = "seam_standoff" (its'),
    ("uturn_right_standoff", "spiral_right", "wheel is", 'side = "left" with standoff = 0.2'),
])
def test_case2_on_a_seam_it_cannot_weld_is_refused_naming_where_and_what_works(base, shape, wheel, suggest):
    with pytest.raises(ScenarioError) as exc:
        _load(base, shape, **{MODE: "singularity_avoidance"})
    msg = str(exc.value)
    assert f'{MODE} = "singularity_avoidance": the Case 2 law keeps only the distance' in msg
    assert wheel in msg and "(x = " in msg and "y = " in msg and "at t = " in msg
    assert suggest in msg and 'quality.expect = "fail"' in msg


def test_a_seam_no_mode_can_weld_says_so():
    """A spiral to R 0.1 m toward a platform on the left and toward one on the right at once does not exist;
    a full circle of R 0.1 m on the platform's side has no placement on either side."""
    seam = {"x0": 0.0, "y0": 0.0, "phi0": 0.0, "segments": [{"type": "line", "length": 0.1},
                                                             {"type": "arc", "radius": 0.1, "angle_deg": -300},
                                                             {"type": "arc", "radius": 0.1, "angle_deg": 300}]}
    with pytest.raises(ScenarioError, match="no seam_standoff placement keeps the wheels off this seam either"):
        scenario.load(SCENARIO_DIR / "uturn_right_standoff.toml").with_overrides(
            {"seam": seam, MODE: "singularity_avoidance"})


@pytest.mark.parametrize("name", ["paper_case2", "corner", "measured", "polyline", "s_curve", "straight", "zigzag",
                                  "circle", "turn_right"])
def test_the_shipped_case2_scenarios_load(name):
    """Those predicted clear load; circle and turn_right demonstrate the limit (quality.expect = "fail")."""
    s = scenario.load(SCENARIO_DIR / f"{name}.toml")
    assert s.parameters("platform_controller")["mode"] == "singularity_avoidance"
    pred = _predict(s)
    assert (pred.clearance < 0.0) == (s.quality.expect == "fail"), f"{name}: {1e3 * pred.clearance:.1f} mm"


def test_joint_1_winding_alone_is_refused():
    """The verdict's joint limits count too: the box with a wide wheel allowance fails on joint 1's turn."""
    with pytest.raises(ScenarioError, match=r"joint 1 winds to -303 deg, beyond the limits -170\.\.170 deg"):
        _load("box_standoff", **{MODE: "singularity_avoidance", "quality.wheel_clearance_min_m": -1.0})


def test_the_prediction_has_a_bounded_number_of_steps(monkeypatch):
    s = _load("box_standoff", **DEMO)
    calls = []
    real = case2_path.SeamIndex.distance
    monkeypatch.setattr(case2_path, "MAX_STEPS", 100)
    monkeypatch.setattr(case2_path.SeamIndex, "distance", lambda self, *a, **k: calls.append(1) or real(self, *a, **k))
    _predict(s)
    assert len(calls) == 2 * 101


@pytest.mark.parametrize("command", ["validate", "run"])
def test_validate_and_run_refuse_case2_on_the_box_before_the_first_step(command, tmp_path, capsys):
    out = tmp_path / "out"
    argv = [command, "box_standoff", "--set", f'{MODE}="singularity_avoidance"'] + (
        ["--out", str(out)] if command == "run" else [])
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "box_standoff.toml: " + MODE in err and "nearest s = 0.055 m" in err
    assert not (out / "results.csv").exists()


# a spiral growing from R 0.1 m to 0.38 m, turning right, away from a platform on its left (drawn by
# benchmarks/unseen_seams.py, seed 1): predicted and run, the Case 2 wheel passes 2 mm from the seam
GROWING_SPIRAL = {"x0": -0.0748, "y0": 0.1089, "phi0_deg": -144.88, "segments": [
    {"type": "line", "length": 0.0735},
    {"type": "clothoid", "length": 0.3336, "kappa_start": -10.0, "kappa_end": -2.6106}]}


def test_case2_within_the_wheel_clearance_of_the_seam_is_refused():
    """Issue 16: both wheels >= 30 mm (wheel_clearance) on the platform's side, not only off the seam line."""
    over = {"seam": GROWING_SPIRAL, MODE: "singularity_avoidance"}
    with pytest.raises(ScenarioError, match=r"the left wheel is 2 mm from the seam, nearest s = .*the check needs "
                                            r"30 mm on the platform's side"):
        _load("left_standoff", **over)
    s = _load("left_standoff", **over, **{"components.platform_controller.parameters.wheel_clearance": 0.002})
    p = {**contract.ROLES["platform_controller"].defaults(), **s.parameters("platform_controller")}
    pp = {**contract.ROLES["plant"].defaults(), **s.parameters("plant")}
    ps = {**contract.ROLES["sensor"].defaults(), **s.parameters("sensor")}
    pred = case2_path.predict(s.seam, ps["s_0"], ps["v_weld"], ps["omega_dwell"], ps["dwell_settle"], s.stop,
                              (pp["x_P0"], pp["y_P0"], pp["phi_P0"], pp["theta_1_0"]), p, 1.0)
    # the closed loop agrees: a wheel of the Case 2 platform really comes within 30 mm of the seam
    df = monolithic.simulate(s, 0.01, record_interval=0.05)
    least = min(results.seam_distance(w, s.seam, side="left")[0].min() for w in results.wheel_contacts(df, s.robot["b"]))
    assert 0.0 < pred.clearance < 0.03 and 0.0 < least < 0.03
    assert least == pytest.approx(pred.clearance, abs=1e-3)


# a spiral shrinking from R 0.41 m to 0.1 m, turning right, toward a platform on its right (drawn by
# benchmarks/unseen_seams.py, seed 13): the wheels stay 109 mm off, joint 3 takes the turn
SHRINKING_SPIRAL = {"x0": -0.1166, "y0": 0.2189, "phi0_deg": -5.58, "segments": [
    {"type": "line", "length": 0.0667},
    {"type": "clothoid", "length": 0.3042, "kappa_start": -2.427, "kappa_end": -10.0}]}


def test_joint_3_winding_is_predicted_and_refused():
    """The torch keeps its angle to the seam, so the turn the Case 2 platform does not make is joint 3's:
    refused before the run, and the closed loop run anyway does wind joint 3 as far as predicted."""
    over = {"seam": SHRINKING_SPIRAL, MODE: "singularity_avoidance"}
    with pytest.raises(ScenarioError, match=r"joint 3 winds to -175 deg, beyond the limits -170\.\.170 deg "
                                            r"\(quality\.theta_3_limits_deg\)"):
        _load("uturn_right_standoff", **over)
    s = _load("uturn_right_standoff", **over, **{"quality.expect": "fail"})
    pred = _predict(s)
    th3 = np.degrees(monolithic.simulate(s, 0.01, record_interval=0.01)["plant.theta_3"].to_numpy())
    assert th3.min() < -170.0 and pred.clearance > 0.03
    assert math.degrees(pred.theta_3[0]) == pytest.approx(th3.min(), abs=1.0)
    assert math.degrees(pred.theta_3[1]) == pytest.approx(th3.max(), abs=1.0)


# --- seam_standoff: the same prediction, its law following its plan (docs/model.md §6.9) -----------------

# a polyline with two sharp left kinks on a platform on its left (drawn by benchmarks/unseen_seams.py,
# seed 5): a plan exists on the left (the inside of the turns, §6.7), but its heading swings by about 130 deg
# within 4 s and the platform, its yaw rate bounded, lags it
S5_POLYLINE = {"points": [[-0.2838, -0.2162], [-0.27711, -0.29334], [-0.34266, -0.3213], [-0.3206, -0.38697],
                          [-0.25234, -0.36739], [-0.18806, -0.30624], [-0.13184, -0.28144]]}
STANDOFF_LEFT = {"seam": S5_POLYLINE, "start": {"on_seam": {"torch_in_platform": [0.1, -0.2]}},
                 "components": {"platform_controller": {"parameters": {
                     "mode": "seam_standoff", "side": "left", "standoff": 0.2}}}}


def _predict_mode(s):
    p = {**contract.ROLES["platform_controller"].defaults(), **s.parameters("platform_controller")}
    pp = {**contract.ROLES["plant"].defaults(), **s.parameters("plant")}
    ps = {**contract.ROLES["sensor"].defaults(), **s.parameters("sensor")}
    derived = check_platform_controller(p) if p["mode"] == "seam_standoff" else None
    return case2_path.predict(s.seam, ps["s_0"], ps["v_weld"], ps["omega_dwell"], ps["dwell_settle"], s.stop,
                              (pp["x_P0"], pp["y_P0"], pp["phi_P0"], pp["theta_1_0"]), p, SIDES[p["side"]],
                              p["mode"], derived)


def _wheels_and_joints(s, h):
    df = monolithic.simulate(s, h, record_interval=h)
    side = s.parameters("platform_controller").get("side", "right")
    least = min(results.seam_distance(w, s.seam, side=side)[0].min()
                for w in results.wheel_contacts(df, s.robot["b"]))
    return least, {k: np.degrees(df[f"plant.{k}"].to_numpy()) for k in ("theta_1", "theta_2", "theta_3")}


def test_seam_standoff_whose_platform_cannot_follow_its_plan_is_refused_before_the_run():
    """The plan keeps the wheels 150 mm off, the platform following it does not: refused (exit 2 from
    validate and run), and the closed loop run anyway does come within 30 mm, where the prediction said."""
    with pytest.raises(ScenarioError) as exc:
        scenario.from_data(STANDOFF_LEFT, "s5_polyline.toml")
    msg = str(exc.value)
    assert 'mode = "seam_standoff": the platform following its planned placement' in msg
    assert "the left wheel is 11 mm from the seam" in msg and "the check needs 30 mm" in msg
    s = scenario.from_data({**STANDOFF_LEFT, "quality": {"expect": "fail"}}, "s5_polyline.toml")
    pred = _predict_mode(s)
    least, _ = _wheels_and_joints(s, 0.02)
    assert least < 0.03 and least == pytest.approx(pred.clearance, abs=2e-3)


@pytest.mark.parametrize("name", ["turn_right_standoff", "left_standoff", "corner_standoff"])
def test_the_seam_standoff_prediction_is_the_closed_loop(name):
    """Shipped seam_standoff scenarios load (predicted clear), and the prediction is the closed loop's
    least wheel clearance to 3 mm and its joint ranges to 2 deg."""
    s = scenario.load(SCENARIO_DIR / f"{name}.toml")
    pred = _predict_mode(s)
    least, th = _wheels_and_joints(s, 0.01)
    assert pred.clearance == pytest.approx(least, abs=3e-3) and least > 0.03
    for k, (lo, hi) in (("theta_1", pred.theta_1), ("theta_2", pred.theta_2), ("theta_3", pred.theta_3)):
        assert math.degrees(lo) == pytest.approx(th[k].min(), abs=2.0), k
        assert math.degrees(hi) == pytest.approx(th[k].max(), abs=2.0), k


@pytest.mark.slow
def test_the_side_whose_searched_plan_the_platform_follows_welds():
    """s5's polyline on the right: no plan by the chords or the swing, a searched one (§6.7) that the
    prediction passes and the closed loop follows, wheels >= 30 mm and theta_2 in band."""
    right = {"seam": S5_POLYLINE, "start": {"on_seam": {}}, "components": {"platform_controller": {"parameters": {
        "mode": "seam_standoff", "side": "right", "standoff": 0.34}}}}
    s = scenario.from_data(right, "s5_polyline.toml")
    pred = _predict_mode(s)
    least, th = _wheels_and_joints(s, 0.02)
    assert least >= 0.03 and pred.clearance >= 0.03
    assert 30.0 <= th["theta_2"].min() and th["theta_2"].max() <= 150.0
    assert -170.0 <= th["theta_3"].min() and th["theta_3"].max() <= 170.0


# --- what a refusal suggests is predicted first (docs/model.md §6.9, the suggestion checked) ---------------

def test_a_start_moved_to_the_other_side_is_the_loaders_start_there():
    """start_on_side: the torch where the scenario starts it, the platform as [start.on_seam] with that side's
    torch_in_platform puts it (the start the prediction of a suggested side runs from)."""
    from weldcosim.scenario.start import start_on_side
    right = {"seam": S5_POLYLINE, "start": {"on_seam": {}}, "components": {"platform_controller": {"parameters": {
        "mode": "seam_standoff", "side": "right", "standoff": 0.34}}}}
    s = scenario.from_data(right, "s5_polyline.toml")
    left = scenario.from_data({**STANDOFF_LEFT, "quality": {"expect": "fail"}}, "s5_polyline.toml")
    want = (left.start["x_P"], left.start["y_P"], left.start["phi_P"], left.start["theta"][0])
    assert start_on_side(s, "left") == pytest.approx(want, abs=1e-12)
    assert start_on_side(s, "right") == (s.start["x_P"], s.start["y_P"], s.start["phi_P"], s.start["theta"][0])
    back = start_on_side(left, "right")
    assert back == pytest.approx((s.start["x_P"], s.start["y_P"], s.start["phi_P"], s.start["theta"][0]), abs=1e-12)


def test_a_placement_refusal_suggests_a_side_only_where_its_run_is_predicted_to_pass():
    """The spiral toward a platform on the right has no placement there; the left has a plan, and its run is
    predicted with 64 mm: suggested by default (30 mm asked), not where the scenario asks 120 mm.  Before, the
    placement check suggested the left either way, and the loader then refused that suggestion's run."""
    base = scenario.load(SCENARIO_DIR / "uturn_right_standoff.toml")
    with pytest.raises(ScenarioError) as exc:
        base.with_overrides({"seam": SHAPES["spiral_right"]})
    assert 'side = "left" with standoff = 0.2 works (the platform started on that side)' in str(exc.value)
    strict = {"seam": SHAPES["spiral_right"], "quality.wheel_clearance_min_m": 0.12}
    with pytest.raises(ScenarioError) as exc:
        base.with_overrides(strict)
    msg = str(exc.value)
    assert "side = 'right': expected a placement that keeps the wheels off the seam (at s = " in msg
    assert 'side = "left" with standoff' not in msg and "works" not in msg
    assert "the left side (standoff 0.2 m): a plan, but its run is predicted to fail (at t = " in msg
    assert "the right wheel is 64 mm from the seam" in msg and "no side verified" in msg
    assert "v_turn_max = 0.025 m/s: no plan" in msg           # the faster speed bound was tried too
    # and the side it no longer suggests is indeed refused by the loader, for the run predicted
    left = {**strict, "start.on_seam.torch_in_platform": [0.1, -0.2],
            "components.platform_controller.parameters.side": "left",
            "components.platform_controller.parameters.standoff": 0.2}
    with pytest.raises(ScenarioError, match="the right wheel is 64 mm from the seam.*the check needs 120 mm"):
        base.with_overrides(left)
    base.with_overrides({k: v for k, v in left.items() if k != "quality.wheel_clearance_min_m"})     # 30 mm: loads


def test_case2_suggests_the_standoff_mode_only_where_its_run_is_predicted_to_pass():
    """s5's polyline with a Case 2 platform on the left: seam_standoff on the left has a plan but its run is
    predicted 11 mm from the seam (refused, above); the refusal suggested it all the same, now the right, whose
    run is predicted clear and loads."""
    case2 = {**STANDOFF_LEFT, "components": {"platform_controller": {"parameters": {
        "mode": "singularity_avoidance", "side": "left", "standoff": 0.2}}}}
    with pytest.raises(ScenarioError) as exc:
        scenario.from_data(case2, "s5_polyline.toml")
    msg = str(exc.value)
    assert f'{MODE} = "singularity_avoidance": the Case 2 law' in msg
    assert f'set {MODE} = "seam_standoff", side = "right" with standoff = 0.34 (its placement' in msg
    assert "its run is predicted to pass" in msg
    with pytest.raises(ScenarioError):         # what it suggested before
        scenario.from_data(STANDOFF_LEFT, "s5_polyline.toml")
    right = {"seam": S5_POLYLINE, "start": {"on_seam": {}}, "components": {"platform_controller": {"parameters": {
        "mode": "seam_standoff", "side": "right", "standoff": 0.34}}}}
    scenario.from_data(right, "s5_polyline.toml")


def test_a_seam_standoff_refusal_suggests_the_other_side_its_prediction_passes():
    """s5's polyline, seam_standoff on the left, refused for its predicted run: the right is suggested, having a
    plan and a run predicted clear from a start on the right; where the scenario asks more clearance than that run
    keeps, the refusal says so instead of suggesting it."""
    with pytest.raises(ScenarioError) as exc:
        scenario.from_data(STANDOFF_LEFT, "s5_polyline.toml")
    msg = str(exc.value)
    assert 'side = "right" with standoff = 0.34 works (its plan, and its run predicted from a start on that side)' in msg
    with pytest.raises(ScenarioError) as exc:
        scenario.from_data({**STANDOFF_LEFT, "quality": {"wheel_clearance_min_m": 0.2}}, "s5_polyline.toml")
    msg = str(exc.value)
    assert 'side = "right" with standoff' not in msg
    assert "the right side (standoff 0.34 m): a plan, but its run is predicted to fail (at t = " in msg
    assert "weld this seam in parts" in msg
