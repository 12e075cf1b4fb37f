"""Tests of weldcosim.laws.avoidance (Case 2 platform law, docs/model.md §6.2)."""
import math

import numpy as np
import pytest

from weldcosim.laws import arm
from weldcosim.laws.avoidance import (compensation_speed, platform_twist, reach, switch,
                                      wrist_absolute_velocity)
from weldcosim.laws.platform import unicycle_step

L1, L2 = 0.250, 0.150
SAF = math.pi / 6
V_IN, V_OUT = 0.005, 0.010
DELTA = math.radians(5.0)


def _f(a):
    return [float(v) for v in a]


# ---------------------------------------------------------------- reach (eq. 19)

def test_reach_equals_wrist_distance():
    rng = np.random.default_rng(0)
    for _ in range(200):
        t1, t2 = _f(rng.uniform(-math.pi, math.pi, size=2))
        l1, l2 = _f(rng.uniform(0.05, 0.5, size=2))
        assert reach(t2, l1, l2) == pytest.approx(math.hypot(*arm.wrist(t1, t2, l1, l2)), rel=1e-12)


def test_reach_extremes():
    assert reach(0.0, L1, L2) == pytest.approx(L1 + L2)
    assert reach(math.pi, L1, L2) == pytest.approx(L1 - L2)
    assert reach(math.pi / 2, L1, L2) == pytest.approx(math.hypot(L1, L2))


# ---------------------------------------------------------------- sign rule and v_Comp

def test_switch_saturates_outside_boundary_layer():
    for t2 in (0.0, 0.3, math.pi / 2 - DELTA, math.pi / 2 - DELTA * 1.0001):
        assert switch(t2, DELTA) == pytest.approx(1.0, abs=1e-12)
    for t2 in (math.pi, 2.5, math.pi / 2 + DELTA * 1.0001):
        assert switch(t2, DELTA) == pytest.approx(-1.0, abs=1e-12)
    assert switch(math.pi / 2 + DELTA, DELTA) == pytest.approx(-1.0, abs=1e-12)


def test_switch_linear_inside_boundary_layer():
    assert switch(math.pi / 2, DELTA) == pytest.approx(0.0, abs=1e-15)
    for frac in (-0.9, -0.5, -0.1, 0.1, 0.5, 0.9):
        assert switch(math.pi / 2 - frac * DELTA, DELTA) == pytest.approx(frac, abs=1e-12)
    grid = np.linspace(0.0, math.pi, 1001)
    vals = [switch(float(t), DELTA) for t in grid]
    assert all(a >= b for a, b in zip(vals, vals[1:]))            # non-increasing
    assert all(-1.0 <= v <= 1.0 for v in vals)


@pytest.mark.parametrize("delta", [0.0, -1.0])
def test_switch_relay(delta):
    assert switch(math.pi / 2 - 1e-12, delta) == 1
    assert switch(math.pi / 2 + 1e-12, delta) == -1
    assert switch(0.1, delta) == 1 and switch(3.0, delta) == -1
    assert switch(math.pi / 2, delta) == 0


def test_compensation_speed_band_edges():
    assert compensation_speed(SAF, SAF, V_IN, V_OUT) == V_IN
    assert compensation_speed(math.pi - SAF, SAF, V_IN, V_OUT) == V_IN
    assert compensation_speed(math.pi / 2, SAF, V_IN, V_OUT) == V_IN
    assert compensation_speed(SAF - 1e-12, SAF, V_IN, V_OUT) == V_OUT
    assert compensation_speed(math.pi - SAF + 1e-12, SAF, V_IN, V_OUT) == V_OUT
    for t2 in (0.0, 0.1, math.pi, 3.0, -0.5):
        assert compensation_speed(t2, SAF, V_IN, V_OUT) == V_OUT


# ---------------------------------------------------------------- J3 absolute velocity

