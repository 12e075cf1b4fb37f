"""Tests of weldcosim.laws.standoff (the seam_standoff platform law, docs/model.md §6.5)."""
import math

import numpy as np
import pytest

from weldcosim.laws import arm, avoidance, standoff
from weldcosim.paths import SCENARIO_DIR
from weldcosim.laws.platform import unicycle_step

L1, L2, L3 = 0.250, 0.150, 0.070
R90 = math.hypot(L1, L2)
PAR = dict(theta_saf=math.pi / 6, v_comp_in=0.005, v_comp_out=0.010, k_phi=0.5, delta=math.radians(5.0),
           heading_max=math.radians(70.0), omega_max=0.2, v_steer=0.0005)


def world_pose(phi_P, t1, t2, t3):
    """Torch E, wrist J3 and the seam tangent with e_3 = 0, the platform at the origin."""
    x_E, y_E, phi_E = arm.world_torch(0.0, 0.0, phi_P, t1, t2, t3, L1, L2, L3)
    xj, yj = arm.wrist(t1, t2, L1, L2)
    c, s = math.cos(phi_P), math.sin(phi_P)
    return (x_E, y_E), (c * xj - s * yj, s * xj + c * yj), phi_E


@pytest.mark.parametrize("d,side", [(0.34, -1.0), (0.25, -1.0), (0.20, 1.0)])
def test_zero_bearing_error_puts_the_platform_at_its_standoff_behind_the_torch(d, side):
    """Solve for the pose with beta = 0 and theta_2 = 90 deg: P is d from the seam line on its side, a behind."""
    a = standoff.trail(d, side, L1, L2, L3)
    assert a * a + (side * d + L3) ** 2 == pytest.approx(R90 ** 2)
    # with the torch square to the seam and theta_2 = 90 deg, scan theta_1 for beta = 0
    t2 = 0.5 * math.pi
    t1s = np.linspace(-math.pi, math.pi, 20001)
    betas = [standoff.bearing_error(t1, t2, math.pi - t1 - t2, 0.0, d, side, L1, L2, L3) for t1 in t1s]
    t1 = float(t1s[int(np.argmin(np.abs(betas)))])
    (x_E, y_E), _, phi_E = world_pose(0.0, t1, t2, math.pi - t1 - t2)
    c, s = math.cos(phi_E), math.sin(phi_E)
    along, left = c * (0.0 - x_E) + s * (0.0 - y_E), -s * (0.0 - x_E) + c * (0.0 - y_E)
    assert along == pytest.approx(-a, abs=1e-3)          # behind the torch
    assert left == pytest.approx(side * d, abs=1e-3)      # on its side, at the standoff


def test_the_radial_part_is_case_2_and_the_bearing_turns_at_the_commanded_rate():
    """With the platform moving at V_d (holonomic check): dR/dt = -s v_Comp as in Case 2, and the
    bearing of P about J3 turns at v_turn / R (finite differences)."""
    rng = np.random.default_rng(5)
    h = 1e-6
    for _ in range(50):
        t1, t3 = (float(v) for v in rng.uniform(-math.pi, math.pi, 2))
        t2 = float(rng.uniform(0.4, 2.7))
        d1, d2 = (float(v) for v in rng.uniform(-0.1, 0.1, 2))
        vP, wP = float(rng.uniform(-0.02, 0.02)), float(rng.uniform(-0.1, 0.1))
        e3, wR = float(rng.uniform(-0.2, 0.2)), float(rng.uniform(-0.3, 0.3))
        k_b, v_max = 0.1, 0.02
        x, y = arm.wrist(t1, t2, L1, L2)
        R = math.hypot(x, y)
        beta = standoff.bearing_error(t1, t2, t3, e3, 0.34, -1.0, L1, L2, L3)
        v_turn = max(-v_max, min(v_max, R * (wR + k_b * beta)))
        # the desired velocity, recovered from the law's parts in frame 1
        vjx, vjy = avoidance.wrist_absolute_velocity(t1, t2, d1, d2, vP, wP, L1, L2)
        s = avoidance.switch(t2, PAR["delta"]) * avoidance.compensation_speed(
            t2, PAR["theta_saf"], PAR["v_comp_in"], PAR["v_comp_out"])
        vdx, vdy = vjx + s * x / R + v_turn * y / R, vjy + s * y / R - v_turn * x / R
        # world: P at the origin heading 0; J3 moves with V_J3,abs, P with V_d
        pj0, pj1 = np.array([x, y]), np.array([x + vjx * h, y + vjy * h])
        p1 = np.array([vdx * h, vdy * h])
        r0, r1 = -pj0, p1 - pj1
        assert (np.hypot(*r1) - np.hypot(*r0)) / h == pytest.approx(-s, abs=1e-6)
        turn = math.atan2(r0[0] * r1[1] - r0[1] * r1[0], r0 @ r1) / h
        assert turn == pytest.approx(v_turn / R, abs=1e-6)
        # and the law steers toward that velocity
        v, w = standoff.platform_twist(t1, t2, t3, d1, d2, vP, wP, e3, wR, 0.34, -1.0, k_b, v_max,
                                       L1, L2, **PAR, l_3=L3)
        tangent = standoff.tangent_angle(t1, t2, t3, e3)
        assert (v, w) == pytest.approx(standoff.steer(vdx, vdy, tangent, PAR["k_phi"], PAR["heading_max"],
                                                      PAR["omega_max"], PAR["v_steer"], wR), rel=1e-12, abs=1e-15)


