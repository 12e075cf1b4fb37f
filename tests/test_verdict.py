"""The weld verdict: tolerances from [quality], each measured with its worst value and time."""
import math

import numpy as np
import pandas as pd
import pytest

from weldcosim import scenario as sc
from weldcosim.laws.seam import Seam
from weldcosim.results import ReportContext
from weldcosim.scenario.tables import read_quality
from weldcosim.verdict import QUALITY_DEFAULTS, format_verdict, judge, settling_allowance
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
    # before settling, a start error may decay at the law's slower gain (docs/model.md §4.5) ...
    decaying = lambda t: 0.01 * np.exp(-0.6 * t)
    assert judge(_run(**{"sensor.e_2": decaying}), _quality())["passed"]
    # ... but a start error that stays is no settling: it fails before settle_s
    early = lambda t: np.where(t < 5.0, 0.01, 0.0)
    v = judge(_run(**{"sensor.e_2": early}), _quality())
    assert v["failed"] == ["lateral_error_m"] and v["status"] == "FAIL"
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
    v = judge(run, _quality(), ReportContext(seam=seam, b=0.105))
    assert "wheel_clearance_m" in v["failed"]
    w = next(i for i in v["items"] if i["name"] == "wheel_clearance_m")
    assert w["worst"] == pytest.approx(-(0.05 + 0.105), abs=1e-3)      # the left wheel, across the line
    v = judge(run, _quality(expect="fail"), ReportContext(seam=seam, b=0.105))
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


SEAM = Seam({"x0": 0.0, "y0": 0.0, "phi0": 0.0, "segments": [{"type": "line", "length": 0.2}]})


def _item(v, name):
    return next(i for i in v["items"] if i["name"] == name)


def test_the_settling_allowance_is_the_start_error_decaying_at_the_slower_gain():
    t = np.array([0.0, 1.0, 2.0])
    assert settling_allowance(t, -0.01, 0.5) == pytest.approx(0.01 * np.exp(-0.5 * t))
    # a 50 mm seam (6.7 s) with the torch 10 mm off: never settled, and the verdict says so
    t = np.linspace(0.0, 50 / 7.5, 668)
    off = lambda t: 0.0 * t + 0.01
    run = pd.DataFrame({"time": t, "sensor.x_R": 0.0075 * t, "sensor.y_R": 0 * t + 0.01, "plant.x_E": 0.0075 * t,
                        "plant.y_E": 0 * t, "sensor.e_2": off(t), "sensor.e_3": 0 * t})
    v = judge(run, _quality())
    assert v["failed"] == ["tracking_error_m", "lateral_error_m"]
    item = _item(v, "lateral_error_m")
    assert item["worst"] == pytest.approx(0.01) and item["time_s"] == pytest.approx(t[-1])
    assert item["allowed"] == pytest.approx(0.0005 + 0.01 * np.exp(-0.521 * t[-1]))
    assert "allowed then while the start error decays" in format_verdict(v)


def test_the_paper_start_transient_stays_inside_the_allowance():
    # Case 1's start (docs/model.md §4.3): e_2 from 3.54 mm to the -0.07 mm offset at k_3, e_3 from -15 deg
    t = np.linspace(0.0, 20.0, 2001)
    e2 = -0.00007 + 0.00361 * np.exp(-0.521 * t)
    e3 = np.radians(-15.0) * np.exp(-0.521 * t)
    v = judge(_run(n=2001, **{"sensor.e_2": e2, "sensor.e_3": e3, "sensor.y_R": e2}), _quality())
    assert v["passed"], v["failed"]


