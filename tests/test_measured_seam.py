"""Measured seams: points that reverse, revisit or kink are refused; the fit is reported at each
point's own arc length; the points are drawn on path.png."""
import math

import numpy as np
import pytest

from weldcosim import scenario as sc
from weldcosim.laws.seam import Seam
from weldcosim.scenario.seams import DEFAULT_TOLERANCE, MAX_FIT_DEVIATION, fit_measured_points


def _csv(path, pts):
    path.write_text("x,y\n" + "".join(f"{x:.6f},{y:.6f}\n" for x, y in pts))
    return path


def test_points_that_double_back_are_refused(tmp_path):
    out = [(0.005 * i, 0.0) for i in range(41)]
    back = [(0.2 - 0.005 * i, 0.0005) for i in range(1, 21)]
    with pytest.raises(sc.ScenarioError, match=r"line 42: the points turn by 17\d deg .*double back"):
        sc.measured_seam(_csv(tmp_path / "back.csv", out + back))


def test_a_kink_is_a_corner_and_without_corner_detection_is_refused(tmp_path):
    line = [(0.005 * i, 0.0) for i in range(41)]
    path = _csv(tmp_path / "kink.csv", line + [(0.2, 0.005 * i) for i in range(1, 21)])
    with pytest.raises(sc.ScenarioError, match=r"turn by 90 deg .*corners = false"):
        sc.measured_seam(path, corners=False)
    spec, fit = fit_measured_points(np.array(line + [(0.2, 0.005 * i) for i in range(1, 21)]))
    kinds = [seg["type"] for seg in spec["segments"]]
    assert kinds.count("corner") == 1 and spec["segments"][kinds.index("corner")]["angle"] == pytest.approx(
        math.pi / 2, abs=1e-3)
    assert fit["corners"][0]["line"] == 42 and fit["max_deviation_m"] < 1e-5
    a = math.radians(10)        # a 10 deg bend is no corner: smoothed, within the tolerance
    seam, fit = sc.measured_seam(_csv(tmp_path / "bend.csv", line + [(0.2 + 0.005 * i * math.cos(a),
                                                                       0.005 * i * math.sin(a)) for i in range(1, 21)]))
    assert fit["corners"] == [] and fit["max_deviation_m"] <= DEFAULT_TOLERANCE


def _hairpin():
    pts = [(0.005 * i, 0.0) for i in range(41)]
    pts += [(0.2 + 0.01 * math.sin(a), 0.01 - 0.01 * math.cos(a)) for a in np.linspace(0, math.pi, 12)[1:]]
    return pts + [(0.2 - 0.005 * i, 0.02) for i in range(1, 30)]


def test_points_that_revisit_cannot_hide_near_another_part_of_the_curve(tmp_path):
    path = _csv(tmp_path / "hairpin.csv", _hairpin())
    # followed closely, the hairpin is a legitimate seam (no corner: its turn is spread over 31 mm)
    seam, fit = sc.measured_seam(path)
    assert fit["max_deviation_m"] <= DEFAULT_TOLERANCE and fit["end_gap_m"] < 1e-5 and fit["corners"] == []
    assert seam.length == pytest.approx(0.2 + math.pi * 0.01 + 0.145, rel=0.05)
    # a smoothing that would cut it short is held to the tolerance
    assert sc.measured_seam(path, smoothing=1e-5)[1]["max_deviation_m"] <= DEFAULT_TOLERANCE
    # points that loop back onto the first line and run along it again: refused
    loop = Seam({"x0": 0.0, "y0": 0.0, "phi0": 0.0, "segments": [
        {"type": "line", "length": 0.2}, {"type": "arc", "radius": 0.01, "angle_deg": 180},
        {"type": "arc", "radius": 0.01, "angle_deg": 90}, {"type": "arc", "radius": 0.01, "angle_deg": -90},
        {"type": "line", "length": 0.15}]})
    pts = [loop.at(s)[:2] for s in np.linspace(0.0, loop.length, int(loop.length / 0.002) + 1)]
    with pytest.raises(sc.ScenarioError, match="revisit or reverse"):
        sc.measured_seam(_csv(tmp_path / "loop.csv", pts))


def test_the_fit_is_measured_at_each_points_own_arc_length(tmp_path):
    s = sc.load(sc.SCENARIO_DIR / "measured.toml")
    fit = s.seam_fit
    pts = np.array(fit["points_xy"])
    samples = np.array([s.seam.at(x)[:2] for x in np.linspace(0, s.seam.length, 20001)])
    nearest = np.min(np.hypot(*(pts[:, None, :] - samples[None, :, :]).transpose(2, 0, 1)), axis=1)
    # at its own arc length a point is never closer than to the nearest part of the curve
    assert fit["max_deviation_m"] >= nearest.max() - 1e-7
    assert fit["end_gap_m"] < MAX_FIT_DEVIATION and fit["points"] == len(pts) == 41


def test_path_png_draws_the_measured_points(tmp_path, monkeypatch):
    import matplotlib.axes
    from weldcosim import plots
    s = sc.load(sc.SCENARIO_DIR / "measured.toml")
    import pandas as pd
    df = pd.DataFrame({"time": [0.0, 1.0], "sensor.x_R": [0.1, 0.11], "sensor.y_R": [0.2, 0.21],
                       "plant.x_E": [0.1, 0.11], "plant.y_E": [0.2, 0.21]})
    labels = []
    real = matplotlib.axes.Axes.plot

    def spy(self, *a, **k):
        labels.append(k.get("label"))
        return real(self, *a, **k)
    monkeypatch.setattr(matplotlib.axes.Axes, "plot", spy)
    from weldcosim.results import ReportContext
    out = plots.path_figure(df, tmp_path / "path.png", "c", "t", ReportContext.from_scenario(s), None)
    assert out.stat().st_size > 5000 and "measured seam points" in labels
