"""Tests of weldcosim.laws.seam (seam geometry, docs/model.md §7.1)."""
import copy
import json
import math

import numpy as np
import pytest

from weldcosim.laws.seam import PAPER_SEAM, Seam, SeamError

CLOTHOID_SEAM = {
    "x0": -0.1, "y0": 0.2, "phi0_deg": 30.0,
    "segments": [
        {"type": "line", "length": 0.1},
        {"type": "clothoid", "length": 0.2, "kappa_start": 0.0, "kappa_end": 8.0},
        {"type": "arc", "length": 0.15, "radius": 0.125, "turn": "left"},
        {"type": "clothoid", "length": 0.3, "kappa_start": 8.0, "kappa_end": -6.0},
        {"type": "arc", "radius": 0.2, "angle_deg": -60},
        {"type": "clothoid", "length": 0.05, "kappa_start": -2.0, "kappa_end": -2.0},
    ],
}


def _interior_points(seam, n_per_seg=40, margin=1e-4):
    pts = []
    for a, b in zip(seam.junctions[:-1], seam.junctions[1:]):
        pts.extend(np.linspace(a + margin, b - margin, n_per_seg))
    return [float(s) for s in pts]


# ---------------------------------------------------------------- the paper seam

def test_paper_seam_length_and_junctions():
    seam = Seam(PAPER_SEAM)
    assert seam.length == pytest.approx(1.05, abs=1e-12)
    assert seam.junctions == pytest.approx([0.0, 0.15, 0.45, 0.90, 1.05], abs=1e-12)
    expected = [(0.280, 0.400), (0.430, 0.400), (0.6210, 0.5910), (0.9075, 0.8775), (1.0575, 0.8775)]
    headings = [0.0, 0.0, math.pi / 2, 0.0, 0.0]
    for s, (x, y), phi in zip(seam.junctions, expected, headings):
        px, py, pphi, _ = seam.at(s)
        assert px == pytest.approx(x, abs=1e-4)
        assert py == pytest.approx(y, abs=1e-4)
        assert pphi == pytest.approx(phi, abs=1e-12)
    assert seam.end[:2] == pytest.approx(expected[-1], abs=1e-4)


def test_paper_seam_curvatures():
    seam = Seam(PAPER_SEAM)
    assert seam.at(0.07)[3] == 0.0
    assert seam.at(0.30)[3] == pytest.approx(1 / 0.19099, rel=1e-4)
    assert seam.at(0.70)[3] == pytest.approx(-1 / 0.28648, rel=1e-4)
    assert seam.at(1.00)[3] == 0.0
    # left arc: points stay on the circle about (0.43, 0.4 + r)
    r = 0.300 / (math.pi / 2)
    for s in np.linspace(0.15, 0.45, 31):
        x, y, _, _ = seam.at(float(s))
        assert math.hypot(x - 0.43, y - (0.4 + r)) == pytest.approx(r, abs=1e-12)


def test_extension_beyond_ends_along_end_tangents():
    seam = Seam(PAPER_SEAM)
    x, y, phi, k = seam.at(-0.1)
    assert (x, y, phi, k) == pytest.approx((0.18, 0.4, 0.0, 0.0), abs=1e-12)
    ex, ey, ephi = seam.end
    x, y, phi, k = seam.at(seam.length + 0.2)
    assert (x, y, phi, k) == pytest.approx((ex + 0.2, ey, ephi, 0.0), abs=1e-12)


# ---------------------------------------------------------------- smoothness

@pytest.mark.parametrize("spec", [PAPER_SEAM, CLOTHOID_SEAM], ids=["paper", "clothoid"])
def test_position_and_heading_continuous_across_junctions(spec):
    seam = Seam(spec)
    for s in seam.junctions[1:-1]:
        a, b = seam.at(s - 1e-9), seam.at(s + 1e-9)
        assert math.hypot(a[0] - b[0], a[1] - b[1]) < 3e-9
        assert abs(a[2] - b[2]) < 1e-7


