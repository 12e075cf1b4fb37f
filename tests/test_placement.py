"""The planned placement of seam_standoff and the pre-run placement check (docs/model.md §6.7, §6.8;
issue 16 item 4): the pure laws, closed loops on tight turns and spirals, and the refusal."""
import math

import numpy as np
import pytest

from weldcosim import monolithic, results, scenario
from weldcosim.cli import main
from weldcosim.laws import avoidance, placement, standoff, timing
from weldcosim.laws.seam import Seam
from weldcosim.paths import SCENARIO_DIR
from weldcosim.scenario.seams import polyline_spec

L1, L2, L3, B, WC = 0.250, 0.150, 0.070, 0.105, 0.03
R90 = math.hypot(L1, L2)
PAR = dict(theta_saf=math.pi / 6, v_comp_in=0.005, v_comp_out=0.010, k_phi=0.5, delta=math.radians(5.0),
           heading_max=math.radians(70.0), omega_max=0.2, v_steer=0.0005)


def _line(length):
    return {"type": "line", "length": length}


def _arc(radius, deg):
    return {"type": "arc", "radius": radius, "angle_deg": deg}


def _seam(*segments):
    return {"x0": 0.0, "y0": 0.0, "phi0": 0.0, "segments": list(segments)}


# the class of seams of issue 16 item 4, none of them a shipped file
SHAPES = {
    "uturn_right": _seam(_line(0.3), _arc(0.3, -180), _line(0.3)),
    "uturn_left": _seam(_line(0.3), _arc(0.3, 180), _line(0.3)),
    "spiral_left": _seam(_line(0.1), {"type": "clothoid", "length": 0.8, "kappa_start": 2.0, "kappa_end": 10.0}),
    "spiral_right": _seam(_line(0.1), {"type": "clothoid", "length": 0.8, "kappa_start": -2.0, "kappa_end": -10.0}),
    "s_bend": _seam(_line(0.15), _arc(0.15, 90), _arc(0.15, -90), _line(0.15)),
    "s_bend_mirrored": _seam(_line(0.15), _arc(0.15, -90), _arc(0.15, 90), _line(0.15)),
    "uturn_right_tighter": _seam(_line(0.2), _arc(0.25, -180), _line(0.2)),
}
# (shape, side): feasible; the spirals turning toward the platform's side are not (a 0.1 m radius
# holds no platform with its wheels 30 mm off the seam)
FEASIBLE = [(n, s) for n in SHAPES for s in ("right", "left")
            if (n, s) not in {("spiral_left", "left"), ("spiral_right", "right")}]
STANDOFF = {"right": 0.34, "left": 0.20}


def _brute_distance(points, seam, side):
    """Signed distance to the seam by brute force (results.seam_distance, an independent implementation)."""
    return results.seam_distance(np.asarray(points), seam, spacing=0.0005, side=side)[0]


@pytest.mark.parametrize("name,side", FEASIBLE)
def test_the_plan_keeps_the_wheels_off_the_whole_seam_and_theta_2_in_range(name, side):
    """Every planned placement, and between the samples, is b + wheel_clearance from the whole seam on its
    side (so both wheels are wheel_clearance off it, whatever the heading), and its theta_2 is in
    [50, 130] deg (the verdict's band is [30, 150])."""
    seam = Seam(SHAPES[name])
    sign = -1.0 if side == "right" else 1.0
    p = placement.plan(seam, sign, STANDOFF[side], L1, L2, L3, B, WC)
    pts = []
    for s in np.linspace(0.0, seam.length, 1201):
        g, r, *_ = p.at(float(s))
        x, y, phi, _ = seam.at(float(s))
        pts.append(placement._place((x, y, phi), L3, g, r))
        t2 = math.degrees(math.acos((r * r - L1 * L1 - L2 * L2) / (2 * L1 * L2)))
        assert 50.0 - 1e-9 <= t2 <= 130.0 + 1e-9, f"{name}, {side}: theta_2 {t2:.1f} deg at s = {s:.3f} m"
    d = _brute_distance(pts, seam, side)
    assert d.min() >= B + WC - 1e-3, f"{name}, {side}: the plan comes {1e3 * d.min():.1f} mm near the seam"
    assert p.clearance >= B + WC


def test_on_a_straight_the_plan_is_the_nominal_placement():
    """Far from any turn the plan is docs/model.md §6.5's target: theta_2 = 90 deg, P at the standoff d
    from the seam on its side, a behind the torch; the path parallel to the seam (psi = 0)."""
    seam = Seam(_seam(_line(1.0)))
    for side, sign in (("right", -1.0), ("left", 1.0)):
        d = STANDOFF[side]
        p = placement.plan(seam, sign, d, L1, L2, L3, B, WC)
        g, r, psi, dg, dr, dpsi = p.at(0.5)
        assert r == pytest.approx(R90, rel=1e-12) and (dg, dr, dpsi) == pytest.approx((0.0, 0.0, 0.0), abs=1e-12)
        assert g == pytest.approx(placement.nominal_bearing(d, sign, L1, L2, L3), abs=1e-12)
        x, y = placement._place((0.5, 0.0, 0.0), L3, g, r)
        assert y == pytest.approx(sign * d, abs=1e-9)
        assert x == pytest.approx(0.5 - standoff.trail(d, sign, L1, L2, L3), abs=1e-9)
        assert psi == pytest.approx(0.0, abs=1e-9)


