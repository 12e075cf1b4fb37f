"""Tests of weldcosim.laws.tracking (eqs. 8, 10-14, corrected 16-18; docs/model.md §4 and §5.1)."""
import math
import struct

import numpy as np
import pytest

from weldcosim.laws import arm, tracking
from weldcosim.laws.platform import unicycle_step
from weldcosim.laws.tracking import (error_rates, errors, lyapunov, manipulator_law,
                                     relative_twist, torch_twist, wrap)

L = (0.250, 0.150, 0.070)
K1, K3 = 4.8, 0.521
V_R = 0.0075


def _floats(a):
    return [float(v) for v in a]


# ---------------------------------------------------------------- wrap

def test_wrap_range_and_congruence():
    rng = np.random.default_rng(0)
    angles = list(rng.uniform(-50, 50, size=2000)) + [k * math.pi for k in range(-9, 10)]
    for a in angles:
        w = wrap(float(a))
        assert -math.pi < w <= math.pi
        k = (a - w) / (2 * math.pi)
        assert abs(k - round(k)) < 1e-12


@pytest.mark.parametrize("a,expected", [
    (0.0, 0.0), (math.pi, math.pi), (-math.pi, math.pi), (3 * math.pi, math.pi),
    (-3 * math.pi, math.pi), (2 * math.pi, 0.0), (1.5 * math.pi, -0.5 * math.pi),
    (-1.5 * math.pi, 0.5 * math.pi), (0.3, 0.3), (-0.3, -0.3),
])
def test_wrap_values(a, expected):
    assert wrap(a) == pytest.approx(expected, abs=1e-12)


# ---------------------------------------------------------------- errors (eq. 8)

def test_errors_hand_constructed_geometry():
    # E heading north; R 0.3 m ahead -> e1 = 0.3, e2 = 0
    assert errors(1.0, 2.3, 0.5 * math.pi, 1.0, 2.0, 0.5 * math.pi) == pytest.approx((0.3, 0.0, 0.0), abs=1e-15)
    # E heading north; R 0.2 m to the west = to the left of E -> e2 = +0.2
    assert errors(0.8, 2.0, 0.5 * math.pi, 1.0, 2.0, 0.5 * math.pi) == pytest.approx((0.0, 0.2, 0.0), abs=1e-15)
    # E heading east; R behind and to the right -> e1 < 0, e2 < 0
    assert errors(-0.1, -0.4, 0.0, 0.0, 0.0, 0.0) == pytest.approx((-0.1, -0.4, 0.0), abs=1e-15)
    # heading error is wrapped: phi_R - phi_E = 3pi/2 -> -pi/2
    e = errors(0.0, 0.0, 1.5 * math.pi, 0.0, 0.0, 0.0)
    assert e[2] == pytest.approx(-0.5 * math.pi)
    e = errors(0.0, 0.0, 0.0, 0.0, 0.0, 2 * math.pi + 0.1)
    assert e[2] == pytest.approx(-0.1)


def test_errors_of_table_2_initial_state():
    # docs/model.md §1.2: R0 - E0 = (5, 5) mm, phi_E = 15 deg, seam heading 0
    e1, e2, e3 = errors(0.280, 0.400, 0.0, 0.275, 0.395, math.radians(15.0))
    assert e1 * 1e3 == pytest.approx(6.124, abs=5e-4)
    assert e2 * 1e3 == pytest.approx(3.536, abs=5e-4)
    assert math.degrees(e3) == pytest.approx(-15.0, abs=1e-12)


def test_errors_preserve_distance_and_are_frame_invariant():
    rng = np.random.default_rng(1)
    for _ in range(100):
        xR, yR, pR, xE, yE, pE = _floats(rng.uniform(-3, 3, size=6))
        e1, e2, e3 = errors(xR, yR, pR, xE, yE, pE)
        assert math.hypot(e1, e2) == pytest.approx(math.hypot(xR - xE, yR - yE), rel=1e-12)
        # rotate + translate the whole world: errors unchanged
        a, tx, ty = _floats(rng.uniform(-3, 3, size=3))
        c, s = math.cos(a), math.sin(a)
        moved = errors(c * xR - s * yR + tx, s * xR + c * yR + ty, pR + a,
                       c * xE - s * yE + tx, s * xE + c * yE + ty, pE + a)
        assert moved[0] == pytest.approx(e1, abs=1e-12)
        assert moved[1] == pytest.approx(e2, abs=1e-12)
        assert abs(math.remainder(moved[2] - e3, 2 * math.pi)) < 1e-12