def _target_offset(vdx, vdy, tangent):
    """The steering target's angle from the tangent, read back from an unsaturated yaw command."""
    _, w = standoff.steer(vdx, vdy, tangent, 1.0, PAR["heading_max"], 1e9, PAR["v_steer"])
    return standoff.wrap(w - tangent)


def test_steering_stays_within_heading_max_of_the_seam_and_never_turns_about():
    """Whatever the desired velocity, the heading target is within heading_max of the seam tangent (so
    the platform backs up rather than turning about), the yaw rate is limited, v_P = V_d . x_1, and
    the target is continuous in V_d, also where V_d crosses the normal to the seam."""
    rng = np.random.default_rng(11)
    for _ in range(2000):
        vdx, vdy = (float(v) for v in rng.normal(0.0, 0.01, 2))
        tangent = float(rng.uniform(-math.pi, math.pi))
        v, w = standoff.steer(vdx, vdy, tangent, 0.5, PAR["heading_max"], 0.2, PAR["v_steer"], 0.05)
        assert v == vdx and abs(w) <= 0.2
        assert abs(_target_offset(vdx, vdy, tangent)) <= PAR["heading_max"] + 1e-12
    # V_d turning once round, tangent along x: the target is continuous (a finer sweep, smaller steps),
    # where a reversal rule would jump by 2 heading_max at the normal
    def largest_jump(n):
        off = [_target_offset(0.003 * math.cos(a), 0.003 * math.sin(a), 0.0) for a in np.linspace(0, 2 * math.pi, n)]
        return max(abs(b - a) for a, b in zip(off, off[1:]))
    assert largest_jump(36001) < 0.15 * largest_jump(3601) and largest_jump(36001) < math.radians(1.0)
    # backing up to the left (V_d at 135 deg): heading right of the tangent, so reversing goes back-left
    assert _target_offset(-0.005, 0.005, 0.0) == pytest.approx(-math.radians(45.0), abs=0.02)
    # forward to the left: heading left of the tangent
    assert _target_offset(0.005, 0.005, 0.0) == pytest.approx(math.radians(45.0), abs=0.02)


def test_trail_refuses_a_standoff_the_arm_cannot_reach():
    with pytest.raises(ValueError, match="reach"):
        standoff.trail(0.40, -1.0, L1, L2, L3)       # 0.33 m from the wrist > R90
    with pytest.raises(ValueError, match="reach"):
        standoff.trail(0.25, 1.0, L1, L2, L3)        # on the left: 0.32 m