def test_with_the_nominal_placement_the_planned_law_is_the_local_law(monkeypatch):
    """On the nominal placement with no plan rates the planned law commands what §6.5's law does (joint 1's
    guard, which §6.5's law lacks, out of the way: it is checked in tests/test_standoff.py)."""
    monkeypatch.setattr(standoff, "THETA_1_GUARD", 100.0)
    rng = np.random.default_rng(3)
    g0 = placement.nominal_bearing(0.34, -1.0, L1, L2, L3)
    for _ in range(50):
        t1, t3 = (float(v) for v in rng.uniform(-math.pi, math.pi, 2))
        t2 = float(rng.uniform(0.4, 2.7))
        d1, d2 = (float(v) for v in rng.uniform(-0.1, 0.1, 2))
        vP, wP = float(rng.uniform(-0.02, 0.02)), float(rng.uniform(-0.1, 0.1))
        e3, wR = float(rng.uniform(-0.2, 0.2)), float(rng.uniform(-0.3, 0.3))
        local = standoff.platform_twist(t1, t2, t3, d1, d2, vP, wP, e3, wR, 0.34, -1.0, 0.1, 0.02, L1, L2, **PAR,
                                        l_3=L3)
        planned = standoff.planned_twist(t1, t2, t3, d1, d2, vP, wP, e3, wR, 0.0075, (g0, R90, 0.0, 0.0, 0.0, 0.0),
                                         0.1, 0.02, L1, L2, **PAR)
        assert planned == pytest.approx(local, rel=1e-9, abs=1e-12)


def test_the_planned_law_moves_reach_and_bearing_at_the_commanded_rates():
    """Holonomic check (the platform at V_d, finite differences): dR/dt = dr/ds v_R - s v_Comp about the plan's
    theta_2, and the bearing of P about J3 turns at v_turn / R with v_turn = R (omega_R + dgamma/ds v_R + k_b beta)."""
    rng = np.random.default_rng(11)
    h = 1e-6
    for _ in range(40):
        t1, t3 = (float(v) for v in rng.uniform(-math.pi, math.pi, 2))
        t2 = float(rng.uniform(0.6, 2.5))
        d1, d2 = (float(v) for v in rng.uniform(-0.05, 0.05, 2))
        vP, wP = float(rng.uniform(-0.02, 0.02)), float(rng.uniform(-0.1, 0.1))
        e3, wR, vR = float(rng.uniform(-0.2, 0.2)), float(rng.uniform(-0.05, 0.05)), 0.0075
        g, dg, dr = float(rng.uniform(-math.pi, math.pi)), float(rng.uniform(-2, 2)), float(rng.uniform(-0.3, 0.3))
        r = avoidance.reach(float(rng.uniform(1.0, 2.1)), L1, L2)
        x, y = standoff.arm.wrist(t1, t2, L1, L2)
        R = math.hypot(x, y)
        t2p = math.acos((r * r - L1 * L1 - L2 * L2) / (2 * L1 * L2))
        sw = avoidance.switch(t2 - t2p + 0.5 * math.pi, PAR["delta"]) * avoidance.compensation_speed(
            t2, PAR["theta_saf"], PAR["v_comp_in"], PAR["v_comp_out"])
        beta = standoff.wrap(standoff.tangent_angle(t1, t2, t3, e3) + g - math.atan2(-y, -x))
        v_turn = max(-0.02, min(0.02, R * (wR + dg * vR + 0.1 * beta)))
        c = sw - dr * vR
        vjx, vjy = avoidance.wrist_absolute_velocity(t1, t2, d1, d2, vP, wP, L1, L2)
        vdx, vdy = vjx + c * x / R + v_turn * y / R, vjy + c * y / R - v_turn * x / R
        pj0, pj1 = np.array([x, y]), np.array([x + vjx * h, y + vjy * h])
        r0, r1 = -pj0, np.array([vdx * h, vdy * h]) - pj1
        assert (np.hypot(*r1) - np.hypot(*r0)) / h == pytest.approx(dr * vR - sw, abs=1e-6)
        assert math.atan2(r0[0] * r1[1] - r0[1] * r1[0], r0 @ r1) / h == pytest.approx(v_turn / R, abs=1e-6)
        # and the law steers toward that velocity, the heading kept near the planned path's
        psi, dpsi = float(rng.uniform(-1, 1)), float(rng.uniform(-1, 1))
        v, w = standoff.planned_twist(t1, t2, t3, d1, d2, vP, wP, e3, wR, vR, (g, r, psi, dg, dr, dpsi), 0.1, 0.02,
                                      L1, L2, **PAR)
        tangent = standoff.tangent_angle(t1, t2, t3, e3) + psi
        assert (v, w) == pytest.approx(standoff.steer(vdx, vdy, tangent, PAR["k_phi"], PAR["heading_max"],
                                                      PAR["omega_max"], PAR["v_steer"], wR + dpsi * vR,
                                                      (t1 - standoff.THETA_1_GUARD, t1 + standoff.THETA_1_GUARD)),
                                       abs=1e-12)


def test_the_seam_index_measures_as_the_verdict_does():
    """SeamIndex.distance (pure Python, in the FMU) against results.seam_distance (numpy, the verdict's)."""
    seam = Seam(SHAPES["s_bend"])
    index = placement.SeamIndex(seam)
    rng = np.random.default_rng(2)
    pts = rng.uniform([-0.3, -0.4], [0.6, 0.6], (300, 2))
    ref = _brute_distance(pts, seam, "right")
    mine = np.array([index.distance(float(x), float(y), -1.0, reach=5.0)[0] for x, y in pts])
    assert mine == pytest.approx(ref, abs=2e-4)