# ---------------------------------------------------------------- Lyapunov design

def test_lyapunov_value():
    assert lyapunov(0.0, 0.0, 0.0) == 0.0
    assert lyapunov(3.0, -4.0, 0.0) == pytest.approx(12.5)
    assert lyapunov(0.0, 0.0, -2.0) == pytest.approx(2.0)


def test_dV_dt_is_minus_k1_e1_sq_minus_k3_e3_sq_by_chain_rule():
    rng = np.random.default_rng(2)
    for _ in range(500):
        e = _floats(rng.normal(size=3) * (0.02, 0.02, 1.0))
        e[2] = wrap(e[2])
        v_R, w_R = float(rng.uniform(-0.02, 0.02)), float(rng.uniform(-0.1, 0.1))
        k1, k3 = float(rng.uniform(0.1, 10)), float(rng.uniform(0.1, 2))
        v_E, w_E = torch_twist(*e, v_R, w_R, k1, k3)
        de = error_rates(*e, v_R, w_R, v_E, w_E)
        dV = sum(a * b for a, b in zip(e, de))
        assert dV == pytest.approx(-k1 * e[0] ** 2 - k3 * e[2] ** 2, abs=1e-14)


def _rk4_errors(e0, v_R, w_R, h, n):
    def f(e):
        v_E, w_E = torch_twist(*e, v_R, w_R, K1, K3)
        return np.array(error_rates(*e, v_R, w_R, v_E, w_E))
    traj = [np.array(e0, dtype=float)]
    e = traj[0]
    for _ in range(n):
        k1 = f(e)
        k2 = f(e + 0.5 * h * k1)
        k3 = f(e + 0.5 * h * k2)
        k4 = f(e + h * k3)
        e = e + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        traj.append(e)
    return np.array(traj)


@pytest.mark.parametrize("e0,v_R,w_R", [
    ((0.006124, 0.003536, math.radians(-15.0)), V_R, 0.0),   # Table 2
    ((-0.02, 0.01, 0.8), V_R, V_R / 0.19099),
    ((0.01, -0.03, -2.5), V_R, -V_R / 0.28648),
    ((0.0, 0.0, 1.0), 0.02, 0.05),
    ((0.03, 0.0, 0.0), 0.0, 0.0),
])
def test_lyapunov_decreases_along_closed_loop(e0, v_R, w_R):
    h, n = 2e-3, 2500
    traj = _rk4_errors(e0, v_R, w_R, h, n)
    V = np.array([lyapunov(*e) for e in traj])
    assert np.all(np.diff(V) <= 1e-15 * V[:-1] + 1e-18)
    # numerical dV/dt along the trajectory vs -k1 e1^2 - k3 e3^2
    dV_num = (V[2:] - V[:-2]) / (2 * h)
    mid = traj[1:-1]
    dV_law = -K1 * mid[:, 0] ** 2 - K3 * mid[:, 2] ** 2
    np.testing.assert_allclose(dV_num, dV_law, atol=1e-4 * max(abs(dV_law[0]), 1e-9), rtol=1e-3)
    # V falls substantially; e3 decays at about exp(-k3 t) (0.074 after 5 s)
    assert V[-1] < 0.02 * V[0]
    assert abs(traj[-1][2]) <= 0.1 * abs(e0[2]) + 1e-12


# ---------------------------------------------------------------- torch twist (eqs. 13, 14)

def test_torch_twist_eqs_13_14():
    v_E, w_E = torch_twist(0.01, 0.002, 0.3, V_R, 0.04, K1, K3)
    assert v_E == pytest.approx(V_R * math.cos(0.3) + K1 * 0.01, rel=1e-14)
    assert w_E == pytest.approx(V_R * 0.002 * math.sin(0.3) / 0.3 + 0.04 + K3 * 0.3, rel=1e-14)
    # zero error: pure feed-forward of the reference twist
    assert torch_twist(0.0, 0.0, 0.0, V_R, 0.04, K1, K3) == (pytest.approx(V_R), pytest.approx(0.04))


def test_torch_twist_sinc_branch_continuous_at_e3_zero():
    e1, e2, w_R = 0.004, 0.02, 0.01
    v0, w0 = torch_twist(e1, e2, 0.0, 0.5, w_R, K1, K3)
    assert math.isfinite(v0) and math.isfinite(w0)
    assert w0 == pytest.approx(0.5 * e2 + w_R, abs=1e-17)
    for e3 in (1e-12, -1e-12, 1e-8, -5e-5, 1e-4 * (1 - 1e-9), 1e-4 * (1 + 1e-9), 1e-3):
        v, w = torch_twist(e1, e2, e3, 0.5, w_R, K1, K3)
        exact = 0.5 * e2 * (1 - e3 ** 2 / 6 + e3 ** 4 / 120) + w_R + K3 * e3
        assert w == pytest.approx(exact, abs=1e-16)
        assert abs(w - w0) <= (K3 + 1e-3) * abs(e3) + 1e-17
        assert abs(v - v0) <= 0.5 * e3 ** 2 + 1e-17


