"""The measured-seam fit (docs/model.md §7.3): every point within the tolerance on a class of curves,
the start heading from the data, corners found and kept sharp, the torch judged against the points."""
import math

import numpy as np
import pandas as pd
import pytest
from scipy.spatial import cKDTree

from weldcosim import scenario as sc
from weldcosim.laws.seam import Seam
from weldcosim.results import ReportContext, format_measured, measured_summary, torch_to_points
from weldcosim.scenario.fit import find_corners
from weldcosim.scenario.seams import DEFAULT_TOLERANCE, fit_measured_points
from weldcosim.verdict import QUALITY_DEFAULTS, Quality, measured_items

CURVES = {
    "wave": {"x0": 0.0, "y0": 0.0, "phi0": 0.3, "segments": [
        {"type": "clothoid", "length": 0.1, "kappa_start": 0, "kappa_end": 8},
        {"type": "clothoid", "length": 0.2, "kappa_start": 8, "kappa_end": -8},
        {"type": "clothoid", "length": 0.2, "kappa_start": -8, "kappa_end": 8},
        {"type": "clothoid", "length": 0.1, "kappa_start": 8, "kappa_end": 0}]},
    "arc": {"x0": 0.0, "y0": 0.0, "phi0": 0.5, "segments": [{"type": "arc", "radius": 0.1, "angle_deg": 200}]},
    "s_bend": {"x0": 0.0, "y0": 0.0, "phi0": -0.2, "segments": [{"type": "arc", "radius": 0.15, "angle_deg": 90},
                                                                {"type": "arc", "radius": 0.15, "angle_deg": -90}]},
}


def _csv(path, pts):
    path.write_text("x,y\n" + "".join(f"{x:.7f},{y:.7f}\n" for x, y in pts))
    return path


def _sample(spec, ds, noise, seed=1):
    """Points every ds along the true seam, each moved by up to ``noise`` in a random direction."""
    truth = Seam(spec)
    s = np.linspace(0.0, truth.length, int(round(truth.length / ds)) + 1)
    pts = np.array([truth.at(x)[:2] for x in s])
    rng = np.random.default_rng(seed)
    r, a = noise * np.sqrt(rng.uniform(0, 1, len(pts))), rng.uniform(0, 2 * np.pi, len(pts))
    return pts + np.column_stack([r * np.cos(a), r * np.sin(a)]), truth


def _nearest(seam, pts, n=100_000):
    """Distance from each point to the seam, by dense samples (independent of the fit's own figure)."""
    a = np.array([seam.at(x)[:2] for x in np.linspace(0.0, seam.length, n + 1)])
    return cKDTree(a).query(pts)[0]


@pytest.mark.parametrize("name", sorted(CURVES))
@pytest.mark.parametrize("ds", [0.001, 0.005])
@pytest.mark.parametrize("noise", [0.0, 5e-5])
def test_the_default_fit_stays_within_a_tenth_of_a_mm_of_every_point(tmp_path, name, ds, noise):
    pts, truth = _sample(CURVES[name], ds, noise)
    seam, fit = sc.measured_seam(_csv(tmp_path / "p.csv", pts))
    assert fit["tolerance_met"] and fit["corners"] == []
    assert fit["max_deviation_m"] <= DEFAULT_TOLERANCE
    assert _nearest(seam, pts).max() <= DEFAULT_TOLERANCE + 1e-6       # sampled every 6 um at most
    # the weld path itself: the true joint is followed within the points' scatter plus the fit
    joint = np.array([truth.at(x)[:2] for x in np.linspace(0.0, truth.length, 2001)])
    assert _nearest(seam, joint).max() <= (0.03e-3 if noise == 0.0 else 0.15e-3)
    if noise == 0.0:        # the start heading follows the data
        assert abs(math.degrees(math.remainder(seam.at(0.0)[2] - truth.at(0.0)[2], 2 * math.pi))) < 0.5
    # curvature continuous along the chain (a clothoid chain, no corner)
    k = [seam.at(x)[3] for x in np.linspace(0.0, seam.length, 801)]
    assert max(abs(a - b) for a, b in zip(k, k[1:])) < 2.0


