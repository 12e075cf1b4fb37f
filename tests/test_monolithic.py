"""Co-simulation against a monolithic simulation of the same laws (no FMI)."""
import numpy as np
import pytest

from weldcosim import monolithic, scenario
from weldcosim.laws.timing import RAMP_TIME
from weldcosim.master import Master

T = 25.0          # s: includes the curvature jump at 20 s


@pytest.fixture(scope="module", params=["paper_case1", "paper_case2", "turn_right_standoff"])
def case(request):
    """A shipped scenario, and the torch of its exact continuous closed loop at given times."""
    s = scenario.load(scenario.SCENARIO_DIR / f"{request.param}.toml")
    return s, lambda times: monolithic.continuous_torch_path(s, times)


_COSIM = {}


def cosim(s, fmu_dir, H):
    """The co-simulation of ``s`` at step H over T (each computed once per session)."""
    key = (s.name, H)
    if key not in _COSIM:
        _COSIM[key] = _cosim(s, fmu_dir, H)
    return _COSIM[key]


def _cosim(s, fmu_dir, H):
    s = s.with_overrides({"run.step": H, "run.output_interval": None})
    return Master(s.system(fmu_dir), H, output_interval=0.02).run(T).raise_for_status().data


def path_difference(a, ref):
    return np.hypot(a["plant.x_E"].to_numpy() - ref[:, 0], a["plant.y_E"].to_numpy() - ref[:, 1]).max()


@pytest.mark.slow
@pytest.mark.parametrize("case", ["paper_case1", "paper_case2", "turn_right_standoff"], indirect=True)
def test_cosimulation_converges_to_the_continuous_closed_loop(case, fmus):
    """The FMUs with the default step-exact law (docs/model.md §8.8): the torch is on the continuous loop at
    every step to 1 um, on the paper's seam (every junction on a sample instant) and on turn_right_standoff,
    whose junctions fall inside steps (junction_start; 0.6 nm measured at 1, 2 and 4 ms)."""
    s, ref = case
    fmu_dir = fmus["plant"].parent
    diffs = {}
    for H in (0.004, 0.002, 0.001):
        df = cosim(s, fmu_dir, H)
        diffs[H] = path_difference(df, ref(df["time"].to_numpy()))
    assert max(diffs.values()) < 1e-6, diffs


def test_cosimulation_equals_the_same_scheme_without_fmi(case, fmus):
    """At equal step the FMUs and the master reproduce the monolithic loop to rounding."""
    s, _ = case
    df = cosim(s, fmus["plant"].parent, 0.004)
    mono = monolithic.simulate(s, 0.004, stop=T, record_interval=0.02)
    for col in ("plant.x_E", "plant.y_E", "plant.phi_P", "plant.theta_2", "sensor.e_2", "platform_controller.omega_rW"):
        assert np.abs(df[col].to_numpy() - mono[col].to_numpy()).max() < 1e-12, col


# ---------------------------------------------------------------- the exact continuous loop (docs/model.md §8.8)

def _deviation(s, H, stop, simulate=monolithic.simulate, **params):
    """Largest distance of the torch at H from the exact continuous closed loop, sampled every step or 10 ms."""
    if params:
        s = s.with_overrides({f"components.manipulator_controller.parameters.{k}": v for k, v in params.items()})
    df = simulate(s, H, stop=stop, record_interval=max(H, 0.01))
    ref = monolithic.continuous_torch_path(s, df["time"].to_numpy())
    return float(np.hypot(df["plant.x_E"].to_numpy() - ref[:, 0], df["plant.y_E"].to_numpy() - ref[:, 1]).max())


def test_the_continuous_path_is_the_limit_of_the_sampled_paper_law():
    """The oracle checked independently: the paper's rate law (no step correction) converges to it at first
    order (the issue's 0.056 mm at 10 ms, halved with H)."""
    s = scenario.load(scenario.SCENARIO_DIR / "paper_case2.toml")
    d = {H: _deviation(s, H, 10.0, step_exact=False) for H in (0.01, 0.005, 0.0025)}
    assert 0.045e-3 < d[0.01] < 0.065e-3
    assert 1.8 < d[0.01] / d[0.005] < 2.2 and 1.8 < d[0.005] / d[0.0025] < 2.2, d


