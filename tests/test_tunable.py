"""Tunable parameters (issue 18 item 1): the tracking gains and the weld speed are settable between
steps, in effect from the next step; a new v_weld re-anchors the reference's time law where R is
(docs/model.md §7.2); the FMU state holds them; the other parameters stay fixed."""
import math

import numpy as np
import pytest
from fmpy import read_model_description

from weldcosim import contract, scenario
from weldcosim.laws.seam import PAPER_SEAM, Seam
from weldcosim.laws.timing import DWELL_SETTLE, OMEGA_DWELL, retuned
from weldcosim.master import Master
from weldcosim.scenario.wiring import contract_problems

from conftest import SetAt

V = 0.0075
LINE = {"type": "line", "length": 0.05}
CORNERS = Seam({"x0": 0.0, "y0": 0.0, "phi0": 0.0, "segments": [
    LINE, {"type": "corner", "angle_deg": 90}, LINE, {"type": "arc", "radius": 0.01, "angle_deg": -90},
    LINE]})
TUNABLE = {"sensor": {"v_weld"}, "manipulator_controller": {"k_1", "k_3"}}


def test_the_contract_declares_the_gains_and_the_weld_speed_tunable_and_nothing_else():
    for role in contract.ROLES.values():
        tunable = {v.name for v in role.by_causality("parameter") if v.variability == "tunable"}
        assert tunable == TUNABLE.get(role.name, set()), role.name
        assert all(v.variability == "fixed" for v in role.by_causality("parameter") if v.name not in tunable)


def after_le_new_speed(seam, v_new, t):
    """R never goes faster than the new v_weld (in a ramp, docs/model.md §7.2, slower)."""
    return seam.reference(0.0, v_new, t, OMEGA_DWELL, DWELL_SETTLE)[4] <= v_new


@pytest.mark.parametrize("seam", [Seam(PAPER_SEAM), CORNERS], ids=["paper", "corners"])
@pytest.mark.parametrize("v_new", [0.004, 0.015])
def test_a_new_weld_speed_goes_on_from_where_the_reference_is(seam, v_new):
    old = seam.time_law(0.0, V, OMEGA_DWELL, DWELL_SETTLE)
    assert retuned(seam, 0.0, OMEGA_DWELL, DWELL_SETTLE, (V, 0.0), V, 3.0) == (V, 0.0)   # unchanged: kept
    dwells = 0
    for t_c in np.linspace(0.0, min(old.end_time, 60.0), 97):
        v, shift = retuned(seam, 0.0, OMEGA_DWELL, DWELL_SETTLE, (V, 0.0), v_new, t_c)
        new = seam.time_law(0.0, v_new, OMEGA_DWELL, DWELL_SETTLE)
        assert v == v_new
        assert after_le_new_speed(seam, v_new, t_c + shift)
        before = seam.reference(0.0, V, t_c, OMEGA_DWELL, DWELL_SETTLE)
        after = seam.reference(0.0, v_new, t_c + shift, OMEGA_DWELL, DWELL_SETTLE)
        # continuous: R is where it was, heading and arc length too
        assert after[:2] == pytest.approx(before[:2], abs=1e-12) and after[3] == pytest.approx(before[3], abs=1e-12)
        assert math.remainder(after[2] - before[2], 2 * math.pi) == pytest.approx(0.0, abs=1e-9)
        where = old.where(t_c)
        if where[1] is not None:                 # in a dwell: it lasts as long, whatever v_weld
            dwells += 1
            assert seam.time_law(0.0, v_new, OMEGA_DWELL, DWELL_SETTLE).where(t_c + shift) == \
                pytest.approx(where, abs=1e-9)
        elif after[4] > 0.0 and abs(after[5]) < 1e-12 and new._unramped(new._T0 + t_c + shift)[1] == 1.0:
            assert after[4] == v_new                        # on a line, not in a ramp: at the new speed
            later = seam.reference(0.0, v_new, t_c + shift + 0.1, OMEGA_DWELL, DWELL_SETTLE)
            if abs(later[5]) < 1e-12 and later[4] > 0.0 and new._unramped(new._T0 + t_c + shift + 0.1)[1] == 1.0:
                assert later[3] - after[3] == pytest.approx(0.1 * v_new, rel=1e-9)
    assert dwells > 0 or seam is not CORNERS