def test_the_shipped_measured_seam_is_within_a_tenth_of_a_mm_of_its_points():
    s = sc.load(sc.SCENARIO_DIR / "measured.toml")
    pts = np.array(s.seam_fit["points_xy"])
    assert s.seam_fit["max_deviation_m"] <= 1e-4 and _nearest(s.seam, pts).max() <= 1e-4 + 1e-6
    # the start heading follows the first points: within a degree of the chord of the first two
    chord = math.atan2(*(pts[1] - pts[0])[::-1])
    assert abs(math.degrees(s.seam.at(0.0)[2] - chord)) < 1.0


def test_points_scattered_beyond_the_tolerance_are_smoothed_and_the_fit_says_so(tmp_path):
    truth = Seam(CURVES["wave"])
    s = np.linspace(0.0, truth.length, 601)
    pts = np.array([truth.at(x)[:2] for x in s]) + np.random.default_rng(3).normal(0.0, 5e-5, (601, 2))
    seam, fit = sc.measured_seam(_csv(tmp_path / "n.csv", pts))
    assert not fit["tolerance_met"] and "smoothed to the noise" in fit["note"]
    assert fit["noise_m"] == pytest.approx(5e-5, rel=0.25)
    joint = np.array([truth.at(x)[:2] for x in np.linspace(0.0, truth.length, 2001)])
    # closer to the joint than the points are to it (they scatter up to 0.18 mm)
    assert _nearest(seam, joint).max() < 0.12e-3
    assert any("NOT met" in line for line in format_measured({"seam_fit": fit}))


def _polyline(turns_deg, leg=0.06, ds=0.001, noise=0.0, seed=2):
    """Points every ds along straight legs joined at kinks of the given turns (+ = left)."""
    pts, heading, p = [np.zeros(2)], 0.0, np.zeros(2)
    vertices = []
    for i, turn in enumerate([0.0, *turns_deg]):
        heading += math.radians(turn)
        if i:
            vertices.append(p.copy())
        for _ in range(int(round(leg / ds))):
            p = p + ds * np.array([math.cos(heading), math.sin(heading)])
            pts.append(p.copy())
    pts = np.array(pts)
    rng = np.random.default_rng(seed)
    r, a = noise * np.sqrt(rng.uniform(0, 1, len(pts))), rng.uniform(0, 2 * np.pi, len(pts))
    return pts + np.column_stack([r * np.cos(a), r * np.sin(a)]), np.array(vertices)


@pytest.mark.parametrize("noise", [0.0, 5e-5])
def test_find_corners_finds_30_degree_kinks_and_no_corner_on_smooth_seams(noise):
    turns = [30.0, -30.0, 30.0, 90.0]
    pts, vertices = _polyline(turns, noise=noise)
    found = find_corners(pts)
    assert [round(math.degrees(c["angle"])) for c in found] == pytest.approx(turns, abs=1)
    assert np.hypot(*(np.array([c["vertex"] for c in found]) - vertices).T).max() < 0.1e-3
    for spec in CURVES.values():
        for ds in (0.001, 0.005):
            assert find_corners(_sample(spec, ds, noise)[0]) == []
    # a tight but smooth turn (R 20 mm over 90 deg, points every mm) is no corner either
    arc = Seam({"x0": 0, "y0": 0, "phi0": 0, "segments": [{"type": "line", "length": 0.05},
                                                          {"type": "arc", "radius": 0.02, "angle_deg": 90},
                                                          {"type": "line", "length": 0.05}]})
    assert find_corners([arc.at(x)[:2] for x in np.linspace(0, arc.length, 132)]) == []


def test_a_polyline_with_kinks_becomes_pieces_joined_by_sharp_corners():
    turns = [30.0, -30.0, 30.0]
    pts, vertices = _polyline(turns, noise=5e-5)
    spec, fit = fit_measured_points(pts)
    corners = [seg for seg in spec["segments"] if seg["type"] == "corner"]
    assert [math.degrees(c["angle"]) for c in corners] == pytest.approx(turns, abs=0.5)
    assert len(fit["pieces"]) == 4 and fit["max_deviation_m"] <= DEFAULT_TOLERANCE
    assert [c["line"] for c in fit["corners"]] == [62, 122, 182]        # header + the kink points
    # every piece between corners is a plain clothoid chain, straight here
    chains = [[]]
    for seg in spec["segments"]:
        chains[-1].append(seg) if seg["type"] != "corner" else chains.append([])
    assert all(abs(seg["kappa_start"]) < 0.5 for chain in chains for seg in chain)
    assert sum(seg["length"] for chain in chains for seg in chain) == pytest.approx(0.24, abs=1e-3)