def test_a_spiral_toward_the_platform_is_refused_naming_where_which_wheel_and_what_works():
    with pytest.raises(placement.PlacementError) as err:
        placement.check(Seam(SHAPES["spiral_right"]), "right", 0.34, L1, L2, L3, B, WC)
    e = err.value
    x, y, _, _ = Seam(SHAPES["spiral_right"]).at(e.s)
    assert (e.x, e.y) == pytest.approx((x, y)) and e.wheel in ("left", "right") and 0.5 < e.s < 0.9
    msg = str(e)
    assert f"s = {e.s:.3f} m" in msg and f"x = {e.x:.3f} m" in msg and f"the {e.wheel} wheel" in msg
    assert 'side = "left" with standoff = 0.2 works' in msg


def test_a_seam_no_side_can_weld_says_so():
    """Two hairpins of 0.1 m radius, one each way: inside either (0.2 m wide) no platform fits."""
    tight = _seam(_line(0.3), _arc(0.10, 180), _line(0.3), _arc(0.10, -180), _line(0.3))
    with pytest.raises(placement.PlacementError, match=r"no side works"):
        placement.check(Seam(tight), "right", 0.34, L1, L2, L3, B, WC)


def test_the_plan_has_a_bounded_number_of_samples(monkeypatch):
    monkeypatch.setattr(placement, "MAX_PLAN_SAMPLES", 40)
    p = placement.plan(Seam(_seam(_line(5.0))), -1.0, 0.34, L1, L2, L3, B, WC)
    assert len(p.s) == 41


# ------------------------------------------------------------------ closed loops (monolithic = a macro step)

def _closed_loop(name, side, scheme, h):
    over = {"seam": SHAPES[name], "components.platform_controller.parameters.side": side,
            "components.platform_controller.parameters.standoff": STANDOFF[side],
            "run.step": h, "run.scheme": scheme, "run.output_interval": h}
    if side == "left":
        over["start"] = {"on_seam": {"torch_in_platform": [0.10, -0.20]}}
    s = scenario.load(SCENARIO_DIR / "uturn_right_standoff.toml").with_overrides(over)
    df = monolithic.simulate(s, h, record_interval=h, scheme=scheme)
    t = df["time"].to_numpy()
    clearance = min(results.seam_distance(w, s.seam, side=side)[0].min()
                    for w in results.wheel_contacts(df, s.robot["b"]))
    theta = np.degrees(df[["plant.theta_1", "plant.theta_2", "plant.theta_3"]].to_numpy())
    return s, t, clearance, theta, results.tracking_distance(df)


CLOSED = [("uturn_right", "right"), ("uturn_left", "right"), ("spiral_left", "right"), ("s_bend", "right"),
          ("s_bend_mirrored", "right"), ("uturn_right", "left"), ("spiral_right", "left"), ("s_bend", "left")]


def _cases():
    for name, side in CLOSED:
        for scheme in ("gauss-seidel", "jacobi"):
            for h in (0.01, 0.02):
                fast = (name, side, scheme, h) == ("uturn_right", "right", "gauss-seidel", 0.01)
                yield pytest.param(name, side, scheme, h, marks=() if fast else (pytest.mark.slow,),
                                   id=f"{name}-{side}-{scheme}-{1e3 * h:g}ms")


@pytest.mark.parametrize("name,side,scheme,h", list(_cases()))
def test_tight_turns_and_spirals_keep_the_wheels_off_and_theta_2_in_range(name, side, scheme, h):
    """Issue 16 item 4: completed, both wheels >= 30 mm on the platform's side of the whole seam, theta_2
    in [30, 150] deg, theta_1 and theta_3 within +/-170 deg, max |R-E| after 10 s <= 0.15 mm."""
    s, t, clearance, theta, d = _closed_loop(name, side, scheme, h)
    where = f"{name}, platform {side}, {scheme}, H = {1e3 * h:g} ms"
    assert t[-1] == pytest.approx(s.stop, abs=h), where
    assert clearance >= 0.030, f"{where}: a wheel {1e3 * clearance:.1f} mm from the seam"
    assert 30.0 <= theta[:, 1].min() and theta[:, 1].max() <= 150.0, f"{where}: theta_2 {theta[:, 1].min():.1f}"
    assert np.abs(theta[:, [0, 2]]).max() <= 170.0, where
    assert d[t >= 10.0].max() <= 0.15e-3, f"{where}: max |R-E| = {1e3 * d[t >= 10.0].max():.3f} mm"


# ------------------------------------------------------------------ the refusal through the command line

SPIRAL_TOWARD = """name = "spiral_toward"
[seam]
x0 = 0.0
y0 = 0.0
phi0_deg = 0.0
segments = [{ type = "line", length = 0.10 },
            { type = "clothoid", length = 0.80, kappa_start = -2.0, kappa_end = -10.0 }]
[start.on_seam]
[components.platform_controller.parameters]
mode = "seam_standoff"
"""


