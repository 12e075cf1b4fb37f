"""The platform modes live in one table (weldcosim/laws/platform_modes.py): the parameter
check, the FMU and the monolithic reference all dispatch through it."""
import pytest

from weldcosim import contract, monolithic, scenario
from weldcosim.laws import parameters, platform_modes
from weldcosim.laws.platform_modes import MODES, Mode


def test_every_mode_is_documented_in_the_contract():
    mode = contract.ROLES["platform_controller"].variable("mode")
    for name, m in MODES.items():
        assert f"'{name}' ({m.description})" in mode.description
    assert mode.start in MODES


def test_an_unknown_mode_is_an_error_not_a_fallback():
    p = contract.ROLES["platform_controller"].defaults()
    with pytest.raises(parameters.ParameterError, match="parameter mode = 'bogus': expected one of schedule"):
        parameters.check_platform_controller({**p, "mode": "bogus"})


def test_a_new_mode_is_one_row_of_the_table(monkeypatch):
    """Adding a mode needs nothing but its row: the check accepts it and the reference runs it."""
    stand_still = Mode(lambda t, u, p, derived: (0.0, 0.0), "stand still")
    monkeypatch.setitem(platform_modes.MODES, "stand_still", stand_still)
    p = contract.ROLES["platform_controller"].defaults()
    parameters.check_platform_controller({**p, "mode": "stand_still"})
    s = scenario.load(scenario.SCENARIO_DIR / "paper_case1.toml")
    s = s.with_overrides({"components.platform_controller.parameters.mode": "stand_still"})
    df = monolithic.simulate(s, 0.01, stop=1.0)
    assert df["plant.x_P"].iloc[-1] == df["plant.x_P"].iloc[0]
    assert (df["platform_controller.omega_rW"] == 0.0).all()


@pytest.mark.parametrize("name", ["paper_case2", "corner_standoff"])
def test_feedback_modes_step_the_wheels_by_at_most_the_limit_over_the_whole_weld(name, monolithic_run):
    """docs/model.md §6.6: at H = 10 ms no wheel command steps by more than 0.2 rad/s anywhere in the run
    (from rest at the start, curvature jumps included), while the tracking is that of the unlimited law."""
    import numpy as np
    s = scenario.load(scenario.SCENARIO_DIR / f"{name}.toml")
    out = {}
    for limit in (20.0, 0.0):
        # the default limit (20): tests/test_coupling.py's run of paper_case2 too
        df = monolithic_run(s.with_overrides({"components.platform_controller.parameters.wheel_accel_max": limit}),
                            0.01, record_interval=0.01)
        w = df[["platform_controller.omega_rW", "platform_controller.omega_lW"]].to_numpy()
        steps = np.abs(np.diff(np.vstack([np.zeros((1, 2)), w]), axis=0)).max()
        d = np.hypot(df["sensor.x_R"] - df["plant.x_E"], df["sensor.y_R"] - df["plant.y_E"])[df["time"] >= 10.0]
        out[limit] = steps, d.max()
    assert out[20.0][0] <= 0.2 + 1e-12 < out[0.0][0]
    assert abs(out[20.0][1] - out[0.0][1]) < 1e-7


def test_a_mode_that_does_not_read_its_inputs_gives_the_same_twist_for_any():
    """The FMU passes UNREAD to such a mode instead of building its inputs every step."""
    from weldcosim.laws.platform_modes import UNREAD, PlatformInputs
    p = contract.ROLES["platform_controller"].defaults()
    derived = parameters.check_platform_controller(p)
    unread = [name for name, m in MODES.items() if not m.reads_inputs]
    assert unread == ["schedule"]
    u = PlatformInputs(0.9, 1.9, 0.01, -0.02, 0.003, 0.001, -1.0, 0.002, 0.1, 0.25, 0.0075)
    for name in unread:
        for t in (0.0, 1.0, 7.5, 12.0, 30.0):
            assert MODES[name].law(t, UNREAD, p, derived) == MODES[name].law(t, u, p, derived)