def test_a_polyline_csv_with_kinks_loads_with_its_corners_kept_sharp(tmp_path):
    turns = [30.0, -30.0, 30.0]
    pts, vertices = _polyline(turns, noise=5e-5)
    seam, fit = sc.measured_seam(_csv(tmp_path / "poly.csv", pts))
    assert _nearest(seam, pts).max() <= DEFAULT_TOLERANCE + 1e-6
    for v, s_v in zip(vertices, (0.06, 0.12, 0.18)):
        assert np.hypot(*(np.array(seam.at(s_v)[:2]) - v)) < 0.1e-3
    assert [c["angle_deg"] for c in fit["corners"]] == pytest.approx(turns, abs=0.5)


def _sparse(turns_deg, legs, ds, noise, seed, arc_radius=None):
    """Points every ds of arc length along straight legs (the middle one an arc of ``arc_radius``
    when given) joined at kinks, Gaussian noise of ``noise`` per coordinate; the vertices fall
    between samples (as in a measured file)."""
    spec = {"x0": 0.3, "y0": 0.1, "phi0": 0.2, "segments": []}
    for k, leg in enumerate(legs):
        if k:
            spec["segments"].append({"type": "corner", "angle": math.radians(turns_deg[k - 1])})
        if arc_radius is not None and k == 1:
            spec["segments"].append({"type": "arc", "radius": arc_radius, "angle_deg": math.degrees(leg / arc_radius)})
        else:
            spec["segments"].append({"type": "line", "length": leg})
    truth = Seam(spec)
    s = np.arange(0.0, truth.length, ds)
    pts = np.array([truth.at(x)[:2] for x in s])
    ends = np.cumsum(legs)[:-1]
    vertices = np.array([truth.at(x)[:2] for x in ends])
    return pts + np.random.default_rng(seed).normal(0.0, noise, pts.shape), vertices


@pytest.mark.parametrize("ds", [0.005, 0.0066, 0.008])
@pytest.mark.parametrize("turns,seed", [((30.0, -45.0, 60.0), 4), ((-60.0, 40.0, -30.0), 5)])
def test_sparse_noisy_polylines_keep_their_corners_and_every_point_within_a_tenth_of_a_mm(ds, turns, seed):
    """Points 5-8 mm apart: a half window of 2 spacings holds 2 points a side (§7.3)."""
    pts, vertices = _sparse(turns, [0.09, 0.07, 0.08, 0.09], ds, 2.5e-5, seed)
    found = find_corners(pts)
    assert [math.degrees(c["angle"]) for c in found] == pytest.approx(turns, abs=1.5)
    assert np.hypot(*(np.array([c["vertex"] for c in found]) - vertices).T).max() < 0.1e-3
    spec, fit = fit_measured_points(pts)
    assert [c["angle_deg"] for c in fit["corners"]] == pytest.approx(turns, abs=1.5)
    assert fit["tolerance_met"] and fit["max_deviation_m"] <= DEFAULT_TOLERANCE
    assert _nearest(Seam(spec), pts).max() <= DEFAULT_TOLERANCE + 1e-6


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_a_sparse_measured_seam_with_an_arc_between_its_corners(tmp_path, seed):
    """The measured-style seam of a line, a corner, an arc of R 0.25 m, a corner, a line, 7 mm apart,
    Gaussian noise 0.05 mm, in mm: the arc's side is a parabola, so its vertex is not pulled off."""
    turns = (45.0, -40.0) if seed != 2 else (-48.0, 39.0)
    pts, vertices = _sparse(turns, [0.1, 0.09, 0.1], 0.007, 5e-5, seed, arc_radius=0.25)
    (tmp_path / "m.csv").write_text("x,y\n" + "".join(f"{1e3 * x:.4f},{1e3 * y:.4f}\n" for x, y in pts))
    (tmp_path / "m.toml").write_text('[seam]\ncsv = "m.csv"\nunit = "mm"\n[start.on_seam]\n')
    s = sc.load(tmp_path / "m.toml")
    assert [c["angle_deg"] for c in s.seam_fit["corners"]] == pytest.approx(turns, abs=1.5)
    assert np.hypot(*(np.array([(c["x_m"], c["y_m"]) for c in s.seam_fit["corners"]]) - vertices).T).max() < 0.2e-3
    assert s.seam_fit["tolerance_met"] and _nearest(s.seam, pts).max() <= DEFAULT_TOLERANCE + 1e-6