# ---------------------------------------------------------------- relative twist (eq. 17)

def _frame1_torch(pose_P, pose_E):
    """Torch position and psi in frame 1 from world poses of P and E."""
    xP, yP, pP = pose_P
    xE, yE, pE = pose_E
    c, s = math.cos(pP), math.sin(pP)
    dx, dy = xE - xP, yE - yP
    return np.array([c * dx + s * dy, -s * dx + c * dy, pE - pP + 0.5 * math.pi])


def _random_arm(rng):
    while True:
        th = _floats(rng.uniform(-math.pi, math.pi, size=3))
        if abs(math.sin(th[1])) > 0.1:
            return th


def test_relative_twist_matches_finite_difference_in_frame_1():
    rng = np.random.default_rng(3)
    dt = 1e-5
    for k in range(200):
        th = _random_arm(rng)
        xP, yP, pP = _floats(rng.uniform(-1, 1, size=3))
        v_P, w_P = float(rng.normal(0, 0.05)), float(rng.normal(0, 0.3))
        v_E, w_E = float(rng.normal(0, 0.05)), float(rng.normal(0, 0.3))
        x1, y1, psi = arm.forward(*th, *L)
        c, s = math.cos(pP), math.sin(pP)
        pose_E0 = (xP + c * x1 - s * y1, yP + s * x1 + c * y1, pP + psi - 0.5 * math.pi)
        pts = []
        for t in (-dt, dt):
            pose_P = unicycle_step(xP, yP, pP, v_P, w_P, t)
            pose_E = unicycle_step(*pose_E0, v_E, w_E, t)
            pts.append(_frame1_torch(pose_P, pose_E))
        fd = (pts[1] - pts[0]) / (2 * dt)
        got = relative_twist(*th, v_E, w_E, v_P, w_P, *L)
        np.testing.assert_allclose(got, fd, atol=1e-9)
        # the paper's printed (17) subtracts the E term: it must not agree in general
        if abs(v_E) > 1e-3:
            beta = psi - 0.5 * math.pi
            paper_x = -v_P + w_P * y1 - v_E * math.cos(beta)
            paper_y = -w_P * x1 - v_E * math.sin(beta)
            assert math.hypot(paper_x - fd[0], paper_y - fd[1]) > 1e-4


def test_relative_twist_zero_when_torch_rides_with_platform():
    # if E's world twist equals the platform's transport at E, the arm must not move
    rng = np.random.default_rng(4)
    for _ in range(50):
        th = _random_arm(rng)
        x1, y1, psi = arm.forward(*th, *L)
        v_P, w_P = float(rng.normal(0, 0.05)), float(rng.normal(0, 0.3))
        # transport velocity of E in frame 1: (v_P - w_P y1, w_P x1)
        vx, vy = v_P - w_P * y1, w_P * x1
        beta = psi - 0.5 * math.pi
        # choose v_E along phi_E only if transport is along phi_E: project and check the component
        v_E = vx * math.cos(beta) + vy * math.sin(beta)
        lateral = -vx * math.sin(beta) + vy * math.cos(beta)
        rx, ry, rw = relative_twist(*th, v_E, w_P, v_P, w_P, *L)
        assert rw == pytest.approx(0.0, abs=1e-15)
        # the remaining relative velocity is exactly minus the lateral transport
        assert rx == pytest.approx(lateral * math.sin(beta), abs=1e-13)
        assert ry == pytest.approx(-lateral * math.cos(beta), abs=1e-13)


# ---------------------------------------------------------------- manipulator law (eqs. 13-18)