def test_closed_loop_on_a_straight_converges_to_the_standoff():
    """Platform and arm kinematics around a straight seam along x, the torch held on it: P settles at
    the standoff on the right, theta_2 at 90 deg (the arm solved by inverse kinematics each step)."""
    h, v_w, d = 0.01, 0.0075, 0.34
    x, y, phi = -0.05, -0.30, 0.3                  # start off target, heading 17 deg
    for k in range(int(120 / h)):
        E = (v_w * k * h, 0.0)
        c, s = math.cos(phi), math.sin(phi)
        ex, ey = E[0] - x, E[1] - y
        th = arm.inverse(c * ex + s * ey, -s * ex + c * ey, 0.5 * math.pi - phi, L1, L2, L3)
        # the arm's rates over the step: finite difference of the next inverse kinematics is not needed
        # for the law's radial part to work; use zero (a slow reference) and the realised twist
        v, w = standoff.platform_twist(*th, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, d, -1.0, 0.1, 0.02, L1, L2,
                                       **PAR, l_3=L3)
        assert abs(standoff.wrap(standoff.tangent_angle(*th, 0.0))) < PAR["heading_max"] + 0.3   # never about
        v += v_w * math.cos(phi)                     # feed the reference speed forward (the wrist moves)
        x, y, phi = unicycle_step(x, y, phi, v, w, h)
    assert y == pytest.approx(-d, abs=0.01)
    assert E[0] - x == pytest.approx(standoff.trail(d, -1.0, L1, L2, L3), abs=0.02)


SHIPPED = sorted(p.stem for p in SCENARIO_DIR.glob("*.toml"))
# every shipped seam once (the *_standoff scenarios share their seams with the Case 2 ones)
SEAMS = sorted({n.removesuffix("_standoff") for n in SHIPPED if not n.startswith("paper_case1_")} - {"paper_case2"})
# the seams shipped only as *_standoff (tight turns, spirals, the left side) are run by tests/test_placement.py
SEAMS = [n for n in SEAMS if (SCENARIO_DIR / f"{n}.toml").exists()]
_C, _S = math.cos(math.radians(15.0)), math.sin(math.radians(15.0))
STARTS = {
    "square": {"on_seam": {}},                    # the torch on R, square to the seam, theta_0 pose
    # Table 2's offset: R - E = (5, 5) mm in the world of the paper's seam, phi_E 15 deg off square,
    # the paper's joint angles (the platform pose solved for)
    "paper_offset": {"on_seam": {"e0": [0.005 * (_C + _S), 0.005 * (_C - _S)], "e3_0_deg": -15.0,
                                 "theta_deg": [55.58, 111.57, -62.45]}},
    # the platform on the left, 0.10 m behind and 0.20 m beside the torch, which still points left
    "left": {"on_seam": {"torch_in_platform": [0.10, -0.20]}},
}


def _standoff_run(name, start, h, simulate, side="right"):
    from weldcosim import results, scenario
    over = {"components.platform_controller.parameters.mode": "seam_standoff",
            "components.platform_controller.parameters.side": side,
            "components.manipulator_controller.parameters.midpoint_hold": True,
            "run.step": h, "run.output_interval": h, "start": STARTS[start]}
    if side == "left":
        over["components.platform_controller.parameters.standoff"] = 0.20
    path = SCENARIO_DIR / f"{name}.toml"          # a seam shipped only as *_standoff (box) has no Case 2 file
    s = scenario.load(path if path.exists() else SCENARIO_DIR / f"{name}_standoff.toml").with_overrides(over)
    df = simulate(s, h, record_interval=h)
    t = df["time"].to_numpy()
    clearance = min(results.seam_distance(w, s.seam, side=side)[0].min()
                    for w in results.wheel_contacts(df, s.robot["b"]))
    theta = np.degrees(df[["plant.theta_1", "plant.theta_2", "plant.theta_3"]].to_numpy())
    d = results.tracking_distance(df)
    return t, clearance, theta, d, s