def test_the_built_fmus_declare_them_tunable_and_a_replacement_may_declare_them_fixed(fmus, fmu_dir):
    for role in ("sensor", "manipulator_controller", "plant", "platform_controller"):
        md = read_model_description(str(fmus[role]))
        tunable = {v.name for v in md.modelVariables if v.causality == "parameter" and v.variability == "tunable"}
        assert tunable == TUNABLE.get(role, set()), role
    md = read_model_description(str(fmu_dir / "KanayamaController.fmu"))
    assert {v.name for v in md.modelVariables if v.variability == "tunable"} == {"k_1", "k_2", "k_3"}
    # the contract check reads no variability of a parameter: fixed ones (an older build) pass as well
    sc = scenario.load(scenario.SCENARIO_DIR / "paper_case1.toml")
    inst = sc.system(fmu_dir).instances["manipulator_controller"]
    for v in inst.md.modelVariables:
        if v.causality == "parameter":
            v.variability = "fixed"
    assert contract_problems(inst, "manipulator_controller")[0] == []


def _run(fmu_dir, *manipulators, stop=1.5):
    sc = scenario.load(scenario.SCENARIO_DIR / "paper_case1.toml").with_overrides({"run.step": 0.01})
    return Master(sc.system(fmu_dir), 0.01, fmi_c=True, output_interval=0.01).run(
        stop, manipulators=list(manipulators)).raise_for_status().data


def test_a_gain_set_mid_run_changes_the_convergence_from_then_on_and_nothing_before(fmu_dir):
    base = _run(fmu_dir)
    slow = _run(fmu_dir, SetAt("manipulator_controller", "k_1", 1.0, 0.2))
    t = base["time"].to_numpy()
    e_base, e_slow = (np.abs(d["sensor.e_1"].to_numpy()) for d in (base, slow))
    before, after = t <= 0.2 + 1e-9, t >= 0.3
    assert np.array_equal(base[before].to_numpy(), slow[before].to_numpy())      # bit for bit before
    assert not np.array_equal(e_base[t > 0.2], e_slow[t > 0.2])
    # e_1 decays at about k_1: a fifth of the gain leaves it larger from then on
    assert np.all(e_slow[after] > e_base[after])
    assert e_slow[after][-1] > 3 * e_base[after][-1]


def test_a_weld_speed_set_mid_run_keeps_the_reference_continuous(fmu_dir):
    fast = _run(fmu_dir, SetAt("sensor", "v_weld", 2 * V, 0.5))
    t, s = fast["time"].to_numpy(), fast["sensor.s_R"].to_numpy()
    ds = np.diff(s) / 0.01
    assert ds[t[:-1] < 0.5 - 1e-9] == pytest.approx(V, rel=1e-9)
    assert ds[t[:-1] > 0.5 + 1e-9] == pytest.approx(2 * V, rel=1e-9)          # no jump at the change
    assert s[-1] == pytest.approx(0.5 * V + 1.0 * 2 * V, rel=1e-9)


def test_a_set_between_steps_acts_from_the_next_step_and_the_fmu_state_restores_it(single):
    ctrl = single("manipulator_controller")
    ctrl.init(e_1=0.002, e_2=0.001, e_3=0.01)
    for _ in range(3):
        ctrl.step(0.01)
    state = ctrl.fmu.getFMUstate()
    held = ctrl.get("v_E")
    ctrl.set("k_1", 1.0)
    assert ctrl.get("k_1") == 1.0 and ctrl.get("v_E") != held           # the rates held over the next step
    ctrl.step(0.01)
    tuned = ctrl.get("v_E")
    ctrl.fmu.setFMUstate(state)
    ctrl.t -= 0.01
    assert ctrl.get("k_1") == contract.K_1 and ctrl.get("v_E") == held
    ctrl.step(0.01)
    assert ctrl.get("v_E") != tuned
    sensor = single("sensor")
    sensor.init()
    sensor.step(1.0)
    state = sensor.fmu.getFMUstate()
    sensor.set("v_weld", 2 * V)
    sensor.step(1.0)
    assert sensor.get("s_R") == pytest.approx(3 * V, rel=1e-12)      # from 1 s on at twice the speed
    sensor.fmu.setFMUstate(state)
    sensor.t -= 1.0
    assert sensor.get("v_weld") == V and sensor.get("s_R") == pytest.approx(V, rel=1e-12)
    sensor.step(1.0)
    assert sensor.get("s_R") == pytest.approx(2 * V, rel=1e-12)