def test_manipulator_law_moves_world_torch_like_unicycle():
    rng = np.random.default_rng(5)
    dt = 1e-5
    for _ in range(200):
        th = np.array(_random_arm(rng))
        e = _floats(rng.normal(size=3) * (0.01, 0.01, 0.3))
        v_R, w_R = float(rng.uniform(0, 0.02)), float(rng.normal(0, 0.05))
        xP, yP, pP = _floats(rng.uniform(-1, 1, size=3))
        v_P, w_P = float(rng.normal(0, 0.05)), float(rng.normal(0, 0.3))
        d1, d2, d3, v_E, w_E, damped = manipulator_law(*e, v_R, w_R, *th, v_P, w_P, K1, K3, *L,
                                                       det_J_min=1e-4, lambda_max=0.02)
        assert damped is False
        assert (v_E, w_E) == pytest.approx(torch_twist(*e, v_R, w_R, K1, K3), rel=1e-15)
        dth = np.array([d1, d2, d3])
        poses = []
        for t in (-dt, dt):
            x, y, p = unicycle_step(xP, yP, pP, v_P, w_P, t)
            x1, y1, psi = arm.forward(*(th + dth * t), *L)
            c, s = math.cos(p), math.sin(p)
            poses.append(np.array([x + c * x1 - s * y1, y + s * x1 + c * y1, p + psi - 0.5 * math.pi]))
        vel = (poses[1] - poses[0]) / (2 * dt)
        phi_E = pP + sum(th) - 0.5 * math.pi
        assert vel[0] == pytest.approx(v_E * math.cos(phi_E), abs=1e-9)
        assert vel[1] == pytest.approx(v_E * math.sin(phi_E), abs=1e-9)
        assert vel[2] == pytest.approx(w_E, abs=1e-9)


def _hold_error(th, e, v_R, w_R, v_P, w_P, H, hold):
    """Torch pose after holding the law's joint rates (and the platform twist) for H, against the
    unicycle the law asks for: (v_E, omega_E) held from the same pose (docs/model.md §8.7)."""
    d1, d2, d3, v_E, w_E, _ = manipulator_law(*e, v_R, w_R, *th, v_P, w_P, K1, K3, *L, hold=hold)
    x, y, p = unicycle_step(0.0, 0.0, 0.0, v_P, w_P, H)
    x1, y1, psi = arm.forward(*(np.array(th) + np.array([d1, d2, d3]) * H), *L)
    c, s = math.cos(p), math.sin(p)
    got = np.array([x + c * x1 - s * y1, y + s * x1 + c * y1])
    xE, yE, psiE = arm.forward(*th, *L)
    want = unicycle_step(xE, yE, psiE - 0.5 * math.pi, v_E, w_E, H)
    return float(np.hypot(*(got - np.array(want[:2]))))


def test_midpoint_hold_makes_the_held_rates_second_order_accurate():
    """Held joint rates move the torch off the commanded unicycle by O(H^2) per step (halving H quarters
    the error); solved at the predicted mid-step pose, by O(H^3) (an eighth)."""
    rng = np.random.default_rng(8)
    for _ in range(50):
        th = _random_arm(rng)
        e = _floats(rng.normal(size=3) * (0.001, 0.001, 0.05))
        v_R, w_R = float(rng.uniform(0.005, 0.01)), float(rng.normal(0, 0.3))
        v_P, w_P = float(rng.normal(0, 0.02)), float(rng.normal(0, 0.3))
        H = 0.02
        plain = [_hold_error(th, e, v_R, w_R, v_P, w_P, h, 0.0) for h in (H, H / 2)]
        mid = [_hold_error(th, e, v_R, w_R, v_P, w_P, h, h) for h in (H, H / 2)]
        assert plain[0] / plain[1] == pytest.approx(4.0, rel=0.1)
        assert mid[0] / mid[1] == pytest.approx(8.0, rel=0.2)
        assert mid[0] < 0.2 * plain[0]


def test_manipulator_law_hold_zero_is_the_paper_law():
    args = (0.001, -0.002, 0.1, V_R, 0.05, 0.9, 1.9, -1.2, 0.01, 0.1, K1, K3, *L)
    assert manipulator_law(*args, hold=0.0) == manipulator_law(*args)
    assert manipulator_law(*args, hold=0.01) != manipulator_law(*args)


def test_manipulator_law_damped_flag_near_singularity():
    out = manipulator_law(0.001, 0.0, 0.0, V_R, 0.0, 0.3, 0.0, 0.2, 0.01, 0.02, K1, K3, *L,
                          det_J_min=1e-3, lambda_max=0.02)
    assert out[5] is True
    assert all(math.isfinite(v) for v in out[:5])


def test_module_uses_shared_sinc():
    # torch_twist must agree with the platform sinc (one definition of sin(e3)/e3)
    from weldcosim.laws.platform import sinc
    for e3 in (0.0, 5e-5, 0.2, -1.3):
        _, w = tracking.torch_twist(0.0, 1.0, e3, 1.0, 0.0, K1, 0.0)
        assert w == pytest.approx(sinc(e3), abs=1e-16)


