"""The paper's numbers and the shipped scenarios, run through the FMUs."""
import math

import pytest

from weldcosim import scenario
from weldcosim.runner import run_scenario

MM = 1e-3

# whole seams at the shipped steps: the fast subset (pytest -m "not slow") leaves them out
pytestmark = pytest.mark.slow


@pytest.fixture
def run(shipped_run):
    """The summary of a shipped scenario with ``run.<key>`` overrides (computed once per session)."""
    return lambda name, **changes: shipped_run(name, **changes).summary


@pytest.fixture
def case1(run):
    return run("paper_case1")


def test_case1_reproduces_the_paper_convergence(case1):
    d = case1["distance_R_E_m"]
    assert d["2s"] == pytest.approx(1.26 * MM, abs=0.15 * MM)       # paper: 1.2 mm
    assert d["4s"] == pytest.approx(0.40 * MM, abs=0.10 * MM)       # paper: 0.4 mm
    assert case1["distance_R_E_after_10s_m"]["max"] <= 0.15 * MM
    assert 105.0 <= case1["theta_2_deg"]["min"] and case1["theta_2_deg"]["max"] <= 125.0
    assert case1["seam_end_reached"] and case1["completed"]


@pytest.mark.parametrize("H,limit", [(0.01, 0.15), (0.1, 0.3)])
def test_case1_larger_steps(run, H, limit):
    s = run("paper_case1", step=H)
    assert s["distance_R_E_after_10s_m"]["max"] <= limit * MM


def test_case2_stays_away_from_the_singularity_without_chatter(run):
    s = run("paper_case2")                     # H = 10 ms
    assert 30.0 <= s["theta_2_deg"]["min"] and s["theta_2_deg"]["max"] <= 150.0
    assert s["distance_R_E_after_10s_m"]["max"] <= 0.15 * MM
    # the whole weld from rest, curvature jumps included: the start's step is the limit (docs/model.md §6.6)
    assert s["wheel_speed_max_change_per_step_rad_s"] <= 0.2 + 1e-9
    assert s["seam_end_reached"]


def test_case2_at_50ms(run):
    assert run("paper_case2", step=0.05)["distance_R_E_after_10s_m"]["max"] <= 0.3 * MM


@pytest.mark.parametrize("name", ["straight", "corner", "s_curve", "circle", "measured"])
def test_shipped_scenarios_reach_the_seam_end_safely(run, name):
    s = run(name)
    assert s["completed"] and s["seam_end_reached"]
    assert 30.0 <= s["theta_2_deg"]["min"] and s["theta_2_deg"]["max"] <= 150.0
    assert s["distance_R_E_after_10s_m"]["max"] <= 0.5 * MM
    assert "wheel_clearance_to_seam" in s


def test_circle_shows_the_known_limit(run):
    """The law keeps |P J3|, not its direction: on the full circle a wheel crosses the seam line."""
    s = run("circle")
    assert s["wheel_crossed_seam"] and min(v["min_m"] for v in s["wheel_clearance_to_seam"].values()) < 0


def test_jacobi_case1_is_stable(run):
    s = run("paper_case1", step=0.01, scheme="jacobi")
    assert s["completed"] and s["distance_R_E_after_10s_m"]["max"] <= 0.3 * MM


def test_jacobi_case2_holds_with_the_coupling_compensation(run):
    """docs/model.md §8.9: Case 2 under Jacobi at 10 ms welds the seam (before: the watchdog stopped it at 0.48 s)."""
    s = run("paper_case2", scheme="jacobi")
    assert s["completed"] and s["seam_end_reached"] and s["verdict"]["passed"]
    assert s["distance_R_E_after_10s_m"]["max"] <= 0.1 * MM
    assert 30.0 <= s["theta_2_deg"]["min"] and s["theta_2_deg"]["max"] <= 150.0


def test_jacobi_case2_without_the_compensation_stops_with_a_clear_message(fmu_dir, tmp_path, monkeypatch):
    """The controllers told Gauss-Seidel while Jacobi runs (as an export for the wrong scheme would) and no
    wheel-step limit: the old oscillation, which the watchdog stops with its message (docs/model.md §6.4,
    §8.4, §8.9); the partial results are written."""
    from weldcosim.scenario.loading import Scenario
    derived = Scenario.derived_values
    monkeypatch.setattr(Scenario, "derived_values", lambda self: {**derived(self), "run.scheme": "gauss-seidel"})
    s = scenario.load(scenario.SCENARIO_DIR / "paper_case2.toml").with_overrides(
        {"run.scheme": "jacobi", "components.platform_controller.parameters.wheel_accel_max": 0.0})
    res = run_scenario(s, tmp_path, fmu_dir=fmu_dir, figures=False, log=lambda *a: None)
    assert not res.completed and "wheel speed commands oscillate" in res.run.reason
    assert res.run.instance == "platform_controller" and res.run.time < 2.0
    summary = (tmp_path / "summary.json").read_text()
    assert '"completed": false' in summary and "oscillate" in summary
    assert (tmp_path / "results.csv").stat().st_size > 0


# ---------------------------------------------------------------- seam_standoff (docs/model.md §6.5)

STANDOFF = sorted(p.stem for p in scenario.SCENARIO_DIR.glob("*_standoff.toml"))


def _keeps_its_side(s, tracking_mm=0.15):
    assert s["completed"] and s["seam_end_reached"]
    assert min(v["min_m"] for v in s["wheel_clearance_to_seam"].values()) >= 0.030
    assert not s["wheel_crossed_seam"] and s["seam_crossings"] == []
    assert 30.0 <= s["theta_2_deg"]["min"] and s["theta_2_deg"]["max"] <= 150.0
    assert s["distance_R_E_after_10s_m"]["max"] <= tracking_mm * MM


@pytest.mark.parametrize("name", STANDOFF)
def test_seam_standoff_keeps_both_wheels_off_the_seam(run, name):
    """The FMUs at H = 10 ms: the issue's acceptance, and the weld verdict passes (joints in range)."""
    s = run(name)
    _keeps_its_side(s)
    assert s["verdict"]["passed"], s["verdict"]["failed"]


def test_seam_standoff_from_the_paper_start_offset(fmu_dir, tmp_path):
    """The paper's seam and start (torch 7 mm off, 15 deg off square) with seam_standoff."""
    s = scenario.load(scenario.SCENARIO_DIR / "paper_case2.toml").with_overrides(
        {"components.platform_controller.parameters.mode": "seam_standoff",
         "components.manipulator_controller.parameters.midpoint_hold": True})
    _keeps_its_side(run_scenario(s, tmp_path, fmu_dir=fmu_dir, figures=False, log=lambda *a: None).summary)


@pytest.mark.parametrize("name", ["zigzag_standoff", "turn_right_standoff"])
def test_seam_standoff_is_stable_at_50ms(run, name):
    s = run(name, step=0.05)
    assert s["completed"] and s["seam_end_reached"] and s["distance_R_E_after_10s_m"]["max"] <= 1.0 * MM
    assert min(v["min_m"] for v in s["wheel_clearance_to_seam"].values()) >= 0.030


def test_case2_runs_over_the_seam_ahead_of_the_torch_after_a_right_turn(run):
    """The known limit, with the crossing reported: the platform ends up on the seam line ahead of the torch."""
    s = run("turn_right")
    worst = max(s["seam_crossings"], key=lambda x: x["depth_m"])
    assert worst["where"] == "ahead" and worst["depth_m"] > 0.02 and worst["duration_s"] > 5.0
