"""Corners down to zero radius: the corner segment, polylines, the reference's time law
(docs/model.md §7.2) and the welds on sharp corners in both platform modes."""
import math

import numpy as np
import pytest

from weldcosim import scenario
from weldcosim.laws.seam import PAPER_SEAM, Seam, SeamError
from weldcosim.laws.timing import DWELL_SETTLE, OMEGA_DWELL, RAMP_TIME, TimeLaw
from weldcosim.results import corner_summary, format_corners
from weldcosim.scenario import ScenarioError
from weldcosim.scenario.seams import polyline_spec, read_polyline_csv

MM = 1e-3
V = 0.0075


def seam(*segs, phi0=0.0):
    return Seam({"x0": 0.0, "y0": 0.0, "phi0": phi0, "segments": list(segs)})


LINE = {"type": "line", "length": 0.1}
BOX = seam(LINE, {"type": "corner", "angle_deg": 90}, LINE, {"type": "corner", "angle": math.pi / 2}, LINE,
           {"type": "corner", "angle_deg": 90, "turn": "left"}, LINE)


# ---------------------------------------------------------------- the corner segment

def test_corner_forms_agree_and_turn_the_heading():
    a = seam(LINE, {"type": "corner", "angle_deg": -30}, LINE)
    b = seam(LINE, {"type": "corner", "angle": -math.pi / 6}, LINE)
    c = seam(LINE, {"type": "corner", "angle_deg": 30, "turn": "right"}, LINE)
    for s in (a, b, c):
        assert s.corners == [(pytest.approx(0.1), pytest.approx(-math.pi / 6))]
        assert s.length == pytest.approx(0.2)
        assert s.at(0.1)[2] == pytest.approx(-math.pi / 6) and s.at(0.1 - 1e-9)[2] == pytest.approx(0.0)
        assert s.end[:2] == pytest.approx((0.1 + 0.1 * math.cos(math.pi / 6), -0.05))
    assert BOX.end == pytest.approx((0.0, 0.0, 1.5 * math.pi), abs=1e-12)


@pytest.mark.parametrize("corner,match", [
    ({"type": "corner", "angle_deg": 180}, r"segments\[1\]\.angle_deg.*less than 180"),
    ({"type": "corner", "angle_deg": -200}, r"segments\[1\]\.angle_deg"),
    ({"type": "corner", "angle": 0.0}, r"segments\[1\]\.angle: expected a corner of more than 0"),
    ({"type": "corner"}, r"segments\[1\]: missing key 'angle_deg'"),
    ({"type": "corner", "angle_deg": -30, "turn": "left"}, r"angle_deg: with 'turn', give the angle unsigned"),
    ({"type": "corner", "angle_deg": 30, "turn": "up"}, r"segments\[1\]\.turn"),
    ({"type": "corner", "angle_deg": 30, "radius": 0.01}, r"unknown key\(s\) \['radius'\] for a corner"),
    ({"type": "corner", "angle_deg": 30, "angle": 0.5}, r"either 'angle' or 'angle_deg'"),
])
def test_bad_corners_are_refused_naming_the_key(corner, match):
    with pytest.raises(SeamError, match=match):
        seam(LINE, corner, LINE)


@pytest.mark.parametrize("segs", [
    [{"type": "corner", "angle_deg": 30}, LINE],
    [LINE, {"type": "corner", "angle_deg": 30}],
    [LINE, {"type": "corner", "angle_deg": 30}, {"type": "corner", "angle_deg": 30}, LINE],
])
def test_a_corner_sits_between_two_segments(segs):
    with pytest.raises(SeamError, match="between two segments of positive length"):
        seam(*segs)


# ---------------------------------------------------------------- the time law (docs/model.md §7.2)
# the unramped law (ramp = 0) here; the ramp is tests/test_ramp.py's

