"""Tests of weldcosim.laws.platform (eq. 6 and the exact unicycle, docs/model.md §2.1)."""
import math

import numpy as np
import pytest

from weldcosim.laws.platform import sinc, twist, unicycle_step, wheel_speeds

B, R = 0.105, 0.025


def test_wheel_speeds_of_pure_translation_and_pure_rotation():
    wr, wl = wheel_speeds(0.1, 0.0, B, R)
    assert wr == pytest.approx(4.0) and wl == pytest.approx(4.0)
    wr, wl = wheel_speeds(0.0, 1.0, B, R)
    assert wr == pytest.approx(B / R) and wl == pytest.approx(-B / R)   # right wheel forward for CCW


def test_wheel_rim_speeds_do_not_depend_on_radius():
    for r in (0.01, 0.025, 0.2):
        wr, wl = wheel_speeds(0.02, 0.3, B, r)
        assert wr * r == pytest.approx(0.02 + B * 0.3)
        assert wl * r == pytest.approx(0.02 - B * 0.3)


def test_wheel_speeds_twist_round_trip():
    rng = np.random.default_rng(0)
    for _ in range(200):
        v, w = rng.normal(size=2) * (0.05, 0.5)
        b, r = rng.uniform(0.05, 0.3), rng.uniform(0.01, 0.1)
        assert twist(*wheel_speeds(v, w, b, r), b, r) == pytest.approx((v, w), abs=1e-14)
        wr, wl = rng.normal(size=2)
        assert wheel_speeds(*twist(wr, wl, b, r), b, r) == pytest.approx((wr, wl), abs=1e-12)


def test_sinc_values_and_series_branch_continuity():
    assert sinc(0.0) == 1.0
    for u in (1e-3, 0.1, 1.0, 3.0, -2.0):
        assert sinc(u) == pytest.approx(math.sin(u) / u, rel=1e-15)
    # across the switch to the series
    for u0 in (1e-4, -1e-4):
        lo, hi = sinc(u0 * (1 - 1e-9)), sinc(u0 * (1 + 1e-9))
        assert abs(lo - hi) < 1e-15
    for u in (1e-12, 3e-6, 5e-5, 9.9e-5):
        exact = 1.0 - u * u / 6.0 + u ** 4 / 120.0
        assert sinc(u) == pytest.approx(exact, abs=1e-16)
        assert sinc(-u) == sinc(u)


def test_unicycle_constant_twist_traces_circle_of_radius_v_over_omega():
    rng = np.random.default_rng(1)
    for v, w in ((0.2, 0.5), (0.0197, 0.0393), (0.05, -0.3), (-0.1, 0.7)):
        x0, y0, phi0 = rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-3, 3)
        rad = v / w
        cx, cy = x0 - rad * math.sin(phi0), y0 + rad * math.cos(phi0)
        for h in np.linspace(0.1, 20.0, 37):
            x, y, phi = unicycle_step(x0, y0, phi0, v, w, h)
            assert math.hypot(x - cx, y - cy) == pytest.approx(abs(rad), rel=1e-12)
            assert phi == pytest.approx(phi0 + w * h, abs=1e-13)
            # heading is tangent to the circle
            assert x == pytest.approx(cx + rad * math.sin(phi), abs=1e-12)
            assert y == pytest.approx(cy - rad * math.cos(phi), abs=1e-12)
        # a full turn comes back to the start
        x, y, phi = unicycle_step(x0, y0, phi0, v, w, 2 * math.pi / abs(w))
        assert (x, y) == pytest.approx((x0, y0), abs=1e-12)