@pytest.mark.parametrize("spec", [PAPER_SEAM, CLOTHOID_SEAM], ids=["paper", "clothoid"])
def test_no_jumps_anywhere_on_a_fine_grid(spec):
    # catches discontinuities between internal pieces of a clothoid too
    seam = Seam(spec)
    h = 1e-4
    s = np.arange(0.0, seam.length, h)
    pts = np.array([seam.at(float(v)) for v in s])
    step = np.hypot(np.diff(pts[:, 0]), np.diff(pts[:, 1]))
    ds = np.diff(s)
    kmax = np.max(np.abs(pts[:, 3]))
    assert np.all(step <= ds * (1 + 1e-9))                       # chord <= arc
    assert np.all(step >= ds * (1 - kmax ** 2 * h ** 2 / 20))    # chord ~ arc
    assert np.max(np.abs(np.diff(pts[:, 2]))) <= kmax * h * (1 + 1e-6)


@pytest.mark.parametrize("spec", [PAPER_SEAM, CLOTHOID_SEAM], ids=["paper", "clothoid"])
def test_heading_derivative_equals_curvature_inside_segments(spec):
    seam = Seam(spec)
    h = 1e-6
    for s in _interior_points(seam):
        dphi = (seam.at(s + h)[2] - seam.at(s - h)[2]) / (2 * h)
        assert dphi == pytest.approx(seam.at(s)[3], abs=1e-6)


@pytest.mark.parametrize("spec", [PAPER_SEAM, CLOTHOID_SEAM], ids=["paper", "clothoid"])
def test_unit_speed_and_tangent_heading(spec):
    seam = Seam(spec)
    h = 1e-6
    grid = [float(s) for s in np.linspace(0.0, seam.length, 801)] + list(seam.junctions)
    for s in grid:
        p, m = seam.at(s + h), seam.at(s - h)
        dx, dy = (p[0] - m[0]) / (2 * h), (p[1] - m[1]) / (2 * h)
        assert math.hypot(dx, dy) == pytest.approx(1.0, abs=1e-7)
        phi = seam.at(s)[2]
        assert dx * -math.sin(phi) + dy * math.cos(phi) == pytest.approx(0.0, abs=1e-5)


def test_clothoid_heading_and_position_against_independent_quadrature():
    spec = {"x0": 0.0, "y0": 0.0, "phi0": 0.3,
            "segments": [{"type": "clothoid", "length": 0.5, "kappa_start": -3.0, "kappa_end": 12.0}]}
    seam = Seam(spec)
    L, k0, k1 = 0.5, -3.0, 12.0
    sig = (k1 - k0) / L
    u = np.linspace(0.0, L, 20001)
    phi = 0.3 + k0 * u + 0.5 * sig * u ** 2
    # cumulative Simpson-like (trapezoid with Richardson) integration
    def cumtrapz(f):
        return np.concatenate([[0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(u))])
    X, Y = cumtrapz(np.cos(phi)), cumtrapz(np.sin(phi))
    for i in range(0, 20001, 1000):
        x, y, p, k = seam.at(float(u[i])) if i < 20000 else (*seam.end, k1)
        assert p == pytest.approx(phi[i], abs=1e-12)
        assert k == pytest.approx(k0 + sig * u[i], abs=1e-9)
        assert x == pytest.approx(X[i], abs=1e-8)
        assert y == pytest.approx(Y[i], abs=1e-8)


def test_constant_curvature_clothoid_equals_arc():
    arc = Seam({"x0": 0.0, "y0": 0.0, "phi0": 0.0,
                "segments": [{"type": "arc", "length": 0.4, "radius": 0.25, "turn": "right"}]})
    clo = Seam({"x0": 0.0, "y0": 0.0, "phi0": 0.0,
                "segments": [{"type": "clothoid", "length": 0.4, "kappa_start": -4.0, "kappa_end": -4.0}]})
    for s in np.linspace(0, 0.4, 21):
        assert clo.at(float(s)) == pytest.approx(arc.at(float(s)), abs=1e-12)


def test_arc_by_angle_deg_equals_arc_by_length_and_turn():
    base = {"x0": 0.1, "y0": -0.2, "phi0": 0.4}
    by_angle = Seam({**base, "segments": [{"type": "line", "length": 0.1},
                                          {"type": "arc", "radius": 0.2, "angle_deg": -90}]})
    by_len = Seam({**base, "segments": [{"type": "line", "length": 0.1},
                                        {"type": "arc", "length": 0.2 * math.pi / 2, "radius": 0.2,
                                         "turn": "right"}]})
    by_rad = Seam({**base, "segments": [{"type": "line", "length": 0.1},
                                        {"type": "arc", "radius": 0.2, "angle": -math.pi / 2}]})
    assert by_angle.length == pytest.approx(0.1 + 0.1 * math.pi, abs=1e-14)
    for s in np.linspace(0.0, by_angle.length, 51):
        a = by_angle.at(float(s))
        assert a == pytest.approx(by_len.at(float(s)), abs=1e-12)
        assert a == pytest.approx(by_rad.at(float(s)), abs=1e-12)
    assert by_angle.end[2] == pytest.approx(0.4 - math.pi / 2, abs=1e-12)
    left = Seam({**base, "segments": [{"type": "arc", "radius": 0.2, "angle_deg": 45}]})
    assert left.at(0.01)[3] == pytest.approx(5.0)