def test_dwell_lasts_angle_over_rate_then_settles():
    law = TimeLaw(BOX, 0.0, V, 0.25, 2.0, 0.0)
    assert not law.uniform
    corners = law.corners()
    assert [c["s_m"] for c in corners] == pytest.approx([0.1, 0.2, 0.3])
    for k, c in enumerate(corners):
        assert c["turn_end_s"] - c["dwell_start_s"] == pytest.approx((math.pi / 2) / 0.25)
        assert c["dwell_end_s"] - c["turn_end_s"] == pytest.approx(2.0)
        assert c["dwell_start_s"] == pytest.approx((k + 1) * 0.1 / V + k * (2 * math.pi + 2.0))
        mid = law.reference(0.5 * (c["dwell_start_s"] + c["turn_end_s"]))
        assert mid[3] == c["s_m"] and mid[4] == 0.0 and mid[5] == pytest.approx(0.25)
        assert mid[2] == pytest.approx(k * math.pi / 2 + math.pi / 4)
        settle = law.reference(0.5 * (c["turn_end_s"] + c["dwell_end_s"]))
        assert settle[4] == 0.0 and settle[5] == 0.0 and settle[2] == pytest.approx((k + 1) * math.pi / 2)
    assert law.end_time == pytest.approx(0.4 / V + 3 * (2 * math.pi + 2.0))
    assert law.reference(law.end_time + 1.0)[3:] == (BOX.length, 0.0, 0.0, True)


def test_reference_is_continuous_and_s_monotone():
    s = seam(LINE, {"type": "corner", "angle_deg": -120}, LINE,
             {"type": "arc", "radius": 0.001, "angle_deg": 90}, {"type": "clothoid", "length": 0.02,
                                                                 "kappa_start": 500.0, "kappa_end": -500.0}, LINE)
    law = s.time_law(0.0, V, OMEGA_DWELL, DWELL_SETTLE)
    dt = 1e-3
    t = np.arange(0.0, law.end_time + 1.0, dt)
    ref = np.array([law.reference(x)[:6] for x in t])
    assert np.all(np.diff(ref[:, 3]) >= 0.0)                              # s never goes back
    step = np.hypot(np.diff(ref[:, 0]), np.diff(ref[:, 1]))
    assert step.max() <= V * dt * (1 + 1e-6)                               # |dR/dt| <= v_weld
    dphi = np.abs(np.diff(ref[:, 2]))
    assert dphi.max() <= OMEGA_DWELL * dt * (1 + 1e-6)                     # the heading turns at most at the bound
    assert np.abs(ref[:, 5]).max() <= OMEGA_DWELL * (1 + 1e-12)           # |omega_R| = |v_R kappa| <= omega_dwell
    # the yaw rate is the heading's derivative (between samples with no break between them)
    same = ref[1:, 5] == ref[:-1, 5]
    assert same.mean() > 0.9                # 4 % of the samples are in the ramps (0.5 s at each of 7 jumps)
    assert np.allclose((np.diff(ref[:, 2]) / dt)[same], ref[:-1, 5][same], atol=OMEGA_DWELL * 1e-3)
    # and everywhere, ramps included, its mean over the sample (linear in t in a ramp)
    assert np.allclose(np.diff(ref[:, 2]) / dt, 0.5 * (ref[1:, 5] + ref[:-1, 5]), atol=OMEGA_DWELL * 1e-3)


def test_a_tight_arc_takes_the_time_of_its_corner():
    for r in (0.02, 0.005, 0.001):
        arc = seam(LINE, {"type": "arc", "radius": r, "angle_deg": 90}, LINE)
        law = arc.time_law(0.0, V, 0.25, 0.0, 0.0)
        assert law.time_at(0.1 + r * math.pi / 2) - law.time_at(0.1) == pytest.approx((math.pi / 2) / 0.25)
        mid = law.reference(law.time_at(0.1) + 1.0)
        assert mid[4] == pytest.approx(0.25 * r) and mid[5] == pytest.approx(0.25)
    sharp = seam(LINE, {"type": "corner", "angle_deg": 90}, LINE).time_law(0.0, V, 0.25, 0.0, 0.0)
    assert sharp.corners()[0]["turn_end_s"] - sharp.corners()[0]["dwell_start_s"] == pytest.approx(math.pi / 2 / 0.25)


def test_a_clothoid_slows_where_its_curvature_passes_the_bound():
    cl = seam(LINE, {"type": "clothoid", "length": 0.01, "kappa_start": 0.0, "kappa_end": 100.0}, LINE)
    law = cl.time_law(0.0, V, 0.25, 0.0, 0.0)
    k_c = 0.25 / V                     # 33.3 1/m: slowed beyond it
    u = np.linspace(0.0, 0.01, 201)
    # dt/ds = max(1/v, kappa/omega) with kappa = 1e4 s: integrated by hand
    t_hand = 0.1 / V + np.where(u <= k_c / 1e4, u / V, k_c / 1e4 / V + (1e4 * (u ** 2 - (k_c / 1e4) ** 2) / 2) / 0.25)
    assert [law.time_at(0.1 + x) for x in u] == pytest.approx(t_hand, rel=1e-12, abs=1e-9)
    for x, tt in zip(u[1:-1], t_hand[1:-1]):
        assert law.reference(tt)[3] == pytest.approx(0.1 + x, abs=1e-12)


