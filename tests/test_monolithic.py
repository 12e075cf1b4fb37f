"""Co-simulation against a monolithic simulation of the same laws (no FMI)."""
import numpy as np
import pytest

from weldcosim import monolithic, scenario
from weldcosim.master import Master

T = 25.0          # s: includes the curvature jump at 20 s


@pytest.fixture(scope="module", params=["paper_case1", "paper_case2", "turn_right_standoff"])
def case(request):
    """A shipped scenario, and its monolithic reference at h = 0.1 ms computed when first asked for."""
    s = scenario.load(scenario.SCENARIO_DIR / f"{request.param}.toml")
    ref = {}

    def reference():
        if not ref:
            ref["df"] = monolithic.simulate(s, 1e-4, stop=T, record_interval=0.02)
        return ref["df"]
    return s, reference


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


def path_difference(a, b):
    return np.hypot(a["plant.x_E"].to_numpy() - b["plant.x_E"].to_numpy(),
                    a["plant.y_E"].to_numpy() - b["plant.y_E"].to_numpy()).max()


@pytest.mark.slow
@pytest.mark.parametrize("case", ["paper_case1", "paper_case2", "turn_right_standoff"], indirect=True)
def test_cosimulation_converges_linearly_to_the_monolithic_solution(case, fmus):
    """The paper's cases converge linearly; turn_right_standoff (its joint rates solved at mid-step,
    docs/model.md §8.7, so only the platform's hold is first order) at least linearly (2.7 and 6.0
    measured)."""
    s, ref = case
    fmu_dir = fmus["plant"].parent
    diffs = {H: path_difference(cosim(s, fmu_dir, H), ref()) for H in (0.004, 0.002, 0.001)}
    assert diffs[0.001] <= 0.02e-3
    # first order: halving H halves the difference
    upper = 6.5 if s.parameters("manipulator_controller").get("midpoint_hold") else 2.3
    for big, small in ((0.004, 0.002), (0.002, 0.001)):
        assert 1.7 < diffs[big] / diffs[small] < upper, diffs


def test_cosimulation_equals_the_same_scheme_without_fmi(case, fmus):
    """At equal step the FMUs and the master reproduce the monolithic loop to rounding."""
    s, _ = case
    df = cosim(s, fmus["plant"].parent, 0.004)
    mono = monolithic.simulate(s, 0.004, stop=T, record_interval=0.02)
    for col in ("plant.x_E", "plant.y_E", "plant.phi_P", "plant.theta_2", "sensor.e_2", "platform_controller.omega_rW"):
        assert np.abs(df[col].to_numpy() - mono[col].to_numpy()).max() < 1e-12, col
