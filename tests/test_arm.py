"""Tests of weldcosim.laws.arm (corrected eqs. 1-5, docs/model.md §5.3 and §1.2)."""
import math

import numpy as np
import pytest

from weldcosim.laws import arm
from weldcosim.laws.arm import UnreachableError

L = (0.250, 0.150, 0.070)               # Table 2
THETA_TABLE2 = tuple(math.radians(a) for a in (55.58, 111.57, -62.45))


def _rng(seed=0):
    return np.random.default_rng(seed)


def _random_config(rng):
    return tuple(float(a) for a in rng.uniform(-math.pi, math.pi, size=3))


def _random_lengths(rng):
    return tuple(float(a) for a in rng.uniform(0.05, 0.5, size=3))


def _angle_diff(a, b):
    """a - b reduced to (-pi, pi] (independent of the module's wrap)."""
    return math.remainder(a - b, 2.0 * math.pi)


# ---------------------------------------------------------------- jacobian

def test_jacobian_matches_finite_difference_of_forward():
    rng = _rng(1)
    h = 1e-6
    for k in range(200):
        th = np.array(_random_config(rng))
        lengths = L if k % 2 == 0 else _random_lengths(rng)
        J = np.array(arm.jacobian(*th, *lengths))
        assert J.shape == (3, 3)
        J_fd = np.empty((3, 3))
        for j in range(3):
            dp = np.zeros(3)
            dp[j] = h
            fp = np.array(arm.forward(*(th + dp), *lengths))
            fm = np.array(arm.forward(*(th - dp), *lengths))
            J_fd[:, j] = (fp - fm) / (2 * h)
        np.testing.assert_allclose(J, J_fd, atol=1e-8, rtol=0)


def test_det_of_jacobian_equals_det_jacobian():
    rng = _rng(2)
    for k in range(200):
        th = _random_config(rng)
        lengths = L if k % 2 == 0 else _random_lengths(rng)
        l1, l2, _ = lengths
        d_np = np.linalg.det(np.array(arm.jacobian(*th, *lengths)))
        d = arm.det_jacobian(th[1], l1, l2)
        assert d == pytest.approx(l1 * l2 * math.sin(th[1]), abs=1e-15)
        assert d_np == pytest.approx(d, abs=1e-12)


@pytest.mark.parametrize("theta_2", [0.0, math.pi, -math.pi])
def test_det_jacobian_vanishes_at_singularity(theta_2):
    assert abs(arm.det_jacobian(theta_2, L[0], L[1])) < 1e-15
    J = np.array(arm.jacobian(0.3, theta_2, -0.4, *L))
    assert np.linalg.matrix_rank(J, tol=1e-10) == 2


def test_det_jacobian_does_not_depend_on_theta_1_theta_3_or_l_3():
    rng = _rng(3)
    for _ in range(20):
        t2 = rng.uniform(0.1, 3.0)
        dets = [np.linalg.det(np.array(arm.jacobian(rng.uniform(-3, 3), t2, rng.uniform(-3, 3),
                                                    L[0], L[1], rng.uniform(0.01, 0.3))))
                for _ in range(5)]
        np.testing.assert_allclose(dets, arm.det_jacobian(t2, L[0], L[1]), atol=1e-13)


# ---------------------------------------------------------------- forward / wrist

def test_forward_zero_configuration_is_stretched_along_x1():
    x, y, psi = arm.forward(0.0, 0.0, 0.0, *L)
    assert (x, y, psi) == pytest.approx((sum(L), 0.0, 0.0), abs=1e-15)
    x, y, psi = arm.forward(math.pi / 2, 0.0, 0.0, *L)
    assert (x, y, psi) == pytest.approx((0.0, sum(L), math.pi / 2), abs=1e-15)


def test_wrist_is_torch_minus_link_3_along_psi():
    rng = _rng(4)
    for _ in range(100):
        t1, t2, t3 = _random_config(rng)
        x, y, psi = arm.forward(t1, t2, t3, *L)
        xw, yw = arm.wrist(t1, t2, L[0], L[1])
        assert xw == pytest.approx(x - L[2] * math.cos(psi), abs=1e-14)
        assert yw == pytest.approx(y - L[2] * math.sin(psi), abs=1e-14)


def test_table_2_angles_give_the_start_torch_and_wrist():
    x, y, psi = arm.forward(*THETA_TABLE2, *L)
    assert x * 1e3 == pytest.approx(-22.69, abs=0.006)
    assert y * 1e3 == pytest.approx(307.30, abs=0.006)
    assert math.degrees(psi) == pytest.approx(104.70, abs=1e-9)
    xw, yw = arm.wrist(THETA_TABLE2[0], THETA_TABLE2[1], L[0], L[1])
    assert xw * 1e3 == pytest.approx(-4.93, abs=0.006)
    assert yw * 1e3 == pytest.approx(239.59, abs=0.006)