@pytest.mark.parametrize("command", ["validate", "run"])
def test_validate_and_run_refuse_a_seam_without_placement_before_the_first_step(command, tmp_path, capsys):
    path = tmp_path / "spiral_toward.toml"
    path.write_text(SPIRAL_TOWARD)
    out = tmp_path / "out"
    argv = [command, str(path)] + (["--out", str(out)] if command == "run" else [])
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "spiral_toward.toml: components.platform_controller.parameters.side" in err
    assert "expected a placement that keeps the wheels off the seam" in err
    assert "at s = 0.8" in err and "(x = " in err and "wheel of the nominal placement" in err
    assert 'side = "left" with standoff = 0.2 works' in err
    assert not (out / "results.csv").exists()


def test_a_platform_that_starts_across_the_seam_is_refused(tmp_path, capsys):
    """A straight seam, side = "left" with the Table 2 start (the platform on the right): it would drive over
    the seam."""
    path = tmp_path / "left_wrong_start.toml"
    path.write_text(SPIRAL_TOWARD.replace('mode = "seam_standoff"', 'mode = "seam_standoff"\nside = "left"\nstandoff = 0.2')
                    .replace("{ type = \"clothoid\", length = 0.80, kappa_start = -2.0, kappa_end = -10.0 }",
                             "{ type = \"line\", length = 0.30 }"))
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert "left_wrong_start.toml: start: the platform (side = \"left\") starts with its" in err
    assert "wheel" in err and "across the seam, nearest s = " in err
    assert "start.on_seam.torch_in_platform = [0.10, -0.20]" in err


@pytest.mark.parametrize("name", ["uturn_right_standoff", "spiral_standoff", "s_bend_tight_standoff",
                                  "left_standoff"])
def test_the_shipped_tight_scenarios_validate(name, capsys):
    assert main(["validate", str(SCENARIO_DIR / f"{name}.toml")]) == 0


def _derived(s):
    from weldcosim import contract
    from weldcosim.scenario.wiring import role_parameters
    spec = contract.ROLES["platform_controller"]
    p = {**{v.name: v.start for v in spec.by_causality("parameter")}, **role_parameters(s, "platform_controller")}
    assert p["plan_ahead"]
    return p, spec.check(p)


def test_the_plan_is_followed_through_dwells_by_progress():
    """docs/model.md §6.7, through dwells: where R turns on the spot or on arcs tighter than RHO_SIGMA,
    or the plan by arc length moves faster than PLAN_SPEED_SHARE·v_turn_max / SIGMA_RATE, the plan is given by
    R's progress; elsewhere by arc length (the same plan as before, the progress being arc length there)."""
    _, d = _derived(scenario.load(SCENARIO_DIR / "uturn_right_standoff.toml"))
    assert type(d["plan"]) is placement.Plan and placement.slope(d["plan"]) <= 0.015 / timing.SIGMA_RATE
    _, d = _derived(scenario.load(SCENARIO_DIR / "box_standoff.toml"))
    assert isinstance(d["plan"], placement.ProgressPlan)
    _, d = _derived(scenario.load(SCENARIO_DIR / "zigzag_standoff.toml"))     # no dwell, but 12 m/m by arc length
    assert isinstance(d["plan"], placement.ProgressPlan) and timing.progress_law(Seam(_zigzag())).uniform


DWELLING = {
    "box": "box_standoff",
    "turn_right": "turn_right_standoff",        # a 20 mm fillet: R slows; the platform inside the turn
    "arcs_1mm": _seam(_line(0.08), _arc(0.001, 90), _line(0.06), _arc(0.001, -90), _line(0.06)),
    "kinks": _seam(_line(0.08), {"type": "corner", "angle_deg": 30}, _line(0.08), {"type": "corner", "angle_deg": 60},
                   _line(0.08), {"type": "corner", "angle_deg": -90}, _line(0.1)),
}


def _dwelling(name):
    if isinstance(DWELLING[name], str):
        return scenario.load(SCENARIO_DIR / f"{DWELLING[name]}.toml")
    return scenario.load(SCENARIO_DIR / "corner_standoff.toml").with_overrides({"seam": DWELLING[name]})


def _zigzag():
    return scenario.load(SCENARIO_DIR / "zigzag_standoff.toml").seam.spec


@pytest.mark.parametrize("name", sorted(DWELLING))
def test_the_plan_by_progress_keeps_the_wheels_off_and_theta_2_in_band(name):
    """The plan by progress, at and between its samples: the placement it puts back in R's frame is the one
    it planned (round trip through the progress law), b + wheel_clearance from the whole seam by the
    verdict's own distance, theta_2 in [40, 140] deg."""
    s = _dwelling(name)
    p, d = _derived(s)
    tp = d["plan"]
    assert isinstance(tp, placement.ProgressPlan)
    law = timing.progress_law(s.seam)
    assert tp.s[-1] == pytest.approx(law.end_time)
    pts = []
    for t in np.linspace(0.0, tp.s[-1], 3001):
        g, r, *_ = tp.at(float(t))
        x, y, phi = law.reference(float(t))[:3]
        pts.append(placement._place((x, y, phi), L3, g, r))
        t2 = math.degrees(math.acos((r * r - L1 * L1 - L2 * L2) / (2 * L1 * L2)))
        assert 40.0 - 1e-9 <= t2 <= 140.0 + 1e-9, f"{name}: theta_2 {t2:.1f} deg at t = {t:.2f} s"
    for t, q in zip(tp.s[::7], tp.points[::7]):
        g, r, *_ = tp.at(t)
        assert placement._place(law.reference(t)[:3], L3, g, r) == pytest.approx(q, abs=1e-12)
    pts = np.asarray(pts)
    assert _brute_distance(pts, s.seam, "right").min() >= B + WC - 1e-3