def _world_wrist(pose_P, t1, t2):
    x, y, p = pose_P
    wx, wy = arm.wrist(t1, t2, L1, L2)
    c, s = math.cos(p), math.sin(p)
    return np.array([x + c * wx - s * wy, y + s * wx + c * wy])


def test_wrist_absolute_velocity_matches_finite_difference():
    rng = np.random.default_rng(1)
    dt = 1e-5
    for _ in range(200):
        t1, t2 = _f(rng.uniform(-math.pi, math.pi, size=2))
        d1, d2 = _f(rng.normal(0, 0.3, size=2))
        v_P, w_P = float(rng.normal(0, 0.05)), float(rng.normal(0, 0.3))
        P0 = tuple(_f(rng.uniform(-1, 1, size=3)))
        pts = [_world_wrist(unicycle_step(*P0, v_P, w_P, t), t1 + d1 * t, t2 + d2 * t) for t in (-dt, dt)]
        vw = (pts[1] - pts[0]) / (2 * dt)
        c, s = math.cos(P0[2]), math.sin(P0[2])
        v1 = (c * vw[0] + s * vw[1], -s * vw[0] + c * vw[1])      # into frame 1
        assert wrist_absolute_velocity(t1, t2, d1, d2, v_P, w_P, L1, L2) == pytest.approx(v1, abs=1e-9)


# ---------------------------------------------------------------- platform twist

def _expected_s_vcomp(t2, delta):
    """Spec of docs/model.md §6.2, written out independently of the module."""
    u = (math.pi / 2 - t2)
    s = math.copysign(1.0, u) if delta == 0 else max(-1.0, min(1.0, u / delta))
    v = V_IN if SAF <= t2 <= math.pi - SAF else V_OUT
    return s * v


@pytest.mark.parametrize("delta", [DELTA, 0.0])
def test_dR_dt_is_minus_s_vcomp_when_platform_moves_with_desired_velocity(delta):
    """R = |P J3| in the world.  J3 moves as the arm and the realised platform twist
    make it move; if the platform centre moves with V_P = V_d, then dR/dt = -s v_Comp."""
    rng = np.random.default_rng(2 if delta else 3)
    dt = 1e-5
    checked = 0
    while checked < 150:
        t1 = float(rng.uniform(-math.pi, math.pi))
        t2 = float(rng.uniform(0.05, math.pi - 0.05))
        d1, d2 = _f(rng.normal(0, 0.05, size=2))
        v_P, w_P = float(rng.normal(0.01, 0.02)), float(rng.normal(0, 0.05))
        P0 = tuple(_f(rng.uniform(-1, 1, size=3)))
        vdx, w_cmd = platform_twist(t1, t2, d1, d2, v_P, w_P, L1, L2, SAF, V_IN, V_OUT, 1.0, delta)
        alpha = w_cmd                                   # k_phi = 1
        assert -math.pi / 2 < alpha <= math.pi / 2
        if abs(math.cos(alpha)) < 0.2 or abs(vdx) < 1e-4:
            continue                                    # V_d,y not recoverable accurately
        vdy = vdx * math.tan(alpha)                     # V_d in frame 1
        c, s = math.cos(P0[2]), math.sin(P0[2])
        Vd_world = np.array([c * vdx - s * vdy, s * vdx + c * vdy])
        Rs = []
        for t in (-dt, dt):
            j3 = _world_wrist(unicycle_step(*P0, v_P, w_P, t), t1 + d1 * t, t2 + d2 * t)
            p_cmd = np.array(P0[:2]) + Vd_world * t
            Rs.append(np.linalg.norm(j3 - p_cmd))
        dR = (Rs[1] - Rs[0]) / (2 * dt)
        assert dR == pytest.approx(-_expected_s_vcomp(t2, delta), abs=1e-9)
        checked += 1