def test_seams_within_the_bound_keep_the_uniform_law_bit_for_bit():
    s = Seam(PAPER_SEAM)
    law = s.time_law(0.01, V)
    assert law.uniform and law.end_time == (s.length - 0.01) / V
    for t in (0.0, 3.3, 20.0, 77.7, 500.0):
        x, y, phi, s_R, v_R, omega_R, end = s.reference(0.01, V, t)
        ss = min(0.01 + V * t, s.length)
        assert s_R == ss and (x, y, phi) == s.at(ss)[:3] and v_R == (0.0 if end else V)


def test_a_start_at_or_after_a_corner_does_not_dwell_there():
    at = BOX.time_law(0.1, V, 0.25, 2.0, 0.0)
    assert [c["s_m"] for c in at.corners()] == pytest.approx([0.2, 0.3])
    assert at.reference(0.0)[2] == pytest.approx(math.pi / 2) and at.reference(0.0)[4] == V
    assert at.end_time == pytest.approx(0.3 / V + 2 * (2 * math.pi + 2.0))
    assert at.time_at(0.2) == pytest.approx(0.1 / V)


# ---------------------------------------------------------------- polylines

def test_polyline_spec_joins_collinear_vertices_and_refuses_reversals(tmp_path):
    spec = polyline_spec([(0, 0), (0.05, 0), (0.1, 0), (0.1, 0.1), (0.2, 0.2)], "pts")
    assert [g["type"] for g in spec["segments"]] == ["line", "corner", "line", "corner", "line"]
    assert spec["segments"][0]["length"] == pytest.approx(0.1)
    assert [g["angle"] for g in spec["segments"][1::2]] == pytest.approx([math.pi / 2, -math.pi / 4])
    assert Seam(spec).end[:2] == pytest.approx((0.2, 0.2))
    with pytest.raises(ScenarioError, match=r"pts\[1\]: the polyline doubles back"):
        polyline_spec([(0, 0), (0.1, 0), (0.05, 0)], "pts")
    with pytest.raises(ScenarioError, match=r"pts\[2\]: repeated vertex"):
        polyline_spec([(0, 0), (0.1, 0), (0.1, 0)], "pts")
    with pytest.raises(ScenarioError, match="at least 2 vertices"):
        polyline_spec([(0, 0)], "pts")
    p = tmp_path / "v.csv"
    p.write_text("X_mm,Y_mm,note\n0,0,a\n100,0,b\n100,50,c\n")
    assert np.allclose(read_polyline_csv(p, ("x_mm", "y_mm"), "mm"), [(0, 0), (0.1, 0), (0.1, 0.05)])
    p.write_text("x,y\n0,0\n1,oops\n")
    with pytest.raises(ScenarioError, match=r"v.csv: line 3: expected numbers"):
        read_polyline_csv(p)


def _scenario(tmp_path, seam_toml, mode="singularity_avoidance", name="s"):
    p = tmp_path / f"{name}.toml"
    p.write_text(f'name = "{name}"\n[seam]\n{seam_toml}\n[start.on_seam]\n'
                 f'[components.platform_controller.parameters]\nmode = "{mode}"\n[run]\nstep = 0.01\n')
    return scenario.load(p)


def test_a_scenario_takes_points_or_a_polyline_csv(tmp_path):
    (tmp_path / "v.csv").write_text("x,y\n0,0\n100,0\n100,80\n")
    a = _scenario(tmp_path, 'points = [[0.0, 0.0], [0.1, 0.0], [0.1, 0.08]]', name="a")
    b = _scenario(tmp_path, 'polyline = "v.csv"\nunit = "mm"', name="b")
    assert np.allclose(a.seam.corners, b.seam.corners) and a.seam.length == pytest.approx(b.seam.length)
    # the dwell's start, its turn's end and the restart ramped (a ramp each)
    assert a.stop == pytest.approx(0.18 / V + math.pi / 2 / OMEGA_DWELL + DWELL_SETTLE + 3 * RAMP_TIME)
    assert a.curvature_jump_times() == []
    with pytest.raises(ScenarioError, match=r"seam\.points: expected a list of vertices"):
        _scenario(tmp_path, 'points = [[0.0, 0.0], [0.1]]', name="c")
    with pytest.raises(ScenarioError, match=r"seam\.spacing: unknown key; allowed: points, unit"):
        _scenario(tmp_path, 'points = [[0.0, 0.0], [0.1, 0.0]]\nspacing = 0.1', name="d")
    with pytest.raises(ScenarioError, match=r"weld\.omega_dwell: expected a yaw rate in rad/s"):
        scenario.load(tmp_path / "a.toml").with_overrides({"weld.omega_dwell": 30.0})
    slow = scenario.load(tmp_path / "a.toml").with_overrides({"weld.omega_dwell": 0.1, "weld.dwell_settle": 0.0})
    assert slow.stop == pytest.approx(0.18 / V + math.pi / 2 / 0.1 + 2 * RAMP_TIME)   # the turn's end is the restart
    assert slow.parameters("sensor")["omega_dwell"] == 0.1 and slow.parameters("sensor")["dwell_settle"] == 0.0