@pytest.mark.parametrize("name", sorted(DWELLING))
def test_the_plan_by_progress_heads_within_90_deg_of_the_tangent(name):
    """docs/model.md §6.7, through dwells: the planned heading is the placement's axis of motion taken
    forward or backing up, whichever is nearer R's tangent, so |psi| <= 90 deg and never held at PSI_MAX.
    Chosen by continuity in the world alone it ended 180 deg off the tangent after turn_right_standoff's
    fillet, clamped at 110 deg, and the platform could not follow (theta_2 to 34 deg)."""
    _, d = _derived(_dwelling(name))
    tp = d["plan"]
    assert isinstance(tp, placement.ProgressPlan)
    worst = max(abs(q) for q in tp.psi)
    assert worst <= math.pi / 2 + 1e-12 < placement.PSI_MAX, f"{name}: |psi| {math.degrees(worst):.1f} deg"


@pytest.mark.parametrize("scheme,h", [("gauss-seidel", 0.01), ("jacobi", 0.05)])
def test_turn_right_standoff_follows_its_plan_by_progress_in_closed_loop(scheme, h, monolithic_run):
    """The closed loop keeps theta_2 within the plan by progress's band with 5 deg to spare, and after the
    start transient (20 s) within 15 deg of the theta_2 the plan asks for where R is (docs/model.md §6.7;
    before the heading fix of the plan by time 34.3-35.9 deg, 54-56 deg off)."""
    s = _dwelling("turn_right").with_overrides({"run.scheme": scheme, "run.step": h})
    p, d = _derived(s)
    tp = d["plan"]
    assert isinstance(tp, placement.ProgressPlan)
    # the same runs as test_the_plan_holds_through_dwells_in_closed_loop's: done once per session
    df = monolithic_run(s, h, record_interval=h, scheme=scheme)
    t = df["time"].to_numpy()
    assert t[-1] == pytest.approx(s.stop, abs=h)
    th2 = np.degrees(df["plant.theta_2"].to_numpy())
    lo, hi = placement.THETA_2_PROGRESS_DEG
    assert lo + 5.0 <= th2.min() and th2.max() <= hi - 5.0, f"theta_2 {th2.min():.1f}..{th2.max():.1f} deg"
    ps = monolithic._params(s, "sensor")
    sig = [timing.sensed(s.seam, ps["s_0"], ps["v_weld"], float(x), ps["omega_dwell"], ps["dwell_settle"])[7]
           for x in t]
    r = np.array([tp.at(q)[1] for q in sig])
    planned = np.degrees(np.arccos((r * r - L1 * L1 - L2 * L2) / (2 * L1 * L2)))
    off = np.abs(th2 - planned)[t > 20.0].max()
    assert off <= 15.0, f"theta_2 {off:.1f} deg off the plan's after the start"


def test_unaveraged_the_plan_by_progress_holds_the_placement_still_while_r_turns(monkeypatch):
    """The point of the plan by progress: while R stops and turns at a corner, the placement it asks for
    does not turn with the torch (gamma and r follow the wrist J3 about the tip, the world placement is
    still); while R travels it moves.  Without the average (PROGRESS_SMOOTH = 0) and the speed bound (which
    would spread the jumps of the unaveraged placement into the turn) that is exact."""
    monkeypatch.setattr(placement, "PROGRESS_SMOOTH", 0.0)
    s = _dwelling("box")
    p, _ = _derived(s)
    law = timing.progress_law(s.seam)
    base = placement.plan(s.seam, -1.0, p["standoff"], L1, L2, L3, B, WC)
    tp = placement.progressed(base, s.seam, L1, L2, L3, -1.0, B, WC, math.inf)
    corners = law.corners()
    assert len(corners) == 4
    for c in corners:
        inside = [(t, q) for t, q in zip(tp.s, tp.points) if c["dwell_start_s"] + 1e-6 < t < c["dwell_end_s"] - 1e-6]
        assert len(inside) >= 20
        for t, q in inside:
            g, r, *_ = tp.at(t)
            assert placement._place(law.reference(t)[:3], L3, g, r) == pytest.approx(inside[0][1], abs=1e-12)
        gam = [tp.at(t)[0] for t, _ in inside]
        assert abs(gam[-1] - gam[0]) > math.radians(45.0)       # in R's frame it turns back as the torch turns
    moving = [q for t, q in zip(tp.s, tp.points) if corners[0]["dwell_end_s"] + 0.0075 < t < corners[1]["dwell_start_s"]]
    assert math.dist(moving[0], moving[-1]) > 0.1


def _dwell_cases():
    for name in sorted(DWELLING):
        for scheme in ("gauss-seidel", "jacobi"):
            for h in (0.01, 0.02, 0.05):
                fast = (scheme, h) == ("gauss-seidel", 0.01) and name != "box"
                yield pytest.param(name, scheme, h, marks=() if fast else (pytest.mark.slow,),
                                   id=f"{name}-{scheme}-{1e3 * h:g}ms")