# ---------------------------------------------------------------- the step-exact law (docs/model.md §8.8)

def _continuous_torch(e, v_R, w_R, H):
    """The continuous closed loop over H from E at the origin (heading 0) with R at pose e: the world ODE of
    E as a unicycle under eqs. (13), (14) and R on its arc, integrated independently of the law's RK4."""
    from scipy.integrate import solve_ivp

    def f(t, z):
        xR, yR, pR = unicycle_step(e[0], e[1], e[2], v_R, w_R, t)
        v_E, w_E = torch_twist(*errors(xR, yR, pR, *z), v_R, w_R, K1, K3)
        return (v_E * math.cos(z[2]), v_E * math.sin(z[2]), w_E)
    return solve_ivp(f, (0.0, H), (0.0, 0.0, 0.0), method="DOP853", rtol=1e-12, atol=1e-15).y[:, -1]


def test_step_exact_rates_put_the_torch_where_the_continuous_loop_does():
    """Joint rates held over H with the platform's twist held: the torch lands on the continuous closed
    loop's pose at t + H (to 1e-10 m, 1e-9 rad), for steps up to 100 ms; the paper's rate law misses by
    far more."""
    rng = np.random.default_rng(16)
    for _ in range(40):
        th = _random_arm(rng)
        th[1] = abs(th[1])
        e = _floats(rng.normal(size=3) * (0.003, 0.002, 0.2))
        v_R, w_R = float(rng.uniform(0.005, 0.01)), float(rng.normal(0, 0.1))
        v_P, w_P = float(rng.normal(0, 0.02)), float(rng.normal(0, 0.2))
        H = float(rng.choice([0.001, 0.01, 0.05, 0.1]))
        want = _continuous_torch(e, v_R, w_R, H)
        xE, yE, psiE = arm.forward(*th, *L)
        got = {}
        for exact in (True, False):
            d1, d2, d3, *_ = manipulator_law(*e, v_R, w_R, *th, v_P, w_P, K1, K3, *L, hold=H, exact=exact)
            x, y, p = unicycle_step(0.0, 0.0, 0.0, v_P, w_P, H)
            x1, y1, psi = arm.forward(th[0] + d1 * H, th[1] + d2 * H, th[2] + d3 * H, *L)
            c, s = math.cos(p), math.sin(p)
            # the torch at t + H in frame 1 at t, then in E's frame at t (where want is)
            wx, wy = x + c * x1 - s * y1 - xE, y + s * x1 + c * y1 - yE
            b = psiE - 0.5 * math.pi
            got[exact] = (math.cos(b) * wx + math.sin(b) * wy, -math.sin(b) * wx + math.cos(b) * wy,
                          wrap(p + psi - psiE))
        assert math.hypot(got[True][0] - want[0], got[True][1] - want[1]) < 1e-10
        assert abs(wrap(got[True][2] - want[2])) < 1e-9
        if H >= 0.01:
            assert math.hypot(got[False][0] - want[0], got[False][1] - want[1]) > 100 * 1e-10


def test_step_exact_falls_back_to_the_rate_law_where_it_cannot_hold():
    """Near the singularity (damped) the step-exact law gives the mid-step rates of §8.7, flagged damped."""
    args = (0.001, 0.0, 0.0, V_R, 0.0, 0.3, 0.0005, 0.2, 0.01, 0.02, K1, K3, *L)
    got = manipulator_law(*args, det_J_min=1e-3, lambda_max=0.02, hold=0.01, exact=True)
    assert got == manipulator_law(*args, det_J_min=1e-3, lambda_max=0.02, hold=0.01)
    assert got[5] is True


def test_hold_for_first_step_and_later_steps():
    assert tracking.hold_for(True, False, 0.0, 0.02) == 0.02       # before the first step: hold_0
    assert tracking.hold_for(True, False, 0.01, 0.02) == 0.01      # then the last step
    assert tracking.hold_for(False, True, 0.0, 0.02) == 0.0        # midpoint_hold alone: first step uncorrected
    assert tracking.hold_for(False, True, 0.01, 0.02) == 0.01
    assert tracking.hold_for(False, False, 0.01, 0.02) == 0.0      # the paper's law