def test_summary_lists_each_corner_and_its_dwell():
    corners = corner_summary(BOX.time_law(0.0, V).corners(), 30.0)
    assert [c["reached"] for c in corners] == [True, False, False]
    assert corners[0]["angle_deg"] == pytest.approx(90.0) and corners[0]["x_m"] == pytest.approx(0.1)
    lines = format_corners(corners)
    assert len(lines) == 3 and "+90.0 deg" in lines[0] and "dwell 13.58 .. 22.87 s" in lines[0]
    assert "(not reached)" in lines[2]


# ---------------------------------------------------------------- the welds

def _figures(df):
    t = df["time"].to_numpy()
    late = t > 0.0
    e2 = np.abs(df["sensor.e_2"].to_numpy())[late].max()
    e3 = np.degrees(np.abs(df["sensor.e_3"].to_numpy()))[late].max()
    w = np.abs(df[["platform_controller.omega_rW", "platform_controller.omega_lW"]].to_numpy()).max()
    return e2, e3, w


SEAMS = {
    "kinks_30_90": 'points = [[0.0, 0.0], [0.08, 0.0], [0.15, 0.04], [0.15, 0.12], [0.25, 0.12]]',
    "arcs_1mm": ('x0 = 0.0\ny0 = 0.0\nphi0 = 0.0\nsegments = [{ type = "line", length = 0.08 }, '
                 '{ type = "arc", radius = 0.001, angle_deg = 90 }, { type = "line", length = 0.06 }, '
                 '{ type = "arc", radius = 0.001, angle_deg = -90 }, { type = "line", length = 0.06 }]'),
}


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(SEAMS))
@pytest.mark.parametrize("mode", ["singularity_avoidance", "seam_standoff"])
@pytest.mark.parametrize("scheme,h", [("gauss-seidel", 0.01), ("jacobi", 0.01), ("gauss-seidel", 0.02),
                                      ("jacobi", 0.02)])
def test_monolithic_welds_sharp_corners(tmp_path, name, mode, scheme, h):
    from weldcosim.monolithic import simulate
    s = _scenario(tmp_path, SEAMS[name], mode).with_overrides({"run.scheme": scheme, "run.step": h})
    e2, e3, w = _figures(simulate(s, h, scheme=scheme, record_interval=h))
    assert e2 <= 0.15 * MM and e3 <= 1.0 and w <= 10.0


@pytest.mark.slow
@pytest.mark.parametrize("name,mode", [(n, m) for n in ("polyline", "box_standoff", "kinks_30_90", "arcs_1mm")
                                       for m in ("singularity_avoidance", "seam_standoff")
                                       if (n, m) != ("box_standoff", "singularity_avoidance")])   # below
@pytest.mark.parametrize("scheme,h", [("gauss-seidel", 0.01), ("jacobi", 0.01), ("jacobi", 0.02)])
def test_fmus_weld_sharp_corners(tmp_path, fmu_dir, name, mode, scheme, h):
    """The issue's acceptance through the FMUs: lateral <= 0.15 mm, torch angle, wheels, the verdict."""
    from weldcosim.runner import run_scenario
    s = (scenario.load(scenario.SCENARIO_DIR / f"{name}.toml") if name in ("polyline", "box_standoff")
         else _scenario(tmp_path, SEAMS[name]))
    s = s.with_overrides({"components.platform_controller.parameters.mode": mode, "run.scheme": scheme,
                          "run.step": h})
    res = run_scenario(s, tmp_path / "out", fmu_dir=fmu_dir, figures=False, log=lambda *a: None)
    v = res.summary["verdict"]
    assert v["passed"], v["failed"]
    items = {it["name"]: it for it in v["items"]}
    assert items["lateral_error_m"]["worst"] <= 0.15 * MM
    assert items["torch_angle_error_deg"]["worst"] <= 1.0
    assert items["wheel_speed_rad_s"]["worst"] <= 10.0
    assert res.summary["seam_end_reached"] and len(res.summary.get("corners", [])) == len(s.seam.corners)


