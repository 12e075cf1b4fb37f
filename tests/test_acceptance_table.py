"""benchmarks/acceptance_table.py: its rows carry the figures of the run's own summary.json and verdict."""
import importlib.util
import json

import numpy as np
import pandas as pd
import pytest

from weldcosim import monolithic, scenario
from weldcosim.runner import run_scenario

from conftest import ROOT

NAME, H, STOP = "paper_case2", 0.01, 12.0       # past 11 s: the "after 10 s" figures exist


def _table():
    spec = importlib.util.spec_from_file_location("acceptance_table", ROOT / "benchmarks" / "acceptance_table.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def table():
    return _table()


@pytest.mark.parametrize("scheme", ["gauss-seidel", "jacobi"])
def test_a_row_carries_the_summary_of_the_same_run(table, scheme, fmu_dir, tmp_path):
    m = table.measure(NAME, scheme, H, STOP, str(fmu_dir))
    # the same run as `weldcosim run paper_case2 --step 0.01 --scheme ... --stop 12` writes it (its default
    # recording interval at 10 ms is every step, as the table's)
    s = scenario.load(scenario.SCENARIO_DIR / f"{NAME}.toml").with_overrides(
        {"run.step": H, "run.scheme": scheme, "run.stop": STOP})
    run_scenario(s, tmp_path, fmu_dir=fmu_dir, figures=False, log=lambda *a: None)
    sm = json.loads((tmp_path / "summary.json").read_text())
    assert sm["scheme"] == m["scheme"] == scheme and m["completed"] is sm["completed"] is True
    assert m["R_E_after_10s_max_m"] == sm["distance_R_E_after_10s_m"]["max"]
    assert m["theta_2_deg"] == (sm["theta_2_deg"]["min"], sm["theta_2_deg"]["max"])
    least = min(sm["wheel_clearance_to_seam"].values(), key=lambda c: c["min_m"])
    assert (m["clearance"]["min_m"], m["clearance"]["time_s"]) == (least["min_m"], least["time_s"])
    assert m["torch_angle_after_10s_max_deg"] == sm["torch_angle_error_after_10s_deg"]["max"]
    assert m["wheel_step_rad_s"] == sm["wheel_speed_max_change_per_step_rad_s"]
    assert m["verdict"] == sm["verdict"]["status"] == "NOT JUDGED"        # stopped before the seam end
    # the deviation, measured independently on results.csv (lossless) against the continuous loop
    df = pd.read_csv(tmp_path / "results.csv", comment="#")
    ref = monolithic.continuous_torch_path(s, df["time"].to_numpy())
    d = np.hypot(df["plant.x_E"].to_numpy() - ref[:, 0], df["plant.y_E"].to_numpy() - ref[:, 1])
    assert m["deviation"]["max_m"] == pytest.approx(d.max(), rel=1e-6, abs=1e-15)
    assert m["deviation"]["max_m"] < 1e-6           # the step-exact law (tests/test_monolithic.py)
    # and the Markdown row shows them in mm and deg
    row = table.format_row(m).split(" | ")
    assert len(row) == table.HEADER.splitlines()[0].count(" | ") + 1
    assert row[4] == "completed"
    assert row[6] == f"{1e3 * sm['distance_R_E_after_10s_m']['max']:.4f}"
    assert row[7] == f"{sm['theta_2_deg']['min']:.2f} … {sm['theta_2_deg']['max']:.2f}"
    assert row[8].startswith(f"{1e3 * least['min_m']:.1f} (")
    assert row[9].startswith(f"{1e3 * d.max():.3g} (")
    assert row[10] == f"{sm['torch_angle_error_after_10s_deg']['max']:.3f}"
    assert row[11].rstrip(" |") == f"{sm['wheel_speed_max_change_per_step_rad_s']:.3f}"


def test_a_stopped_run_says_where_and_why(table):
    m = {"scenario": "x", "mode": "seam_standoff", "side": "left", "scheme": "jacobi", "step_s": 0.05,
         "completed": False, "stopped": {"status": "discard", "time_s": 0.47, "instance": "platform_controller",
                                         "reason": "wheel | commands\njump"},
         "verdict": "FAIL", "expected": "pass", "R_E_after_10s_max_m": None, "theta_2_deg": (40.0, 90.0),
         "clearance": None, "deviation": {"n/a": "manipulator_controller: kanayama_controller"},
         "torch_angle_after_10s_max_deg": None, "torch_angle_verdict": {"worst": 3.1, "time_s": 0.4, "ok": False,
                                                                       "limit": 1.0},
         "wheel_step_rad_s": 2.0}
    row = table.format_row(m)
    assert "stopped at 0.47 s (platform_controller: wheel \\| commands jump)" in row
    assert "seam_standoff, left" in row and "n/a (manipulator_controller: kanayama_controller)" in row
    assert "— (verdict: 3.10 at 0.4 s, over)" in row and row.count("\n") == 0


def test_unknown_scenarios_and_schemes_are_refused(table, capsys):
    with pytest.raises(SystemExit):
        table.main(["no_such_seam"])
    assert "no shipped scenario no_such_seam" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        table.main(["paper_case2", "--schemes", "euler"])
    assert "--schemes euler" in capsys.readouterr().err


def test_the_deviation_leaves_out_only_the_step_past_the_seam_end():
    """s_curve at 50 ms (junctions and its end inside steps): on the continuous loop to 2 um while the reference
    moves (tests/test_monolithic.py); run on past the seam end, the step in which R stops there carries the
    torch past it, which is left out (a run to the seam end ends on it: its last step is shortened).  Not a
    ramped seam (zigzag_standoff before the ramp of its junctions, docs/model.md §7.2), so that no ramp
    lies near the end: the samples before it are on the continuous loop to 2 um."""
    s = scenario.load(scenario.SCENARIO_DIR / "s_curve.toml")
    assert s.time_law.uniform
    df = monolithic.simulate(s, 0.05, stop=s.stop + 1.0, record_interval=0.05)
    df["sensor.seam_end"] = df["sensor.s_R"] >= s.seam.length - 1e-9
    assert df["sensor.seam_end"].sum() >= 1 and not df["sensor.seam_end"].iloc[:-1].all()
    dev = monolithic.deviation_from_continuous(s, df)
    assert dev["max_m"] < 2e-6 and dev["time_s"] < df["time"].iloc[-1]
    ref = monolithic.continuous_torch_path(s, df["time"].to_numpy())
    every = np.hypot(df["plant.x_E"].to_numpy() - ref[:, 0], df["plant.y_E"].to_numpy() - ref[:, 1])
    first = int(np.flatnonzero(df["sensor.seam_end"].to_numpy())[0])       # the step in which R stops
    assert every.argmax() == first and every.max() > 2 * dev["max_m"]      # left out, it would dominate