def test_old_and_new_keys_of_a_measured_seam(tmp_path):
    pts, _ = _sample(CURVES["wave"], 0.005, 0.0)
    _csv(tmp_path / "p.csv", pts)
    base = '[seam]\ncsv = "p.csv"\n{extra}\n[start.on_seam]\n'
    (tmp_path / "a.toml").write_text(base.format(extra="smoothing = 1e-8\nspacing = 0.005"))
    assert sc.load(tmp_path / "a.toml").seam_fit["max_deviation_m"] <= DEFAULT_TOLERANCE
    (tmp_path / "b.toml").write_text(base.format(extra="tolerance = 0.003"))
    with pytest.raises(sc.ScenarioError, match=r"seam.tolerance: expected a distance in \(0, 0.002\] m"):
        sc.load(tmp_path / "b.toml")
    (tmp_path / "c.toml").write_text(base.format(extra='corners = "yes"'))
    with pytest.raises(sc.ScenarioError, match=r"seam.corners: expected true .* or false, found 'yes'"):
        sc.load(tmp_path / "c.toml")


def _run(points, offset=0.0, t_end=20.0):
    """A run whose torch follows the points' polyline shifted sideways by ``offset``."""
    pts = np.asarray(points)
    seg = np.diff(pts, axis=0)
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*seg.T))])
    t = np.linspace(0.0, t_end, 4001)
    sq = t / t_end * s[-1]
    x, y = np.interp(sq, s, pts[:, 0]), np.interp(sq, s, pts[:, 1])
    i = np.clip(np.searchsorted(s, sq) - 1, 0, len(seg) - 1)
    n = np.column_stack([-seg[i, 1], seg[i, 0]]) / np.hypot(*seg[i].T)[:, None]
    return pd.DataFrame({"time": t, "plant.x_E": x + offset * n[:, 0], "plant.y_E": y + offset * n[:, 1]})


def test_the_torch_is_measured_against_the_points_after_the_start_allowance():
    pts = [(0.001 * i, 0.0) for i in range(201)]
    on = torch_to_points(_run(pts), pts, after=5.0)
    assert on["max_m"] < 1e-9 and on["points"] == pytest.approx(150, abs=2)
    off = torch_to_points(_run(pts, offset=0.3e-3), pts, after=5.0)
    assert off["max_m"] == pytest.approx(0.3e-3, rel=1e-6)
    q = Quality(**{**QUALITY_DEFAULTS, "settle_s": 5.0, "theta_1_limits_deg": (-170, 170),
                   "theta_2_band_deg": (30, 150), "theta_3_limits_deg": (-170, 170)})
    ctx = ReportContext(quality=q, points=pts)
    assert measured_items(_run(pts, offset=0.3e-3), q, ctx)[0]["ok"]          # within 0.5 mm
    bad = measured_items(_run(pts, offset=0.8e-3), q, ctx)[0]
    assert not bad["ok"] and bad["worst"] == pytest.approx(0.8e-3, rel=1e-6) and bad["name"] == "torch_to_measured_m"
    s = measured_summary(_run(pts, offset=0.8e-3), ctx)
    assert s["torch_to_measured_max_m"] == pytest.approx(0.8e-3, rel=1e-6)
    assert "torch to points  max 0.800 mm" in "\n".join(format_measured(s))
    assert measured_items(_run(pts), q, ReportContext(quality=q)) == []         # no points, no item


def test_a_seam_of_pieces_carries_its_measured_points_where_they_are_welded(tmp_path):
    pts, _ = _sample(CURVES["arc"], 0.002, 0.0)
    _csv(tmp_path / "p.csv", pts)
    (tmp_path / "s.toml").write_text(
        '[seam]\npieces = [\n  { x0 = 1.0, y0 = 2.0, phi0_deg = 30.0, segments = [{ type = "line", length = 0.05 }] },\n'
        '  { csv = "p.csv" },\n]\n[start.on_seam]\n')
    s = sc.load(tmp_path / "s.toml")
    moved = np.array(s.seam_fit["points_xy"])
    assert len(moved) == len(pts) and "points_xy" not in s.seam_fit["pieces"][0]
    assert _nearest(s.seam, moved).max() <= DEFAULT_TOLERANCE + 1e-6
    assert ReportContext.from_scenario(s).points is s.seam_fit["points_xy"]