def _completed_off_the_seam(s, scheme, h, side, where, monolithic_run):
    """The closed loop of scenario s (monolithic, as the FMUs), asserted completed with both wheels >= 30 mm
    off the whole seam on ``side``; its results and theta_2 [deg]."""
    df = monolithic_run(s, h, record_interval=h, scheme=scheme)
    t = df["time"].to_numpy()
    assert t[-1] == pytest.approx(s.stop, abs=h), where
    clearance = min(results.seam_distance(w, s.seam, side=side)[0].min()
                    for w in results.wheel_contacts(df, s.robot["b"]))
    assert clearance >= 0.030, f"{where}: a wheel {1e3 * clearance:.1f} mm from the seam"
    return df, np.degrees(df["plant.theta_2"].to_numpy())


@pytest.mark.parametrize("name,scheme,h", list(_dwell_cases()))
def test_the_plan_holds_through_dwells_in_closed_loop(name, scheme, h, monolithic_run):
    """Issue 16 items 3 and 4 with the plan followed through corners, 1 mm arcs and turn_right_standoff's
    fillet (monolithic, as the FMUs): completed, both wheels >= 30 mm off the whole seam, theta_2 within 1 deg of
    the plan by progress's own band THETA_2_PROGRESS_DEG and inside the verdict's [30, 150] deg; up to 20 ms also the lateral
    error <= 0.15 mm after the start and the torch angle <= 1 deg."""
    s = _dwelling(name).with_overrides({"run.scheme": scheme, "run.step": h})
    where = f"{name}, {scheme}, H = {1e3 * h:g} ms"
    df, th2 = _completed_off_the_seam(s, scheme, h, "right", where, monolithic_run)
    # the platform follows its plan, whose schedule may touch the band's edge (the box's reaches 140 deg), a
    # little late: within 1 deg of the band (box at 20 ms: 140.007 deg), and inside the verdict's [30, 150] deg
    lo, hi = placement.THETA_2_PROGRESS_DEG
    assert lo - 1.0 <= th2.min() and th2.max() <= hi + 1.0, f"{where}: theta_2 {th2.min():.3f}..{th2.max():.3f}"
    assert 30.0 <= th2.min() and th2.max() <= 150.0, where
    if h <= 0.02:
        late = df["time"].to_numpy() > 0.0
        assert np.abs(df["sensor.e_2"].to_numpy())[late].max() <= 0.15e-3, where
        assert np.degrees(np.abs(df["sensor.e_3"].to_numpy()))[late].max() <= 1.0, where


def test_the_plan_moves_its_heading_to_keep_joint_1_in_band_and_refuses_where_it_cannot(monkeypatch):
    """docs/model.md §6.7, Joint 1: theta_1 = gamma + pi - psi - atan2(l_2 sin theta_2, l_1 + l_2 cos theta_2);
    a plan whose bearing winds round the wrist gets a heading that follows it, within THETA_1_PLAN_DEG, and
    where no heading within PSI_MAX can, the check names s and joint 1."""
    n = 200
    gam = [placement.nominal_bearing(0.34, -1.0, L1, L2, L3) + 1.5 * math.pi * k / n for k in range(n + 1)]
    r = [R90] * (n + 1)
    psi, bad = placement._within_joint_1(gam, r, [0.0] * (n + 1), L1, L2)
    th = [math.degrees(t) for t in placement.joint_1(gam, r, psi, L1, L2)]
    lo, hi = placement.THETA_1_PLAN_DEG
    assert bad is not None and bad[1] > hi            # 270 deg of winding: beyond what PSI_MAX allows
    k = bad[0]
    assert max(th[:k]) == pytest.approx(hi) and min(th[:k]) >= lo       # held at the band's edge until there
    assert th[k - 1] + math.degrees(psi[k - 1]) > hi                    # by the heading: with psi = 0, beyond
    assert 100.0 < math.degrees(psi[k - 1]) <= math.degrees(placement.PSI_MAX) + 1e-9   # turned nearly as far as it may
    assert max(math.degrees(abs(q)) for q in psi) <= math.degrees(placement.PSI_MAX) + 1e-9
    # a band no heading reaches on a straight (joint 1 near +55 deg on the right): refused, naming s and joint 1
    monkeypatch.setattr(placement, "THETA_1_PLAN_DEG", (170.0, 175.0))
    with pytest.raises(placement.PlacementError) as err:
        placement.check(Seam(_seam(_line(0.5))), "right", 0.34, L1, L2, L3, B, WC)
    msg = str(err.value)
    assert "joint 1 would reach" in msg and f"s = {err.value.s:.3f} m" in msg and "wheel" in msg
    assert "no side works" in msg


# ------------------------------------------------------ the inside of sharp turns (docs/model.md §6.7)

def _corner(deg):
    return {"type": "corner", "angle_deg": deg}


# the platform on the left, inside each sharp turn toward it: seams of the unseen family (benchmarks/unseen_seams.py
# seeds 10, 12, 13) that the plan turning with the tangent refused, though a placement standing still inside
# the wedge keeps the wheels off and the arm in reach
INSIDE = {
    "fillet_5mm_83deg": _seam(_line(0.1635), _arc(0.005, 83.378), _line(0.1509)),
    "fillet_1mm_90deg": _seam(_line(0.16), _arc(0.001, 90.0), _line(0.15)),
    "kinks": _seam(_line(0.079), _corner(-65.0), _line(0.0754), _corner(90.0), _line(0.0748), _corner(39.0),
                   _line(0.061)),
}


def _inside_plan(seam, turns):
    p = placement.plan(seam, 1.0, STANDOFF["left"], L1, L2, L3, B, WC, turns=turns)
    return placement.by_progress(p, seam, L1, L2, L3, 1.0, B, WC, placement.slope_max(0.02))