def test_phi0_deg_equals_phi0():
    a = Seam({"x0": 0, "y0": 0, "phi0_deg": 90, "segments": [{"type": "line", "length": 1}]})
    b = Seam({"x0": 0, "y0": 0, "phi0": math.pi / 2, "segments": [{"type": "line", "length": 1}]})
    assert a.at(0.5) == pytest.approx(b.at(0.5), abs=1e-15)
    assert a.at(0.5)[:2] == pytest.approx((0.0, 0.5), abs=1e-15)


# ---------------------------------------------------------------- JSON

@pytest.mark.parametrize("spec", [PAPER_SEAM, CLOTHOID_SEAM], ids=["paper", "clothoid"])
def test_json_round_trip(spec):
    seam = Seam(spec)
    text = seam.to_json()
    assert json.loads(text) == spec
    back = Seam.from_json(text)
    assert back.length == seam.length
    assert back.junctions == seam.junctions
    for s in np.linspace(-0.1, seam.length + 0.1, 57):
        assert back.at(float(s)) == seam.at(float(s))
    assert Seam(seam).at(0.3) == seam.at(0.3)


# ---------------------------------------------------------------- malformed descriptions

def _with_segment(seg, index=1):
    spec = copy.deepcopy(PAPER_SEAM)
    spec["segments"][index] = seg
    return spec


@pytest.mark.parametrize("spec,words", [
    (_with_segment({"type": "line", "length": -0.1}, 0), ["segments[0]", "length"]),
    (_with_segment({"type": "line", "length": 0.0}, 0), ["segments[0]", "length"]),
    (_with_segment({"type": "arc", "length": 0.3, "radius": 0.0, "turn": "left"}), ["segments[1]", "radius"]),
    (_with_segment({"type": "arc", "length": 0.3, "radius": -1.0, "turn": "left"}), ["segments[1]", "radius"]),
    (_with_segment({"type": "spline", "length": 0.3}), ["segments[1]", "type", "spline"]),
    (_with_segment({"length": 0.3}), ["segments[1]", "type"]),
    (_with_segment({"type": "line", "length": 0.3, "radius": 1.0}), ["segments[1]", "radius"]),
    (_with_segment({"type": "line"}), ["segments[1]", "length"]),
    (_with_segment({"type": "arc", "radius": 0.2, "turn": "left"}), ["segments[1]", "length"]),
    (_with_segment({"type": "clothoid", "length": 0.2, "kappa_start": 1.0}), ["segments[1]", "kappa_end"]),
    (_with_segment({"type": "arc", "length": 0.3, "radius": 0.2, "turn": "up"}), ["segments[1]", "turn"]),
    (_with_segment({"type": "arc", "length": 0.3, "radius": 0.2}), ["segments[1]", "turn"]),
    (_with_segment({"type": "line", "length": "0.3"}), ["segments[1]", "length"]),
    (_with_segment({"type": "line", "length": True}), ["segments[1]", "length"]),
    (_with_segment({"type": "line", "length": float("nan")}), ["segments[1]", "length"]),
    (_with_segment({"type": "line", "length": float("inf")}), ["segments[1]", "length"]),
    (_with_segment({"type": "arc", "radius": 0.2, "angle_deg": 0}), ["segments[1]", "angle"]),
    (_with_segment({"type": "arc", "radius": 0.2, "angle_deg": 90, "length": 0.3}), ["segments[1]", "angle"]),
    (_with_segment({"type": "arc", "radius": 0.2, "angle_deg": 90, "angle": 1.0}), ["segments[1]", "angle"]),
    (_with_segment("line"), ["segments[1]"]),
    ({**PAPER_SEAM, "segments": []}, ["segments"]),
    ({**PAPER_SEAM, "segments": None}, ["segments"]),
    ({k: v for k, v in PAPER_SEAM.items() if k != "segments"}, ["segments"]),
    ({k: v for k, v in PAPER_SEAM.items() if k != "x0"}, ["x0"]),
    ({**PAPER_SEAM, "y0": "zero"}, ["y0"]),
    ({**PAPER_SEAM, "z0": 1.0}, ["z0"]),
    ({**PAPER_SEAM, "phi0_deg": 1.0}, ["phi0"]),
    ([1, 2, 3], ["seam"]),
], ids=lambda v: None)
def test_bad_inputs_raise_seam_error_naming_the_key(spec, words):
    with pytest.raises(SeamError) as info:
        Seam(spec)
    assert isinstance(info.value, ValueError)
    for w in words:
        assert w in str(info.value)