@pytest.mark.parametrize("v,w", [(0.2, 0.5), (0.01973, 0.0393), (0.0, -0.0262), (0.1, 0.0), (0.03, 1e-9)])
def test_many_small_steps_equal_one_big_step(v, w):
    x0, y0, phi0 = 0.3, 0.09, 0.005
    T, n = 40.0, 1000
    x, y, phi = x0, y0, phi0
    for _ in range(n):
        x, y, phi = unicycle_step(x, y, phi, v, w, T / n)
    X, Y, PHI = unicycle_step(x0, y0, phi0, v, w, T)
    assert (x, y, phi) == pytest.approx((X, Y, PHI), abs=1e-12)


def test_zero_omega_is_straight_line():
    for phi0 in (0.0, 0.7, -2.5, math.pi):
        x, y, phi = unicycle_step(1.0, -2.0, phi0, 0.3, 0.0, 4.0)
        assert x == pytest.approx(1.0 + 1.2 * math.cos(phi0), abs=1e-15)
        assert y == pytest.approx(-2.0 + 1.2 * math.sin(phi0), abs=1e-15)
        assert phi == phi0


def test_unicycle_step_continuous_in_omega_near_zero():
    x0, y0, phi0, v, h = 0.1, 0.2, 0.4, 0.5, 2.0
    ref = unicycle_step(x0, y0, phi0, v, 0.0, h)
    # omega*h/2 crosses the series threshold 1e-4 at omega = 1e-4
    prev = None
    for w in (1e-14, 1e-9, 1e-6, 1e-4 * (1 - 1e-9), 1e-4 * (1 + 1e-9), 2e-4):
        p = unicycle_step(x0, y0, phi0, v, w, h)
        # exact arc: x0 + v/w (sin(phi0 + w h) - sin(phi0)), ...
        if w > 1e-6:
            ex = x0 + v / w * (math.sin(phi0 + w * h) - math.sin(phi0))
            ey = y0 - v / w * (math.cos(phi0 + w * h) - math.cos(phi0))
            assert p[:2] == pytest.approx((ex, ey), abs=1e-10)
        assert math.hypot(p[0] - ref[0], p[1] - ref[1]) <= v * h * h * w + 1e-15
        if prev is not None and w == 1e-4 * (1 + 1e-9):
            # no jump at the series switch: only the change due to d(omega) = 2e-13
            dw = w - prev_w
            assert math.hypot(p[0] - prev[0], p[1] - prev[1]) <= v * h * h * dw + 1e-14
        prev, prev_w = p, w


def test_unicycle_step_matches_rk4_integration():
    v, w = 0.07, -0.9
    state = np.array([0.2, -0.1, 1.0])

    def f(s):
        return np.array([v * math.cos(s[2]), v * math.sin(s[2]), w])
    h, n = 1e-3, 3000
    for _ in range(n):
        k1 = f(state)
        k2 = f(state + 0.5 * h * k1)
        k3 = f(state + 0.5 * h * k2)
        k4 = f(state + h * k3)
        state = state + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    assert unicycle_step(0.2, -0.1, 1.0, v, w, h * n) == pytest.approx(tuple(state), abs=1e-11)



def test_wheel_step_limit_scales_both_changes_alike_and_keeps_small_ones():
    """docs/model.md §6.6: at most max_step per wheel, the change's direction kept, small changes untouched."""
    from weldcosim.laws.platform import limit_wheel_step, smooth_twist
    assert limit_wheel_step(1.0, 0.5, 0.9, 0.45, 0.2) == (1.0, 0.5)
    r, l = limit_wheel_step(-3.25, 3.26, 0.0, 0.0, 0.2)
    assert max(abs(r), abs(l)) == pytest.approx(0.2) and r / l == pytest.approx(-3.25 / 3.26)
    assert limit_wheel_step(5.0, -5.0, 0.0, 0.0, 0.0) == (5.0, -5.0)       # 0: no limit
    v, w = smooth_twist(0.0, -0.775, 0.0, 0.0, 0.2, 0.105, 0.025)
    assert w < 0 and max(abs(x) for x in wheel_speeds(v, w, 0.105, 0.025)) == pytest.approx(0.2)
