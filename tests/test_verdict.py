"""The weld verdict: tolerances from [quality], each measured with its worst value and time."""
import math

import numpy as np
import pandas as pd
import pytest

from weldcosim import scenario as sc
from weldcosim.laws.seam import Seam
from weldcosim.verdict import QUALITY_DEFAULTS, format_verdict, judge, read_quality
from weldcosim.scenario.errors import Reader


def _quality(**table):
    return read_quality(Reader(sc.SCENARIO_DIR / "x.toml", table, "quality"))


def _run(n=201, **cols):
    t = np.linspace(0.0, 20.0, n)
    base = {"time": t, "sensor.x_R": 0.01 * t, "sensor.y_R": 0 * t, "plant.x_E": 0.01 * t, "plant.y_E": 0 * t,
            "sensor.e_2": 0 * t, "sensor.e_3": 0 * t, "plant.theta_1": 0 * t + 1.0,
            "plant.theta_2": 0 * t + math.radians(100), "plant.theta_3": 0 * t - 1.0}
    base.update({k: v(t) if callable(v) else v for k, v in cols.items()})
    return pd.DataFrame(base)


def test_defaults_are_written_once_and_a_clean_run_passes():
    q = _quality()
    assert q.tracking_error_max_m == QUALITY_DEFAULTS["tracking_error_max_m"] == 0.0005
    assert q.theta_2_band_deg == (30.0, 150.0)
    v = judge(_run(), q)
    assert v["passed"] and v["as_expected"] and not v["failed"]
    assert {i["name"] for i in v["items"]} >= {"tracking_error_m", "lateral_error_m", "torch_angle_error_deg",
                                               "theta_1_deg", "theta_2_deg", "theta_3_deg", "elbow_branch"}
    assert format_verdict(v) == "verdict          PASS"


def test_each_tolerance_fails_with_its_worst_value_and_time():
    bump = lambda t: np.where(np.abs(t - 15.0) < 0.05, 0.001, 0.0)     # 1 mm lateral error at 15 s
    v = judge(_run(**{"plant.y_E": bump, "sensor.e_2": bump}), _quality())
    assert v["failed"] == ["tracking_error_m", "lateral_error_m"]
    item = next(i for i in v["items"] if i["name"] == "lateral_error_m")
    assert item["worst"] == pytest.approx(0.001) and item["time_s"] == pytest.approx(15.0)
    # before settling a large error is allowed
    early = lambda t: np.where(t < 5.0, 0.01, 0.0)
    assert judge(_run(**{"sensor.e_2": early}), _quality())["passed"]
    # theta_2 leaves its band; an elbow flip is named
    flip = lambda t: np.radians(np.where(t > 12.0, -40.0, 100.0))
    v = judge(_run(**{"plant.theta_2": flip}), _quality())
    assert "theta_2_deg" in v["failed"] and "elbow_branch" in v["failed"]
    flip_item = next(i for i in v["items"] if i["name"] == "elbow_branch")
    assert flip_item["time_s"] == pytest.approx(12.1)
    text = format_verdict(v)
    assert text.startswith("verdict          FAIL") and "theta_2_deg" in text and "elbow_branch" in text


def test_wheel_across_the_seam_fails_and_expect_fail_is_as_expected():
    seam = Seam({"x0": 0.0, "y0": 0.0, "phi0": 0.0, "segments": [{"type": "line", "length": 0.3}]})
    run = _run(**{"plant.x_P": lambda t: 0.01 * t, "plant.y_P": lambda t: np.where(t > 10, 0.05, -0.3),
                  "plant.phi_P": 0.0})
    v = judge(run, _quality(), seam, b=0.105)
    assert "wheel_clearance_m" in v["failed"]
    w = next(i for i in v["items"] if i["name"] == "wheel_clearance_m")
    assert w["worst"] == pytest.approx(-(0.05 + 0.105), abs=1e-3)      # the left wheel, across the line
    v = judge(run, _quality(expect="fail"), seam, b=0.105)
    assert not v["passed"] and v["as_expected"]


@pytest.mark.parametrize("table, key", [
    ({"tracking_error_max_m": -1}, "tracking_error_max_m"),
    ({"theta_2_band_deg": [150, 30]}, "theta_2_band_deg"),
    ({"theta_2_band_deg": [-10, 30]}, "theta_2_band_deg"),
    ({"expect": "maybe"}, "expect"),
    ({"lateral": 1}, "lateral"),
])
def test_bad_quality_tables_name_the_key(table, key):
    with pytest.raises(sc.ScenarioError, match=key):
        _quality(**table)


def test_the_circle_demonstrates_a_failure_and_says_so():
    s = sc.load(sc.SCENARIO_DIR / "circle.toml")
    assert s.quality.expect == "fail" and "FAIL" in s.description