@pytest.mark.parametrize("name", ["paper_case1", "paper_case2"])
@pytest.mark.parametrize("H,limit_mm", [(0.01, 0.01), (0.05, 0.06)])
def test_step_exact_law_follows_the_continuous_loop_over_the_whole_run(name, H, limit_mm, monolithic_run):
    """The default law at practical steps stays within the issue's limits of the exact continuous loop over
    the whole 140 s (measured: about 1e-6 mm); the paper's rate law does not."""
    s = scenario.load(scenario.SCENARIO_DIR / f"{name}.toml")
    d = _deviation(s, H, s.stop, simulate=monolithic_run)       # paper_case2: tests/test_coupling.py's runs too
    assert d <= limit_mm * 1e-3 and d < 1e-6      # and below 1 um: the design, not just the limit
    assert _deviation(s, H, 10.0, step_exact=False) > limit_mm * 1e-3


@pytest.mark.parametrize("name", ["paper_case2", "turn_right_standoff", "polyline"])   # polyline: a dwell at 8 s
def test_jacobi_cosimulation_equals_the_monolithic_jacobi_loop(name, fmus):
    """The monolithic loop's Jacobi option is the master's Jacobi (every unit reads the last step's outputs)."""
    s = scenario.load(scenario.SCENARIO_DIR / f"{name}.toml").with_overrides(
        {"run.step": 0.01, "run.output_interval": None, "run.scheme": "jacobi"})
    df = Master(s.system(fmus["plant"].parent), 0.01, scheme="jacobi", output_interval=0.01).run(10.0).data
    mono = monolithic.simulate(s, 0.01, stop=10.0, record_interval=0.01, scheme="jacobi")
    for col in ("plant.x_E", "plant.y_E", "plant.theta_2", "sensor.e_2", "platform_controller.omega_rW"):
        assert np.abs(df[col].to_numpy() - mono[col].to_numpy()).max() < 1e-12, col


@pytest.mark.parametrize("name", ["zigzag_standoff", "s_curve", "measured_standoff"])
@pytest.mark.parametrize("H", [0.01, 0.05])
def test_step_exact_law_follows_the_continuous_loop_through_junctions_inside_steps(name, H, monolithic_run):
    """Junctions off the sample grid (four 30 mm arcs; the S-curve's 0.06 rad/s jumps; the measured seam's
    clothoid chain, curvature changing every step): junction_start keeps the torch on the continuous loop to
    2 um at 10 and 50 ms, to the last sample: the run's last step, shortened as the master's, ends on the seam
    end.  zigzag's 0.25 rad/s jumps are ramped (docs/model.md §7.2), a change every step of a ramp, read a
    step late: v_weld·H²/(2·RAMP_TIME) more (0.94 / 9.4 um)."""
    s = scenario.load(scenario.SCENARIO_DIR / f"{name}.toml")
    df = monolithic_run(s, H, record_interval=H)      # at 10 ms tests/test_standoff.py's and test_coupling.py's too
    ref = monolithic.continuous_torch_path(s, df["time"].to_numpy())
    d = np.hypot(df["plant.x_E"].to_numpy() - ref[:, 0], df["plant.y_E"].to_numpy() - ref[:, 1])
    ramp = 0.0 if s.time_law.uniform else s.v_weld * H * H / (2.0 * RAMP_TIME)
    assert name == "zigzag_standoff" or s.time_law.uniform
    assert d.max() < 2e-6 + 1.01 * ramp and df["time"].iloc[-1] == s.stop
    if name != "zigzag_standoff":      # the measured seam starts square and bends gently: no contrast there
        return
    plain = monolithic.simulate(s.with_overrides({"components.manipulator_controller.parameters.step_exact": False}),
                                H, stop=40.0, record_interval=H)
    ref = monolithic.continuous_torch_path(s, plain["time"].to_numpy())
    assert np.hypot(plain["plant.x_E"].to_numpy() - ref[:, 0], plain["plant.y_E"].to_numpy() - ref[:, 1]).max() > 10e-6