def test_undelay_rebuilds_the_present_from_readings_one_step_late():
    """docs/model.md §8.9: from Jacobi's readings (joint angles of t_k-1, errors of R(t_k-1) against the torch
    at t_k-2) and the last two steps' rates and platform twists, the errors and angles at t_k, exactly."""
    rng = np.random.default_rng(9)
    for _ in range(30):
        h = float(rng.choice([0.001, 0.01, 0.05]))
        th0 = _random_arm(rng)
        th0[1] = abs(th0[1])
        steps = [(tuple(_floats(rng.normal(0, 0.3, size=3))), tuple(_floats(rng.normal(0, [0.02, 0.3]))))
                 for _ in range(2)]                       # oldest first: [t_k-2, t_k-1], [t_k-1, t_k]
        poses, th = [(0.0, 0.0, 0.1)], [tuple(th0)]
        for d, (v, w) in steps:
            poses.append(unicycle_step(*poses[-1], v, w, h))
            th.append(tuple(a + da * h for a, da in zip(th[-1], d)))
        torch = [arm.world_torch(*p, *q, *L) for p, q in zip(poses, th)]
        v_R, w_R = float(rng.uniform(0.005, 0.01)), float(rng.normal(0, 0.3))
        R1 = (torch[1][0] + 0.004, torch[1][1] - 0.002, torch[1][2] + 0.1)
        R2 = unicycle_step(*R1, v_R, w_R, h)
        read = errors(*R1, *torch[0])
        e, now = tracking.undelay(*read, v_R, w_R, th[1], tuple(reversed(steps)), 1, h, *L)
        assert e == pytest.approx(errors(*R2, *torch[2]), abs=1e-12)
        assert now == pytest.approx(th[2], abs=1e-14)
        # and through present(): Gauss-Seidel readings are taken as they are
        assert tracking.present("gauss-seidel", *read, v_R, w_R, th[1], tuple(reversed(steps)), h, *L) == \
            (tuple(read), tuple(th[1]))


def test_junction_start_gives_the_continuous_loops_errors_after_a_curvature_jump_inside_the_step():
    """docs/model.md §8.8: the step was planned with the old yaw rate, R's rate jumped delta before its end;
    from the reading at the planned torch pose, junction_start recovers the continuous loop's errors (an
    independent world-frame integration with the jump at h - delta), and a reading off by noise keeps it."""
    from scipy.integrate import solve_ivp
    rng = np.random.default_rng(21)

    def law(v, w):
        return lambda a, b, c: torch_twist(a, b, c, v, w, K1, K3)
    for _ in range(20):
        h = float(rng.choice([0.01, 0.05]))
        delta = float(rng.uniform(0.05, 0.95)) * h
        e0 = tuple(_floats(rng.normal(size=3) * (0.001, 0.001, 0.05)))
        v_R, w_old, w_new = 0.0075, float(rng.normal(0, 0.1)), float(rng.normal(0, 0.4))
        # R from the pose e0 seen from E at the origin: old rate for h - delta, then the new one
        R_mid = unicycle_step(*e0, v_R, w_old, h - delta)
        R_end = unicycle_step(*R_mid, v_R, w_new, delta)
        planned = tracking.predict_errors(*e0, v_R, w_old, law(v_R, w_old), h, K1)
        # the torch where the step put it: the planned errors against R as predicted with the old rate
        R_pred = unicycle_step(*e0, v_R, w_old, h)
        c, s = math.cos(R_pred[2] - planned[2]), math.sin(R_pred[2] - planned[2])
        E = (R_pred[0] - c * planned[0] + s * planned[1], R_pred[1] - s * planned[0] - c * planned[1],
             R_pred[2] - planned[2])
        read = errors(*R_end, *E)

        def f(t, z):
            R = unicycle_step(*e0, v_R, w_old, t) if t <= h - delta else unicycle_step(*R_mid, v_R, w_new, t - (h - delta))
            w = w_old if t <= h - delta else w_new
            v_E, w_E = torch_twist(*errors(*R, *z), v_R, w, K1, K3)
            return (v_E * math.cos(z[2]), v_E * math.sin(z[2]), w_E)
        z = solve_ivp(f, (0.0, h - delta), (0.0, 0.0, 0.0), method="DOP853", rtol=1e-12, atol=1e-15).y[:, -1]
        z = solve_ivp(f, (h - delta, h), z, method="DOP853", rtol=1e-12, atol=1e-15).y[:, -1]
        want = errors(*R_end, *z)
        got = tracking.junction_start(*read, v_R, w_new, (*e0, v_R, w_old, h), law, K1)
        assert got == pytest.approx(want, abs=1e-10)
        noisy = tracking.junction_start(read[0] + 1e-6, *read[1:], v_R, w_new, (*e0, v_R, w_old, h), law, K1)
        assert noisy[0] - got[0] == pytest.approx(1e-6, abs=1e-9)
    assert tracking.junction_start(*read, v_R, w_old, (*e0, v_R, w_old, h), law, K1) is None   # no change