@pytest.mark.parametrize("name", sorted(INSIDE))
def test_inside_a_sharp_turn_the_plan_holds_the_placement_in_the_world(name):
    """docs/model.md §6.7, the inside of a sharp turn: where the plan turning with the tangent is refused (the
    placement would have to swing through the seam's other leg), the check plans again letting the placement
    keep its world bearing across the turn.  The plan by progress it gives keeps, at and between its samples,
    b + wheel_clearance off the whole seam by the verdict's own distance and theta_2 in [40, 140] deg; its
    placement moves at most slope_max per metre of progress."""
    seam = Seam(INSIDE[name])
    try:
        refused = _inside_plan(seam, False) is None
    except placement.PlacementError:
        refused = True
    assert refused, f"{name}: the plan turning with the tangent already works (the case tests nothing)"
    tp = placement.check(seam, "left", STANDOFF["left"], L1, L2, L3, B, WC, placement.slope_max(0.02))
    assert isinstance(tp, placement.ProgressPlan)
    law = timing.progress_law(seam)
    pts = []
    for t in np.linspace(0.0, tp.s[-1], 3001):
        g, r, *_ = tp.at(float(t))
        pts.append(placement._place(law.reference(float(t))[:3], L3, g, r))
        t2 = math.degrees(math.acos((r * r - L1 * L1 - L2 * L2) / (2 * L1 * L2)))
        assert 40.0 - 1e-9 <= t2 <= 140.0 + 1e-9, f"{name}: theta_2 {t2:.1f} deg at progress {t:.3f} m"
    assert _brute_distance(np.asarray(pts), seam, "left").min() >= B + WC - 1e-3
    assert placement.slope(tp) <= placement.slope_max(0.02) + 1e-9


def test_inside_a_turn_too_sharp_for_joint_3_held_the_plan_turns_about_the_wrist_first():
    """A placement held in the world while the torch turns by 115 deg (s13's 5 mm fillet, the platform on the left)
    turns joint 3 by as much, from 99 deg to beyond THETA_3_PLAN_DEG: that plan is refused naming joint 3 (welded
    anyway, joint 3 went beyond the verdict's 170 deg).  The check's third plan, within THETA_3_DP_DEG, turns the
    placement about the wrist before the turn instead (docs/model.md §6.7, joint 3); whether the platform
    follows it is the loader's prediction's (on s13: it does not, joint 3 to 175 deg, refused there)."""
    seam = Seam(_seam(_line(0.1271), _arc(0.005, 115.342), _line(0.1434)))
    lo, hi = placement.THETA_3_PLAN_DEG
    with pytest.raises(placement.PlacementError, match=rf"joint 3 to 1[6-9]\d deg, beyond \[{lo:g}, {hi:g}\] deg"):
        placement._tracked_once(seam, 1.0, STANDOFF["left"], L1, L2, L3, B, WC, placement.slope_max(0.02), None,
                                turns=True)
    p = placement.check(seam, "left", STANDOFF["left"], L1, L2, L3, B, WC, placement.slope_max(0.02))
    t3 = [placement._theta_3(g, math.acos((r * r - L1 * L1 - L2 * L2) / (2 * L1 * L2)), L1, L2)
          for g, r in zip(p.gamma, p.r)]
    shift = 2.0 * math.pi * round((math.radians(99.0) - t3[0]) / (2.0 * math.pi))
    assert all(lo <= math.degrees(t + shift) <= hi for t in t3)


def test_the_planned_placement_that_comes_too_near_is_the_one_reported():
    """A refusal for a planned placement too near the seam names that placement's wheel and clearance, not the
    nominal placement's (before: "the right wheel of the nominal placement is 0 mm from the seam" for a plan that
    never went there)."""
    seam = Seam(INSIDE["kinks"])
    with pytest.raises(placement.PlacementError) as exc:
        placement.plan(seam, 1.0, STANDOFF["left"], L1, L2, L3, B, WC)
    e = exc.value
    assert "the planned placement comes too near the seam" in str(e) and "of the planned placement" in str(e)
    index = placement.SeamIndex(seam)
    x, y, phi, _ = seam.at(e.s)
    nominal = min(index.distance(*w, 1.0)[0]
                  for w in placement._wheels((x, y, phi), 1.0, STANDOFF["left"], L1, L2, L3, B).values())
    assert abs(e.clearance - nominal) > 0.01, (e.clearance, nominal)
    assert f"{1e3 * e.clearance:.0f} mm" in str(e)


def _inside_cases():
    for name in ("fillet_5mm_83deg", "kinks"):
        for scheme in ("gauss-seidel", "jacobi"):
            for h in (0.02, 0.05):
                fast = (name, scheme, h) == ("fillet_5mm_83deg", "gauss-seidel", 0.02)
                yield pytest.param(name, scheme, h, marks=() if fast else (pytest.mark.slow,),
                                   id=f"{name}-{scheme}-{1e3 * h:g}ms")