# ---------------------------------------------------------------- inverse

def test_fk_ik_round_trip_over_reachable_workspace():
    rng = _rng(5)
    for k in range(500):
        lengths = L if k % 2 == 0 else _random_lengths(rng)
        t1 = rng.uniform(-math.pi, math.pi)
        t2 = rng.uniform(0.0, math.pi)
        t3 = rng.uniform(-math.pi, math.pi)
        if not 0.0 < t2 < math.pi:
            continue
        pose = arm.forward(t1, t2, t3, *lengths)
        ik = arm.inverse(*pose, *lengths)
        assert 0.0 <= ik[1] <= math.pi                 # elbow branch of Table 2
        for got, want in zip(ik, (t1, t2, t3)):
            assert abs(_angle_diff(got, want)) < 1e-8
        x, y, psi = arm.forward(*ik, *lengths)
        assert x == pytest.approx(pose[0], abs=1e-12)
        assert y == pytest.approx(pose[1], abs=1e-12)
        assert abs(_angle_diff(psi, pose[2])) < 1e-12


def test_ik_of_table_2_torch_pose_gives_table_2_angles():
    pose = arm.forward(*THETA_TABLE2, *L)
    ik = arm.inverse(*pose, *L)
    for got, want in zip(ik, THETA_TABLE2):
        assert abs(_angle_diff(got, want)) < 1e-10


def test_ik_uses_wrist_not_torch_for_law_of_cosines():
    # paper eq. (2) as printed (law of cosines on E) would give a different theta_2
    x, y, psi = arm.forward(*THETA_TABLE2, *L)
    c2_paper = (x * x + y * y - L[0] ** 2 - L[1] ** 2) / (2 * L[0] * L[1])
    _, t2, _ = arm.inverse(x, y, psi, *L)
    assert t2 == pytest.approx(THETA_TABLE2[1], abs=1e-10)
    assert not (-1.0 <= c2_paper <= 1.0) or abs(math.acos(c2_paper) - t2) > 1e-3


@pytest.mark.parametrize("theta_2", [0.0, math.pi])
def test_ik_accepts_boundary_of_annulus_from_fk(theta_2):
    """The docstring says the annulus |l1-l2| <= r <= l1+l2 is reachable (closed).
    A fully stretched / folded pose produced by forward() must be invertible."""
    failures = []
    for t1 in np.linspace(-3.0, 3.0, 13):
        for t3 in np.linspace(-3.0, 3.0, 13):
            pose = arm.forward(t1, theta_2, t3, *L)
            try:
                ik = arm.inverse(*pose, *L)
            except UnreachableError as exc:
                failures.append((float(t1), float(t3), str(exc)))
                continue
            assert abs(_angle_diff(ik[1], theta_2)) < 1e-6
            back = arm.forward(*ik, *L)
            assert back[0] == pytest.approx(pose[0], abs=1e-9)
            assert back[1] == pytest.approx(pose[1], abs=1e-9)
    assert not failures, (f"{len(failures)} of 169 boundary poses rejected, e.g. "
                          f"theta_1={failures[0][0]}, theta_3={failures[0][1]}: {failures[0][2]}")


@pytest.mark.parametrize("wrist_r", [0.45, 0.41, 0.09, 0.0, 1.0])
def test_inverse_raises_for_points_out_of_reach(wrist_r):
    psi = 0.7
    ang = -1.1
    x = wrist_r * math.cos(ang) + L[2] * math.cos(psi)
    y = wrist_r * math.sin(ang) + L[2] * math.sin(psi)
    with pytest.raises(UnreachableError) as info:
        arm.inverse(x, y, psi, *L)
    msg = str(info.value)
    assert isinstance(info.value, ValueError)
    # helpful: states the wrist distance and the reachable range
    assert f"{wrist_r:.4f}" in msg
    assert "0.1000" in msg and "0.4000" in msg


def test_inverse_accepts_points_just_inside_reach():
    for r in (0.1 + 1e-6, 0.4 - 1e-6, 0.25):
        psi = 0.2
        x = r + L[2] * math.cos(psi)
        y = L[2] * math.sin(psi)
        t1, t2, t3 = arm.inverse(x, y, psi, *L)
        back = arm.forward(t1, t2, t3, *L)
        assert back[:2] == pytest.approx((x, y), abs=1e-12)


# ---------------------------------------------------------------- joint rates