def test_delayed_junction_start_gives_the_continuous_loops_errors_after_a_change_read_a_step_late():
    """docs/model.md §8.9: under Jacobi a change of R's speed and yaw rate inside the step [0, h] is read at
    2h; both steps were planned with the old reference.  From the present errors at 2h (the torch where the
    second step put it, R where it is), delayed_junction_start recovers the continuous loop's errors (an
    independent world-frame integration with the change at h - delta), the curvature jumps and the dwell's
    stop of :func:`tracking.junction_start` alike; a reading off by noise keeps it; no change, no correction."""
    from scipy.integrate import solve_ivp
    rng = np.random.default_rng(16)

    def law(v, w):
        return lambda a, b, c: torch_twist(a, b, c, v, w, K1, K3)
    for i in range(30):
        h = float(rng.choice([0.01, 0.02, 0.05]))
        delta = float(rng.uniform(0.05, 0.95)) * h        # from the change to the end of the first step
        # a curvature jump (a fillet's start, slowed), its end, a dwell's start (R stops and turns), its end
        # (R travels on: the time from the along-seam error, exact for a torch on the seam's heading)
        v_old, w_old, v_new, w_new = [(0.0075, float(rng.normal(0, 0.1)), 0.0075, float(rng.normal(0, 0.4))),
                                      (0.0075, 0.0, 0.005, 0.25), (0.005, -0.25, 0.0075, 0.0),
                                      (0.0075, 0.0, 0.0, -0.25), (0.0, 0.0, 0.0075, 0.0)][i % 5]
        e0 = tuple(_floats(rng.normal(size=3) * ((0.001, 0.001, 0.05) if v_old else (0.001, 0.0, 0.0))))
        t_j = h - delta
        R_j = unicycle_step(*e0, v_old, w_old, t_j)
        R_now = unicycle_step(*R_j, v_new, w_new, h + delta)
        # the controller's two plans: from e0 with the old reference, then from the errors it expected at h
        c_1 = tracking.predict_errors(*e0, v_old, w_old, law(v_old, w_old), h, K1)
        planned = tracking.predict_errors(*c_1, v_old, w_old, law(v_old, w_old), h, K1)
        # the torch where the second step put it: the planned errors against R as predicted with the old reference
        R_pred = unicycle_step(*e0, v_old, w_old, 2 * h)
        c, s = math.cos(R_pred[2] - planned[2]), math.sin(R_pred[2] - planned[2])
        E = (R_pred[0] - c * planned[0] + s * planned[1], R_pred[1] - s * planned[0] - c * planned[1],
             R_pred[2] - planned[2])
        present = errors(*R_now, *E)

        def f(t, z):
            R = unicycle_step(*e0, v_old, w_old, t) if t <= t_j else unicycle_step(*R_j, v_new, w_new, t - t_j)
            v, w = (v_old, w_old) if t <= t_j else (v_new, w_new)
            v_E, w_E = torch_twist(*errors(*R, *z), v, w, K1, K3)
            return (v_E * math.cos(z[2]), v_E * math.sin(z[2]), w_E)
        z = solve_ivp(f, (0.0, t_j), (0.0, 0.0, 0.0), method="DOP853", rtol=1e-12, atol=1e-15).y[:, -1]
        z = solve_ivp(f, (t_j, 2 * h), z, method="DOP853", rtol=1e-12, atol=1e-15).y[:, -1]
        want = errors(*R_now, *z)
        plans = ((*c_1, v_old, w_old, h), (*e0, v_old, w_old, h))
        got = tracking.delayed_junction_start(*present, v_new, w_new, plans, law, K1)
        assert got == pytest.approx(want, abs=1e-10)
        # the uncorrected plan starts from the present, which lags the continuous loop
        assert max(abs(a - b) for a, b in zip(present, want)) > 1e-3 * h
        # (e_2: the one reading the time since the change is not taken from)
        noisy = tracking.delayed_junction_start(present[0], present[1] + 1e-6, present[2], v_new, w_new, plans,
                                                law, K1)
        assert noisy[1] - got[1] == pytest.approx(1e-6, abs=1e-9)
    assert tracking.delayed_junction_start(*present, v_old, w_old, plans, law, K1) is None      # no change read
    assert tracking.delayed_junction_start(*present, v_new, w_new, (plans[0], None), law, K1) is None