@pytest.mark.parametrize("name,scheme,h", list(_inside_cases()))
def test_inside_a_sharp_turn_the_closed_loop_welds(name, scheme, h, monolithic_run):
    """The platform on the left inside an 83 deg, 5 mm fillet and inside a polyline's kinks (monolithic, as the
    FMUs): completed, both wheels >= 30 mm on the left of the whole seam, theta_2 in the verdict's [30, 150]
    deg and joint 3 within its +/-170 deg; up to 20 ms also the lateral error <= 0.15 mm after the start and the
    torch angle <= 1 deg."""
    s = scenario.load(SCENARIO_DIR / "corner_standoff.toml").with_overrides({
        "seam": INSIDE[name], "start.on_seam.torch_in_platform": [0.10, -0.20],
        "components.platform_controller.parameters.side": "left",
        "components.platform_controller.parameters.standoff": STANDOFF["left"],
        "run.scheme": scheme, "run.step": h})
    where = f"{name}, {scheme}, H = {1e3 * h:g} ms"
    df, th2 = _completed_off_the_seam(s, scheme, h, "left", where, monolithic_run)
    assert 30.0 <= th2.min() and th2.max() <= 150.0, f"{where}: theta_2 {th2.min():.1f}..{th2.max():.1f} deg"
    assert np.degrees(np.abs(df["plant.theta_3"].to_numpy())).max() <= 170.0, where
    if h <= 0.02:
        assert np.abs(df["sensor.e_2"].to_numpy()).max() <= 0.15e-3, where
        assert np.degrees(np.abs(df["sensor.e_3"].to_numpy())).max() <= 1.0, where


@pytest.mark.parametrize("turn_deg,radius", [(99.0, 0.001), (99.0, 0.0), (-120.0, 0.0), (60.0, 0.005)])
def test_a_point_nearest_a_sharp_corner_is_on_the_side_the_corner_puts_it(turn_deg, radius):
    """Round the outside of a sharp turn every point is on the platform's side of the seam, also where it lies
    beyond one leg's line (the corner's pseudo-normal decides, docs/model.md §6.8); both measures agree."""
    corner = {"type": "arc", "radius": radius, "angle_deg": turn_deg} if radius else None
    segs = [{"type": "line", "length": 0.2}] + ([corner] if corner else []) + [{"type": "line", "length": 0.2}]
    spec = {"x0": 0.0, "y0": 0.0, "phi0": 0.0, "segments": segs}
    if not radius:         # a polyline's kink: no arc at all
        spec = polyline_spec([[0.0, 0.0], [0.2, 0.0], [0.2 + 0.2 * math.cos(math.radians(turn_deg)),
                                                       0.2 * math.sin(math.radians(turn_deg))]], "seam.points")
    seam = Seam(spec)
    x_c, y_c, _, _ = seam.at(0.2 + 0.5 * radius * abs(math.radians(turn_deg)))
    outside = "right" if turn_deg > 0 else "left"
    sign = -1.0 if outside == "right" else 1.0
    # directions from the corner across the outside wedge, from leg 1's outward normal to leg 2's
    a0 = sign * 0.5 * math.pi
    pts = np.array([(x_c + 0.25 * math.cos(a0 + f * math.radians(turn_deg)),
                     y_c + 0.25 * math.sin(a0 + f * math.radians(turn_deg))) for f in np.linspace(0.02, 0.98, 25)])
    index = placement.SeamIndex(seam)
    mine = np.array([index.distance(float(x), float(y), sign, reach=5.0)[0] for x, y in pts])
    verdict = results.seam_distance(pts, seam, side=outside)[0]
    assert (mine > 0.2).all() and (verdict > 0.2).all()
    # the index's chord across a fillet (its ends are samples) sags by at most (arc length)^2 / (8 R)
    sag = (radius * math.radians(turn_deg)) ** 2 / (8.0 * radius) if radius else 0.0
    assert mine == pytest.approx(verdict, abs=2e-4 + sag)


def test_a_plan_checked_by_its_seam_json_is_made_once_per_process():
    s = scenario.load(scenario.SCENARIO_DIR / "box_standoff.toml")
    p = monolithic._params(s, "platform_controller")
    args = (s.seam.to_json(), p["side"], p["standoff"], p["l_1"], p["l_2"], p["l_3"], p["b"], p["wheel_clearance"],
            placement.slope_max(p["v_turn_max"]))
    first = placement.check(*args)
    assert placement.check(*args) is first            # the cached plan
    again = placement.check(s.seam, *args[1:])        # a Seam object: planned again, to the same plan
    assert again is not first and again.points == first.points



def test_a_listing_reads_the_tables_only_and_a_load_still_refuses(tmp_path):
    """``weldcosim scenarios`` loads with ``pre_run=False``: no plan, no prediction, so the spiral toward the
    platform (no placement, test above) reads there, while a load for a run refuses it naming the wheel."""
    from weldcosim.commands import catalog
    from weldcosim.scenario import ScenarioError
    text = (SCENARIO_DIR / "spiral_standoff.toml").read_text().replace("kappa_start = 2.0, kappa_end = 10.0",
                                                                        "kappa_start = -2.0, kappa_end = -10.0")
    f = tmp_path / "spiral_toward.toml"
    f.write_text(text)
    s = scenario.load(f, pre_run=False)
    assert s.parameters("platform_controller")["mode"] == "seam_standoff" and s.seam.at(0.9)[1] < 0.0
    with pytest.raises(ScenarioError, match=r"wheel"):
        scenario.load(f)
    assert all(row[1] != "?" for row in catalog.scenario_rows())      # every shipped scenario's tables read


def test_the_seam_index_bound_is_the_plan_bound_times_25():
    from weldcosim.laws import seam_index
    assert seam_index.MAX_INDEX_CHORDS == 25 * placement.MAX_PLAN_SAMPLES