def test_an_incomplete_or_unfinished_weld_never_passes():
    run = _run(**{"sensor.s_R": lambda t: 0.01 * t})          # reaches 0.2 m at 20 s
    ctx = ReportContext(seam=SEAM, stop_s=20.0, seam_end_s=20.0)
    assert judge(run, _quality(), ctx)["status"] == "PASS"
    v = judge(run, _quality(), ctx, completed=False)             # the watchdog, an FMU that raised
    assert v["status"] == "FAIL" and v["failed"] == ["run_completed"] and not v["passed"]
    assert "run_completed" in format_verdict(v)
    short_seam = ReportContext(seam=Seam({**SEAM.spec, "segments": [{"type": "line", "length": 0.3}]}),
                               stop_s=30.0, seam_end_s=30.0)     # meant to reach 0.3 m, stops at 0.2 m
    v = judge(run, _quality(), short_seam)
    assert v["failed"] == ["seam_end_reached"] and _item(v, "seam_end_reached")["worst"] == pytest.approx(0.2)


def test_a_deliberately_short_run_is_not_judged_unless_already_defective():
    run = _run(**{"sensor.s_R": lambda t: 0.01 * t})
    ctx = ReportContext(seam=Seam({**SEAM.spec, "segments": [{"type": "line", "length": 1.0}]}),
                        stop_s=20.0, seam_end_s=100.0)
    assert ctx.short
    v = judge(run, _quality(), ctx)
    assert v["status"] == "NOT JUDGED" and not v["passed"] and not v["judged"] and v["as_expected"] is None
    assert format_verdict(v).startswith("verdict          NOT JUDGED (the run stops at 20 s, before")
    flip = lambda t: np.radians(np.where(t > 12.0, -40.0, 100.0))
    v = judge(_run(**{"plant.theta_2": flip, "sensor.s_R": lambda t: 0.01 * t}), _quality(), ctx)
    assert v["status"] == "FAIL" and "elbow_branch" in v["failed"]      # a defect is a defect, however short


def test_a_platform_on_the_left_is_judged_on_its_side():
    # 0.2 m left of the seam, heading along it: wheels at 95 and 305 mm on the left, both clear
    run = _run(**{"plant.x_P": lambda t: 0.01 * t, "plant.y_P": 0.2, "plant.phi_P": 0.0})
    v = judge(run, _quality(), ReportContext(seam=SEAM, b=0.105, side="left"))
    assert v["passed"] and _item(v, "wheel_clearance_m")["worst"] == pytest.approx(0.095, abs=1e-6)
    v = judge(run, _quality(), ReportContext(seam=SEAM, b=0.105, side="right"))
    assert _item(v, "wheel_clearance_m")["worst"] == pytest.approx(-0.305, abs=1e-6)


def test_wheels_beyond_the_platform_limit_fail_and_a_nan_is_never_within_tolerance():
    fast = lambda t: np.where(t > 3.0, 12.0, 0.3)
    run = _run(**{"platform_controller.omega_rW": fast, "platform_controller.omega_lW": 0.3})
    v = judge(run, _quality(), ReportContext(omega_W_max=10.0))
    assert v["failed"] == ["wheel_speed_rad_s"]
    assert _item(v, "wheel_speed_rad_s")["worst"] == 12.0 and _item(v, "wheel_speed_rad_s")["time_s"] == pytest.approx(3.1)
    nan = lambda t: np.where(t > 15.0, np.nan, 0.0)
    v = judge(_run(**{"sensor.e_2": nan}), _quality())
    assert "lateral_error_m" in v["failed"] and math.isnan(_item(v, "lateral_error_m")["worst"])


def test_the_joint_limits_checked_are_the_tighter_of_the_tolerances_and_the_plant_stops():
    ctx = ReportContext(quality=_quality(), plant_limits_deg={"theta_1": (-100.0, 360.0), "theta_2": (-360, 360),
                                                              "theta_3": (-360.0, 360.0)})
    assert ctx.joint_limits_deg() == {"theta_1": (-100.0, 170.0), "theta_2": (30.0, 150.0), "theta_3": (-170.0, 170.0)}
    s = sc.load(sc.SCENARIO_DIR / "paper_case1.toml")
    assert ReportContext.from_scenario(s).joint_limits_deg()["theta_1"] == (-170.0, 170.0)