@pytest.mark.slow
def test_case2_on_a_closed_box_tracks_but_winds_its_first_joint(tmp_path, fmu_dir):
    """The known limit of the Case 2 law (it keeps the wrist's distance, not its direction):
    round a closed box the torch tracks within tolerance, the wheels within limits, but
    joint 1 winds by a turn and the platform, inside the box, crosses the seam already
    welded.  box_standoff's own mode keeps its side (test_fmus_weld_sharp_corners).  The pre-run
    check refuses this run (tests/test_case2_path.py); as a demonstration (quality.expect = "fail")
    it runs, and fails as predicted."""
    from weldcosim.runner import run_scenario
    s = scenario.load(scenario.SCENARIO_DIR / "box_standoff.toml").with_overrides(
        {"components.platform_controller.parameters.mode": "singularity_avoidance", "quality.expect": "fail"})
    res = run_scenario(s, tmp_path / "out", fmu_dir=fmu_dir, figures=False, log=lambda *a: None)
    items = {it["name"]: it for it in res.summary["verdict"]["items"]}
    assert items["lateral_error_m"]["worst"] <= 0.15 * MM and items["torch_angle_error_deg"]["worst"] <= 1.0
    assert items["wheel_speed_rad_s"]["ok"] and items["tracking_error_m"]["ok"]
    assert set(res.summary["verdict"]["failed"]) == {"theta_1_deg", "theta_3_deg", "wheel_clearance_m"}


# ---------------------------------------------------------------- the Case 2 law at a dwell (docs/model.md §7.2)

def test_swing_about_tip_is_the_wrists_velocity_about_the_torch_beyond_omega_follow():
    from weldcosim.laws import arm, avoidance
    th = (0.9, 1.6, -1.2)
    assert avoidance.swing_about_tip(*th, 0.15, 0.2, 0.07) == (0.0, 0.0)
    vx, vy = avoidance.swing_about_tip(*th, 0.25, 0.2, 0.07)
    # J3 - E from forward kinematics, turned by 90 deg and scaled by the excess rate
    xe, ye, _ = arm.forward(*th, 0.25, 0.15, 0.07)
    xj, yj = arm.wrist(th[0], th[1], 0.25, 0.15)
    assert (vx, vy) == pytest.approx((-0.05 * (yj - ye), 0.05 * (xj - xe)), rel=1e-12)
    assert avoidance.swing_about_tip(*th, -0.25, 0.2, 0.07) == pytest.approx((-vx, -vy))


def test_slow_heading_falls_in_proportion_below_v_heading_min_and_is_exact_above():
    from weldcosim.laws import avoidance
    assert avoidance.steer(0.003, 0.004, 0.5, 0.004) == avoidance.steer(0.003, 0.004, 0.5)   # |v_d| = 5 mm/s
    v, w = avoidance.steer(0.0006, 0.0008, 0.5, 0.004)                                    # 1 mm/s
    assert v == 0.0006 and w == pytest.approx(0.25 * 0.5 * math.atan2(0.0008, 0.0006))
    assert avoidance.slow_heading(0.0, 0.0, 0.004) == 0.0 and avoidance.slow_heading(1.0, 0.0, 0.0) == 1.0


def test_paper_case2_is_unchanged_by_the_dwell_rules():
    """Both rules are no-ops on the paper's seam: the same floats with them off."""
    from weldcosim.monolithic import simulate
    s = scenario.load(scenario.SCENARIO_DIR / "paper_case2.toml").with_overrides({"run.stop": 30.0})
    off = s.with_overrides({"components.platform_controller.parameters.omega_follow": 100.0,
                            "components.platform_controller.parameters.v_heading_min": 0.0})
    assert simulate(s, 0.01).equals(simulate(off, 0.01))


# ---------------------------------------------------------------- the step-aware dwell rate (docs/model.md §7.2)