@pytest.mark.slow
@pytest.mark.parametrize("start", ["square", "paper_offset"])
@pytest.mark.parametrize("name", SEAMS)
def test_seam_standoff_acceptance_on_every_shipped_seam(name, start, monolithic_run):
    """Issue acceptance, the same laws without FMI (monolithic.py equals a Gauss-Seidel macro step):
    at H = 10 ms both wheels >= 30 mm from the seam, theta_2 in [30, 150] deg, theta_1 and theta_3
    within +/-170 deg (the platform never turns about), max |R-E| after 10 s <= 0.15 mm; at H = 50 ms
    the same run completes with the same clearance and joint bands (stable)."""
    for h in (0.01, 0.05):
        # square start: several are tests/test_monolithic.py's or test_placement.py's runs too
        t, clearance, theta, d, s = _standoff_run(name, start, h, monolithic_run)
        where = f"{name}, {start} start, H = {1e3 * h:g} ms"
        assert t[-1] == pytest.approx(s.stop, abs=h), where
        assert clearance >= 0.030, f"{where}: a wheel {1e3 * clearance:.1f} mm from the seam"
        assert 30.0 <= theta[:, 1].min() and theta[:, 1].max() <= 150.0, where
        assert np.abs(theta[:, [0, 2]]).max() <= 170.0, where
        if h == 0.01:
            assert d[t >= 10.0].max() <= 0.15e-3, f"{where}: max |R-E| = {1e3 * d[t >= 10.0].max():.3f} mm"


@pytest.mark.slow
@pytest.mark.parametrize("name", ["straight", "circle", "measured"])
def test_seam_standoff_on_the_left_of_the_seam(name, monolithic_run):
    """side = "left" at its largest standoff, 0.20 m (the wrist is l_3 beyond the seam, so the arm
    reaches less far): the straight, the circle and the measured seam keep 30 mm.  Through the 20 mm
    fillets it does not (6-9 mm, the zig-zag crosses): docs/model.md §6.5."""
    t, clearance, theta, d, s = _standoff_run(name, "left", 0.01, monolithic_run, side="left")
    assert clearance >= 0.030 and 30.0 <= theta[:, 1].min() and theta[:, 1].max() <= 150.0
    assert np.abs(theta[:, [0, 2]]).max() <= 170.0
    assert d[t >= 10.0].max() <= 0.15e-3


@pytest.mark.parametrize("changes,msg", [
    ({"side": "middle"}, r"parameter side = 'middle': expected one of right, left"),
    ({"standoff": 0.12}, r"parameter standoff = 0.12: expected at least wheel_clearance \+ b = 0.135 m"),
    ({"standoff": 0.40}, r"parameter standoff = 0.4: expected a standoff the arm reaches"),
    ({"side": "left", "standoff": 0.25}, r"parameter standoff = 0.25: expected a standoff the arm reaches"),
    ({"k_b": 0.0}, r"parameter k_b = 0.0: expected a finite value > 0"),
    ({"v_turn_max": -1.0}, r"parameter v_turn_max = -1.0: expected a finite value > 0"),
])
def test_seam_standoff_parameters_are_checked_naming_them(changes, msg):
    from weldcosim.contract import ROLES
    from weldcosim.laws.parameters import ParameterError
    role = ROLES["platform_controller"]
    p = {**role.defaults(), "mode": "seam_standoff", **changes}
    with pytest.raises(ParameterError, match=msg):
        role.check(p)
    assert role.check({**role.defaults(), "mode": "seam_standoff"})["side"] == -1.0


def test_steer_turns_no_further_than_joint_1_allows():
    """The planned law's joint-1 guard (docs/model.md §6.7, Joint 1): a heading error beyond the room joint 1
    leaves is clamped to it and the yaw feed-forward dropped; within it, steer is unchanged bit for bit."""
    args = (0.0, 0.01, 0.5, 0.5, math.radians(70.0), 0.2, 0.0005)     # a heading error of 0.5 rad
    free = standoff.steer(*args, omega_ff=0.03)
    assert standoff.steer(*args, omega_ff=0.03, turn=(-1.0, 1.0)) == free      # not binding: the same
    v, w = standoff.steer(*args, omega_ff=0.03, turn=(-0.1, 0.05))
    assert v == free[0] and w == pytest.approx(0.5 * 0.05)                       # clamped, no feed-forward
    # in the planned law: joint 1 at -149 deg may not be turned further negative (the base turning left)
    g = standoff.THETA_1_GUARD
    theta_1 = -g + math.radians(1.0)
    e = math.radians(40.0)            # a heading error of +40 deg would take theta_1 to -189 deg
    _, w = standoff.steer(0.0, 0.01, e, 0.5, math.radians(70.0), 0.2, 0.0005, 0.0, (theta_1 - g, theta_1 + g))
    assert w == pytest.approx(0.5 * (theta_1 + g))