def test_platform_follows_j3_when_compensation_is_zero():
    rng = np.random.default_rng(4)
    for _ in range(100):
        t1, t2 = float(rng.uniform(-math.pi, math.pi)), float(rng.uniform(0.1, 3.0))
        d1, d2 = _f(rng.normal(0, 0.05, size=2))
        v_P, w_P = float(rng.normal(0.01, 0.02)), float(rng.normal(0, 0.05))
        vjx, vjy = wrist_absolute_velocity(t1, t2, d1, d2, v_P, w_P, L1, L2)
        v, w = platform_twist(t1, t2, d1, d2, v_P, w_P, L1, L2, SAF, 0.0, 0.0, 0.7, DELTA)
        assert v == pytest.approx(vjx, abs=1e-15)                # v_P = V_d,x
        a = math.atan(vjy / vjx) if vjx != 0 else math.pi / 2    # direction mod pi in (-pi/2, pi/2]
        assert w == pytest.approx(0.7 * a, abs=1e-12)


def test_platform_twist_reverse_allowed():
    # arm at rest, no rotation, no compensation: V_d = (v_P, 0)
    assert platform_twist(0.5, 1.9, 0.0, 0.0, -0.05, 0.0, L1, L2, SAF, 0.0, 0.0, 0.5, DELTA) == \
        pytest.approx((-0.05, 0.0), abs=1e-15)
    assert platform_twist(0.5, 1.9, 0.0, 0.0, 0.05, 0.0, L1, L2, SAF, 0.0, 0.0, 0.5, DELTA) == \
        pytest.approx((0.05, 0.0), abs=1e-15)
    # nothing moves: zero command, no NaN
    assert platform_twist(0.5, math.pi / 2, 0.0, 0.0, 0.0, 0.0, L1, L2, SAF, V_IN, V_OUT, 0.5, DELTA) == (0.0, 0.0)


def test_platform_twist_alpha_stays_in_half_open_interval():
    rng = np.random.default_rng(5)
    k_phi = 0.5
    for _ in range(2000):
        t1, t2 = float(rng.uniform(-math.pi, math.pi)), float(rng.uniform(0.01, math.pi - 0.01))
        d1, d2 = _f(rng.normal(0, 0.2, size=2))
        v_P, w_P = float(rng.normal(0, 0.05)), float(rng.normal(0, 0.3))
        v, w = platform_twist(t1, t2, d1, d2, v_P, w_P, L1, L2, SAF, V_IN, V_OUT, k_phi, DELTA)
        alpha = w / k_phi
        assert -math.pi / 2 < alpha <= math.pi / 2 + 1e-15
        # the heading (cos alpha, sin alpha) is parallel to V_d: v_P = V_d,x has the sign of cos alpha
        # toward the commanded direction; reversing means v < 0 with |alpha| <= pi/2
        x, y = arm.wrist(t1, t2, L1, L2)
        vjx, vjy = wrist_absolute_velocity(t1, t2, d1, d2, v_P, w_P, L1, L2)
        g = _expected_s_vcomp(t2, DELTA) / math.hypot(x, y)
        vdx, vdy = vjx + g * x, vjy + g * y
        assert v == pytest.approx(vdx, abs=1e-15)
        assert abs(math.sin(alpha) * vdx - math.cos(alpha) * vdy) < 1e-12   # parallel


@pytest.mark.parametrize("w_P", [0.2, -0.2])
def test_platform_twist_sideways_desired_velocity_maps_to_plus_half_pi(w_P):
    # arm at rest, no compensation: V_d = (v_P - w_P y_J3, w_P x_J3); choose v_P so V_d,x = 0
    t1, t2 = 0.3, 1.9
    x, y = arm.wrist(t1, t2, L1, L2)
    assert x > 0
    v, w = platform_twist(t1, t2, 0.0, 0.0, w_P * y, w_P, L1, L2, SAF, 0.0, 0.0, 0.5, DELTA)
    assert v == 0.0
    # alpha = +-pi/2 are the same line; the interval (-pi/2, pi/2] keeps +pi/2
    assert w == pytest.approx(0.5 * math.pi / 2, abs=1e-15)