def test_joint_rates_solve_jacobian_system_away_from_singularity():
    rng = _rng(6)
    n = 0
    while n < 300:
        th = _random_config(rng)
        if abs(math.sin(th[1])) < 0.05:
            continue
        n += 1
        lengths = L if n % 2 == 0 else _random_lengths(rng)
        v = [float(a) for a in rng.normal(size=3) * np.array([0.05, 0.05, 0.3])]
        J = np.array(arm.jacobian(*th, *lengths))
        want = np.linalg.solve(J, v)
        for det_min in (0.0, 1e-6):
            d1, d2, d3, damped = arm.joint_rates(*th, *v, *lengths, det_J_min=det_min, lambda_max=0.02)
            assert damped is False
            np.testing.assert_allclose((d1, d2, d3), want, rtol=1e-9, atol=1e-12)
            np.testing.assert_allclose(J @ np.array([d1, d2, d3]), v, atol=1e-12)


@pytest.mark.parametrize("theta_2", [0.0, math.pi])
def test_joint_rates_finite_and_damped_exactly_at_singularity(theta_2):
    rng = _rng(7)
    for _ in range(50):
        t1, t3 = (float(a) for a in rng.uniform(-math.pi, math.pi, size=2))
        v = [float(a) for a in rng.normal(size=3) * np.array([0.05, 0.05, 0.3])]
        d1, d2, d3, damped = arm.joint_rates(t1, theta_2, t3, *v, *L, det_J_min=1e-3, lambda_max=0.02)
        assert damped is True
        assert all(math.isfinite(d) for d in (d1, d2, d3))
        # the orientation row of J is never singular: it is satisfied exactly
        assert d1 + d2 + d3 == pytest.approx(v[2], abs=1e-12)
        assert max(abs(d1), abs(d2)) < 1e3


def _wrist_jacobian_fd(t1, t2, l1, l2, h=1e-7):
    cols = []
    for d in ((h, 0.0), (0.0, h)):
        p = np.array(arm.wrist(t1 + d[0], t2 + d[1], l1, l2))
        m = np.array(arm.wrist(t1 - d[0], t2 - d[1], l1, l2))
        cols.append((p - m) / (2 * h))
    return np.column_stack(cols)


def test_damped_rates_satisfy_damped_least_squares_normal_equations():
    """Below det_J_min the two-link part minimises |J2 x - v_W|^2 + lambda^2 |x|^2."""
    rng = _rng(8)
    det_min, lam_max = 1e-3, 0.02
    l1, l2, l3 = L
    for t2 in (0.0, 0.01, -0.02, math.pi - 0.005, math.pi):
        t1, t3 = (float(a) for a in rng.uniform(-math.pi, math.pi, size=2))
        v = [float(a) for a in rng.normal(size=3) * np.array([0.05, 0.05, 0.3])]
        d1, d2, _, damped = arm.joint_rates(t1, t2, t3, *v, *L, det_J_min=det_min, lambda_max=lam_max)
        assert damped is True
        psi = t1 + t2 + t3
        v_w = np.array([v[0] + v[2] * l3 * math.sin(psi), v[1] - v[2] * l3 * math.cos(psi)])
        J2 = _wrist_jacobian_fd(t1, t2, l1, l2)
        det = l1 * l2 * math.sin(t2)
        lam2 = lam_max ** 2 * (1.0 - (det / det_min) ** 2)
        x = np.array([d1, d2])
        grad = J2.T @ (J2 @ x - v_w) + lam2 * x
        assert np.max(np.abs(grad)) < 1e-7 * (1 + np.max(np.abs(x)))


def test_joint_rates_continuous_across_damping_threshold():
    det_min = 1e-3
    t2c = math.asin(det_min / (L[0] * L[1]))
    v = (0.01, -0.02, 0.05)
    below = arm.joint_rates(0.4, t2c * (1 - 1e-9), -0.3, *v, *L, det_J_min=det_min, lambda_max=0.02)
    above = arm.joint_rates(0.4, t2c * (1 + 1e-9), -0.3, *v, *L, det_J_min=det_min, lambda_max=0.02)
    assert below[3] is True and above[3] is False
    np.testing.assert_allclose(below[:3], above[:3], rtol=1e-6)


# ---------------------------------------------------------------- wrist velocity

def test_wrist_velocity_matches_finite_difference_of_wrist():
    rng = _rng(9)
    h = 1e-6
    for k in range(200):
        t1, t2 = rng.uniform(-math.pi, math.pi, size=2)
        dt1, dt2 = rng.normal(size=2)
        l1, l2 = (L[0], L[1]) if k % 2 == 0 else rng.uniform(0.05, 0.5, size=2)
        p = np.array(arm.wrist(t1 + dt1 * h, t2 + dt2 * h, l1, l2))
        m = np.array(arm.wrist(t1 - dt1 * h, t2 - dt2 * h, l1, l2))
        np.testing.assert_allclose(arm.wrist_velocity(t1, t2, dt1, dt2, l1, l2), (p - m) / (2 * h),
                                   atol=1e-9)