def test_predict_errors_is_rk4_on_error_rates_bit_for_bit():
    """predict_errors writes error_rates out per stage: the same operations, so the same doubles."""
    def rk4(e, v_R, w_R, twist, h, rate):
        n = max(1, math.ceil(h * rate / 0.05))
        dt = h / n
        for _ in range(n):
            k1 = tracking.error_rates(*e, v_R, w_R, *twist(*e))
            p = tuple(a + 0.5 * dt * b for a, b in zip(e, k1))
            k2 = tracking.error_rates(*p, v_R, w_R, *twist(*p))
            p = tuple(a + 0.5 * dt * b for a, b in zip(e, k2))
            k3 = tracking.error_rates(*p, v_R, w_R, *twist(*p))
            p = tuple(a + dt * b for a, b in zip(e, k3))
            k4 = tracking.error_rates(*p, v_R, w_R, *twist(*p))
            e = tuple(a + dt / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4) for a, b1, b2, b3, b4 in zip(e, k1, k2, k3, k4))
        return e
    rng = np.random.default_rng(7)
    for _ in range(300):
        e = (float(rng.normal(0, 0.003)), float(rng.normal(0, 0.003)), float(rng.normal(0, 0.2)))
        v_R, w_R, h = float(rng.uniform(0, 0.02)), float(rng.normal(0, 0.3)), float(rng.choice([1e-3, 0.01, 0.05]))
        for twist, rate in ((tracking.torch_law(v_R, w_R, K1, K3), max(K1, K3)),
                            (lambda a, b, c: torch_twist(a, b, c, v_R, w_R, K1, K3), max(K1, K3)),
                            (tracking.kanayama_torch_law(v_R, w_R, K1, 4444.0, 133.3), max(K1, v_R * 133.3))):
            assert tracking.predict_errors(*e, v_R, w_R, twist, h, rate) == rk4(e, v_R, w_R, twist, h, rate)


def test_the_laws_as_functions_of_the_errors_are_the_twists():
    rng = np.random.default_rng(8)
    for _ in range(200):
        e = (float(rng.normal(0, 0.003)), float(rng.normal(0, 0.003)), float(rng.choice([0.0, 5e-5, -0.3, 1.0])))
        v_R, w_R = float(rng.uniform(0, 0.02)), float(rng.normal(0, 0.3))
        assert tracking.torch_law(v_R, w_R, K1, K3)(*e) == torch_twist(*e, v_R, w_R, K1, K3)
        assert (tracking.kanayama_torch_law(v_R, w_R, K1, 4444.0, 133.3)(*e)
                == tracking.kanayama_twist(*e, v_R, w_R, K1, 4444.0, 133.3))
    # R's arc over a hold is cached: keys that compare equal (+0 and -0) give the same pose, bit for bit
    def bits(pose):
        return tuple(struct.pack("<d", x) for x in pose)
    for v, w, h in ((0.0075, 0.0, 0.001), (0.0, 0.2, 0.01), (0.0, 0.0, 0.02), (0.0075, -0.25, 0.001)):
        def zero_flipped(x):
            return -x if x == 0.0 else x                  # -0.0 for 0.0, others unchanged
        for v_, w_ in ((v, w), (zero_flipped(v), w), (v, zero_flipped(w)), (zero_flipped(v), zero_flipped(w))):
            pose = tracking.unicycle_step(0.0, 0.0, 0.0, v_, w_, h)
            assert bits(tracking._arc(v_, w_, h)) == bits(pose)
            assert bits(pose) == bits(tracking.unicycle_step(0.0, 0.0, 0.0, v, w, h))


def test_reference_changed_is_where_junction_start_looks_for_a_junction():
    plan = (0.001, -0.002, 0.01, 0.0075, 0.0, 0.01)
    assert not tracking.reference_changed(0.0075, 0.0, plan) and not tracking.reference_changed(0.0075, -0.0, plan)
    assert tracking.reference_changed(0.0075, 0.02, plan) and tracking.reference_changed(0.0, 0.0, plan)
    assert not tracking.reference_changed(0.0075, 0.02, None)
    law = lambda v, w: tracking.torch_law(v, w, K1, K3)      # noqa: E731
    for v_R, w_R in ((0.0075, 0.0), (0.0075, -0.0), (0.0075, 0.02), (0.0, 0.0)):
        got = tracking.junction_start(0.001, -0.002, 0.01, v_R, w_R, plan, law, K1)
        assert (got is None) == (not tracking.reference_changed(v_R, w_R, plan))
        late = tracking.delayed_junction_start(0.001, -0.002, 0.01, v_R, w_R, (plan, plan), law, K1)
        assert (late is None) == (not tracking.reference_changed(v_R, w_R, plan))