def test_the_default_dwell_rate_turns_at_most_5_mrad_per_step_under_jacobi(tmp_path):
    from weldcosim.laws.timing import OMEGA_DWELL, default_omega_dwell
    assert default_omega_dwell(0.05, False, True) == OMEGA_DWELL == default_omega_dwell(0.02, True, True)
    assert default_omega_dwell(0.05, True, True) == pytest.approx(0.1) == 0.005 / 0.05
    assert default_omega_dwell(0.001, True, True) == OMEGA_DWELL == default_omega_dwell(0.05, True, False)
    s = scenario.load(scenario.SCENARIO_DIR / "polyline.toml")
    j = s.with_overrides({"run.scheme": "jacobi", "run.step": 0.05})
    assert s.omega_dwell == OMEGA_DWELL and j.omega_dwell == pytest.approx(0.1)
    assert j.parameters("sensor")["omega_dwell"] == pytest.approx(0.1) and j.stop > s.stop
    given = s.with_overrides({"run.scheme": "jacobi", "run.step": 0.05, "weld.omega_dwell": 0.25})
    assert given.omega_dwell == 0.25         # a rate the scenario gives is kept
    fillets = scenario.load(scenario.SCENARIO_DIR / "corner.toml").with_overrides({"run.scheme": "jacobi",
                                                                                  "run.step": 0.05})
    assert fillets.omega_dwell == OMEGA_DWELL     # no corners: arcs only (docs/model.md §7.2)


@pytest.mark.slow
@pytest.mark.parametrize("name,mode", [("polyline", "singularity_avoidance"), ("box_standoff", "seam_standoff")])
def test_corners_at_50_ms_under_jacobi_keep_the_torch_angle(name, mode, monolithic_run):
    """Issue 16: at H = 50 ms under Jacobi the torch angle stayed 1.7-1.8 deg at the corners (0.25 rad/s);
    with the step's dwell rate (0.1 rad/s) <= 1 deg, lateral error <= 0.15 mm, the run complete."""
    s = scenario.load(scenario.SCENARIO_DIR / f"{name}.toml").with_overrides(
        {"components.platform_controller.parameters.mode": mode, "run.scheme": "jacobi", "run.step": 0.05})
    df = monolithic_run(s, 0.05, scheme="jacobi", record_interval=0.05)      # the coupling matrix's run too
    t = df["time"].to_numpy()
    late = t > 10.0
    assert t[-1] == pytest.approx(s.stop, abs=0.05)
    assert np.degrees(np.abs(df["sensor.e_3"].to_numpy()))[late].max() <= 1.0
    assert np.abs(df["sensor.e_2"].to_numpy())[late].max() <= 0.15 * MM


# ---------------------------------------------------------------- changes of the reference read late (§8.9)

@pytest.mark.parametrize("name", ["corner", "zigzag_standoff", "polyline"])
@pytest.mark.parametrize("h", [0.01, 0.05])
def test_under_jacobi_the_torch_is_back_on_the_continuous_loop_two_samples_after_each_change(name, h, monolithic_run):
    """docs/model.md §8.9: a fillet's start or end, a dwell's start, turn end and restart fall inside a step,
    and Jacobi reads them a step late.  The two samples after each change are off the exact continuous loop
    (no look-ahead); every other sample is on it to 2 um (before this: 0.05-0.43 mm, the heading lag of the
    missed change left as a lateral offset)."""
    from weldcosim import monolithic
    s = scenario.load(scenario.SCENARIO_DIR / f"{name}.toml").with_overrides(
        {"run.scheme": "jacobi", "run.step": h, "run.output_interval": h})
    df = monolithic_run(s, h, record_interval=h, scheme="jacobi")       # corner, polyline: the coupling matrix's too
    t = df["time"].to_numpy()
    ref = monolithic.continuous_torch_path(s, t)
    d = np.hypot(df["plant.x_E"].to_numpy() - ref[:, 0], df["plant.y_E"].to_numpy() - ref[:, 1])
    ps = s.parameters("sensor")
    vw = np.array([s.seam.reference(ps["s_0"], ps["v_weld"], ti, ps["omega_dwell"], ps["dwell_settle"])[4:6]
                   for ti in t])
    changed = np.r_[False, np.any(vw[1:] != vw[:-1], axis=1)]     # a change inside the step ending there
    near = changed | np.r_[False, changed[:-1]]
    assert changed.sum() >= 3
    assert d[~near].max() < 2e-6
    assert d.max() < 2.0 * 0.0075 * h + 1e-6      # the samples after a change: at most 2 v_weld H off
