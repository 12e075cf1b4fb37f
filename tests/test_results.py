"""Wheel clearance to the seam and its crossings (weldcosim.results)."""
import math

import numpy as np
import pytest

from weldcosim import results
from weldcosim.laws.seam import Seam

SHORT = Seam({"x0": 0.0, "y0": 0.0, "phi0": 0.0, "segments": [{"type": "line", "length": 0.1}]})


def test_a_point_beyond_the_seam_end_is_measured_to_the_end_point():
    # 94 mm beyond the end and 51 mm to the left of the extended line: not across the seam
    p = np.array([[0.1 + 0.0794, 0.051], [-0.03, -0.04], [0.05, -0.02], [0.05, 0.03]])
    d, s = results.seam_distance(p, SHORT)
    assert d[0] == pytest.approx(math.hypot(0.0794, 0.051), abs=1e-9) and s[0] == pytest.approx(0.1)
    assert d[1] == pytest.approx(0.05, abs=1e-9) and s[1] == pytest.approx(0.0)
    assert d[2] == pytest.approx(0.02, abs=1e-9) and s[2] == pytest.approx(0.05, abs=1e-9)   # right: +
    assert d[3] == pytest.approx(-0.03, abs=1e-9)                                            # left: across


def test_distance_to_an_arc_is_measured_to_the_curve():
    arc = Seam({"x0": 0.0, "y0": 0.0, "phi0": 0.0, "segments": [{"type": "arc", "radius": 0.2, "angle_deg": 180}]})
    # the centre is at (0, 0.2); points at radius 0.3 (right of a left turn) and 0.1 (left)
    ang = np.linspace(0.05 * math.pi, 0.95 * math.pi, 9)
    out = np.column_stack([0.3 * np.sin(ang), 0.2 - 0.3 * np.cos(ang)])
    inner = np.column_stack([0.1 * np.sin(ang), 0.2 - 0.1 * np.cos(ang)])
    assert results.seam_clearance(out, arc) == pytest.approx(np.full(9, 0.1), abs=1e-6)
    assert results.seam_clearance(inner, arc) == pytest.approx(np.full(9, -0.1), abs=1e-6)


def test_crossings_have_times_depth_and_side_of_the_torch():
    t = np.arange(0.0, 10.0, 1.0)
    c = np.array([0.1, -0.01, -0.03, 0.02, 0.1, 0.1, -0.005, -0.002, 0.1, 0.1])
    s_near = np.array([0, 0.5, 0.5, 0, 0, 0, 0.01, 0.01, 0, 0])
    s_R = np.full(10, 0.2)
    x = results.crossings(t, c, s_near, s_R)
    assert x == [{"start_s": 1.0, "end_s": 2.0, "duration_s": 1.0, "depth_m": 0.03, "where": "ahead"},
                 {"start_s": 6.0, "end_s": 7.0, "duration_s": 1.0, "depth_m": 0.005, "where": "behind"}]
    assert results.crossings(t, np.abs(c), s_near) == []


def test_a_platform_on_the_left_counts_the_left_as_clear_and_the_ends_as_clear():
    p = np.array([[0.05, 0.03], [0.05, -0.02], [-0.03, -0.04]])
    d, _ = results.seam_distance(p, SHORT, side="left")
    assert d == pytest.approx([0.03, -0.02, 0.05], abs=1e-9)


def test_summary_counts_both_wheels_on_the_platform_side():
    import pandas as pd
    # the platform 0.2 m right of a straight seam along x, heading along it: both wheels clear
    t = np.linspace(0.0, 1.0, 11)
    df = pd.DataFrame({"time": t, "plant.x_P": 0.05 + 0.0 * t, "plant.y_P": -0.2 + 0.0 * t, "plant.phi_P": 0.0 * t})
    s = results.summarize(df, results.ReportContext(seam=SHORT, b=0.105))
    assert s["wheel_clearance_to_seam"]["right"]["min_m"] == pytest.approx(0.305)
    assert s["wheel_clearance_to_seam"]["left"]["min_m"] == pytest.approx(0.095)
    assert not s["wheel_crossed_seam"]
    df["plant.y_P"] = 0.2
    assert results.summarize(df, results.ReportContext(seam=SHORT, b=0.105, side="left"))[
        "wheel_clearance_to_seam"]["right"]["min_m"] == pytest.approx(0.095)


def test_the_summary_and_the_verdict_are_the_same_whatever_the_chunk_size(monkeypatch):
    """The per-row measures work in chunks of CHUNK_ROWS (memory flat in run length): results unchanged."""
    import pandas as pd
    from weldcosim.laws.seam import PAPER_SEAM
    from weldcosim.verdict import QUALITY_DEFAULTS, Quality, judge
    seam = Seam(PAPER_SEAM)
    n = 40_001
    t = np.linspace(0.0, 140.0, n)
    s = np.linspace(0.0, seam.length, n)
    pose = np.array([seam.at(v) for v in s])
    wobble = 0.12 * np.sin(t / 3.0)                 # the platform swings across the seam and back
    df = pd.DataFrame({"time": t, "plant.x_P": pose[:, 0] - wobble * np.sin(pose[:, 2]),
                       "plant.y_P": pose[:, 1] + wobble * np.cos(pose[:, 2]), "plant.phi_P": pose[:, 2],
                       "sensor.x_R": pose[:, 0], "sensor.y_R": pose[:, 1], "sensor.s_R": s,
                       "plant.x_E": pose[:, 0] + 1e-4 * np.cos(t), "plant.y_E": pose[:, 1],
                       "platform_controller.omega_rW": np.sin(t), "platform_controller.omega_lW": np.cos(t)})
    quality = Quality(**{k: tuple(v) if isinstance(v, list) else v for k, v in QUALITY_DEFAULTS.items()})
    ctx = results.ReportContext(seam=seam, b=0.105, quality=quality, omega_W_max=10.0, stop_s=140.0)
    pts = df[["plant.x_P", "plant.y_P"]].to_numpy()
    monkeypatch.setattr(results, "CHUNK_ROWS", 10**9)          # one chunk: as before chunking
    whole = (results.seam_distance(pts, seam), results.summarize(df, ctx), judge(df, quality, ctx))
    monkeypatch.setattr(results, "CHUNK_ROWS", 997)
    chunked = (results.seam_distance(pts, seam), results.summarize(df, ctx), judge(df, quality, ctx))
    for a, b in zip(whole[0], chunked[0]):
        assert a.tobytes() == b.tobytes()                       # bit for bit
    assert whole[1] == chunked[1] and whole[2] == chunked[2]
    assert whole[1]["wheel_crossed_seam"] and len(whole[1]["seam_crossings"]) > 2     # the case has something to find