@pytest.mark.parametrize("text", ["{not json", "", "{'x0': 1}", None])
def test_from_json_invalid_json(text):
    with pytest.raises(SeamError, match="JSON"):
        Seam.from_json(text)


def test_from_json_valid_json_bad_content():
    with pytest.raises(SeamError, match="radius"):
        Seam.from_json(json.dumps(_with_segment({"type": "arc", "length": 0.3, "radius": 0, "turn": "left"})))


# ---------------------------------------------------------------- arcs by any two of radius, angle, length

def _arc_of(**kw):
    return Seam({"x0": 0.0, "y0": 0.0, "phi0": 0.0, "segments": [{"type": "arc", **kw}]})


@pytest.mark.parametrize("kw", [
    dict(radius=0.2, angle_deg=-60),
    dict(radius=0.2, angle_deg=60, turn="right"),
    dict(length=0.2 * math.pi / 3, angle_deg=-60),
    dict(length=0.2 * math.pi / 3, angle=math.pi / 3, turn="right"),
    dict(radius=0.2, length=0.2 * math.pi / 3, turn="right"),
    dict(curvature=-5.0, length=0.2 * math.pi / 3),
    dict(curvature=-5.0, angle_deg=-60),
    dict(curvature=5.0, angle_deg=60, turn="right"),
])
def test_an_arc_by_any_two_of_radius_angle_length_or_by_curvature(kw):
    seam = _arc_of(**kw)
    assert seam.length == pytest.approx(0.2 * math.pi / 3, rel=1e-12)
    x, y, phi, kappa = seam.at(seam.length)
    assert kappa == pytest.approx(-5.0) and phi == pytest.approx(-math.pi / 3)
    assert (x, y) == pytest.approx((0.2 * math.sin(math.pi / 3), -0.2 * (1 - math.cos(math.pi / 3))), abs=1e-12)


@pytest.mark.parametrize("kw,msg", [
    (dict(radius=0.2, angle_deg=60, length=0.2), r"two of 'radius'"),
    (dict(radius=0.2), r"two of 'radius'"),
    (dict(radius=0.2, length=0.1), r"needs 'turn'"),
    (dict(radius=0.2, angle_deg=-60, turn="left"), r"angle: with 'turn', give the angle unsigned"),
    (dict(curvature=5.0, radius=0.2), r"by 'curvature' takes one of"),
    (dict(curvature=5.0, angle_deg=-60), r"turn different ways"),
    (dict(curvature=0.0, length=0.1), r"non-zero curvature"),
    (dict(length=0.1, angle_deg=0), r"non-zero angle"),
])
def test_an_arc_given_wrongly_is_refused_naming_the_keys(kw, msg):
    with pytest.raises(SeamError, match=r"seam.segments\[0\].*" + msg):
        _arc_of(**kw)


def test_feed_forward_at_a_junction_is_the_curvature_ahead_despite_rounding_in_t():
    """omega_R is held over the coming step, so at a junction it is the next segment's, also when t is a
    rounding error short of it (docs/model.md §8.8); a micrometre before, it is still the old one."""
    seam = Seam(PAPER_SEAM)
    v = 0.0075
    t_j = 0.15 / v                                   # line -> left arc
    for t in (t_j, t_j - 1e-12, np.nextafter(t_j, 0.0)):
        assert seam.reference(0.0, v, float(t))[5] == pytest.approx(v / 0.19098593171027440, rel=1e-12)
    assert seam.reference(0.0, v, t_j - 1e-6 / v)[5] == 0.0
