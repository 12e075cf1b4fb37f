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
