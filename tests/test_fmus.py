"""The four component FMUs under fmpy: FMI quality, state, errors, physics."""
import json
import math
import random
import shutil
from pathlib import Path

import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException

from weldcosim.build import PACKAGE_DIR, build_fmu, built_module, validate
from weldcosim.contract import ROLES, UNITS
from weldcosim.laws import arm, avoidance, platform, tracking
from weldcosim.laws.schedule import TABLE_1, Schedule
from weldcosim.laws.seam import PAPER_SEAM, Seam

from conftest import Single

ROLE_NAMES = list(ROLES)


@pytest.mark.parametrize("role", ROLE_NAMES)
def test_fmpy_validate_finds_no_problems(fmus, role):
    assert validate(fmus[role]) == []


@pytest.mark.parametrize("role", ROLE_NAMES)
def test_units_descriptions_and_capabilities(fmus, role):
    md = read_model_description(str(fmus[role]))
    assert {u.name for u in md.unitDefinitions} >= set(UNITS)
    for v in md.modelVariables:
        assert v.description, v.name
        if v.type == "Real":
            assert v.unit in UNITS, v.name
        assert v.unit == ROLES[role].variable(v.name).unit
    cs = md.coSimulation
    assert cs.needsExecutionTool is False
    assert cs.canHandleVariableCommunicationStepSize is True
    assert cs.canGetAndSetFMUstate is True and cs.canSerializeFMUstate is True
    assert md.defaultExperiment is not None and float(md.defaultExperiment.stopTime) == 140.0
    # every contract variable is there, with the contract's causality
    assert {(v.name, v.causality) for v in md.modelVariables} == \
        {(v.name, v.causality) for v in ROLES[role].variables}


def _deps(md):
    return {u.variable.name: sorted(d.name for d in u.dependencies) for u in md.outputs}


def test_model_structure_dependencies(fmus):
    plant = read_model_description(str(fmus["plant"]))
    assert all(d == [] for d in _deps(plant).values()), "plant outputs are states"
    sensor = _deps(read_model_description(str(fmus["sensor"])))
    assert sensor["e_1"] == ["phi_E", "x_E", "y_E"]
    assert sensor["e_3"] == ["phi_E"]
    assert sensor["x_R"] == [] and sensor["omega_R"] == []
    manip = _deps(read_model_description(str(fmus["manipulator_controller"])))
    assert len(manip["dtheta_2"]) == 10
    assert manip["v_E"] == ["e_1", "e_3", "v_R"]
    for role in ROLE_NAMES:
        md = read_model_description(str(fmus[role]))
        assert {u.variable.name for u in md.initialUnknowns} == \
            {v.name for v in md.modelVariables if v.causality == "output"}


# --- state ----------------------------------------------------------------------------
def _inputs(role, rnd):
    """Plausible random inputs for one step of a role."""
    if role == "plant":
        return dict(omega_rW=rnd.uniform(0, 1), omega_lW=rnd.uniform(0, 1),
                    dtheta_1=rnd.uniform(-.05, .05), dtheta_2=rnd.uniform(-.05, .05), dtheta_3=rnd.uniform(-.05, .05))
    if role == "sensor":
        return dict(x_E=0.28 + rnd.uniform(-.002, .002), y_E=0.4 + rnd.uniform(-.002, .002),
                    phi_E=rnd.uniform(-.1, .1))
    th = dict(theta_1=1.0 + rnd.uniform(-.1, .1), theta_2=1.9 + rnd.uniform(-.1, .1), theta_3=-1.1)
    if role == "manipulator_controller":
        return dict(e_1=rnd.uniform(-.005, .005), e_2=rnd.uniform(-.005, .005), e_3=rnd.uniform(-.2, .2),
                    v_R=0.0075, omega_R=0.01, v_P=0.01, omega_P=0.02, **th)
    if role == "platform_controller":
        return dict(v_P=0.01, omega_P=0.01, dtheta_1=0.01, dtheta_2=rnd.uniform(-.05, .05), dtheta_3=0.0, **th)
    raise KeyError(f"no plausible inputs for role {role!r}: add them here")


@pytest.mark.parametrize("role", ROLE_NAMES)
def test_state_round_trip_is_bit_identical(single, role):
    # the watchdog runs (its memory is part of the state) but random inputs must not trip it
    params = {"mode": "singularity_avoidance", "jump_max": 1e3} if role == "platform_controller" else {}
    f = single(role, parameters=params).init()
    rnd = random.Random(1)
    for _ in range(5):
        f.step(0.01, **_inputs(role, rnd))
    state, t_saved = f.fmu.getFMUstate(), f.t
    plan = [_inputs(role, rnd) for _ in range(20)]

    def run():
        out = []
        for inp in plan:
            f.step(0.01, **inp)
            out.append(f.outputs())
        return out
    first = run()
    f.fmu.setFMUstate(state)
    f.t = t_saved
    second = run()
    assert first == second
    # serialized state into a fresh instance gives the same continuation
    blob = f.fmu.serializeFMUstate(state)
    g = single(role, parameters=params).init()
    g.fmu.setFMUstate(g.fmu.deSerializeFMUstate(blob))
    g.t = t_saved
    third = []
    for inp in plan:
        g.step(0.01, **inp)
        third.append(g.outputs())
    assert third == first
    f.fmu.freeFMUstate(state)


# --- bad input ------------------------------------------------------------------------
@pytest.mark.parametrize("role,var", [("plant", "omega_lW"), ("sensor", "y_E"),
                                      ("manipulator_controller", "e_2"), ("platform_controller", "dtheta_2")])
def test_non_finite_input_discards_the_step_and_names_it(single, role, var):
    f = single(role).init()
    f.step(0.01, **_inputs(role, random.Random(0)))
    with pytest.raises(FMICallException, match="discard"):
        f.step(0.01, **{var: float("nan")})
    assert any(var in msg and "not finite" in msg for _, msg in f.log)


def test_finite_inputs_whose_sum_overflows_are_not_taken_for_non_finite(single):
    # the glue checks the inputs' sum first: an overflow of the sum must not refuse the step
    f = single("plant").init()
    with pytest.raises(FMICallException, match="discard"):     # the platform's position overflows
        f.step(0.01, omega_rW=1.7e308, omega_lW=1.7e308, dtheta_1=0.0, dtheta_2=0.0, dtheta_3=0.0)
    assert not any("not finite" in msg for _, msg in f.log)
    assert any("output" in msg and "became" in msg for _, msg in f.log)


@pytest.mark.parametrize("role,param,value,expected", [
    ("plant", "l_2", -0.15, "> 0"),
    ("plant", "r", 0.0, "> 0"),
    ("platform_controller", "mode", "turbo", "schedule"),
    ("platform_controller", "schedule", "[[0, 10, 0.1]]", "4 finite numbers"),
    ("platform_controller", "schedule", "not json", "JSON"),
    ("sensor", "seam", json.dumps({"x0": 0, "y0": 0, "phi0": 0, "segments": [{"type": "line", "length": -1}]}),
     "length"),
    ("sensor", "seam", "{", "JSON"),
    ("manipulator_controller", "k_1", float("inf"), "finite"),
])
def test_invalid_parameter_fails_initialization_and_names_it(single, role, param, value, expected):
    f = single(role, parameters={param: value})
    with pytest.raises(FMICallException):
        f.init()
    assert any(f"parameter {param}" in msg and expected in msg for _, msg in f.log), f.log


# --- physics --------------------------------------------------------------------------
def test_plant_constant_wheel_speeds_trace_a_circle(single):
    b, r = 0.105, 0.025
    f = single("plant", parameters=dict(x_P0=0.0, y_P0=0.0, phi_P0=0.0)).init()
    w_r, w_l = 1.0, 0.6
    v, w = r * (w_r + w_l) / 2, r * (w_r - w_l) / (2 * b)
    radius = v / w
    for k in range(700):
        f.step(0.1 if k % 2 else 0.013, omega_rW=w_r, omega_lW=w_l)   # variable step: still exact
        x, y = f.get("x_P"), f.get("y_P")
        assert math.hypot(x, y - radius) == pytest.approx(radius, abs=1e-12)
    assert f.get("phi_P") == pytest.approx(w * f.t, abs=1e-12)
    assert f.get("v_P") == pytest.approx(v) and f.get("omega_P") == pytest.approx(w)


def test_plant_torch_pose_is_forward_kinematics(single):
    f = single("plant").init()
    th = (f.get("theta_1"), f.get("theta_2"), f.get("theta_3"))
    assert (f.get("x_E"), f.get("y_E")) == pytest.approx((0.275, 0.395), abs=1e-12)
    assert f.get("phi_E") == pytest.approx(math.radians(15.0), abs=1e-12)
    f.step(0.5, dtheta_1=0.1, dtheta_2=-0.2, dtheta_3=0.05)
    assert f.get("theta_2") == pytest.approx(th[1] - 0.1, abs=1e-15)
    assert f.get("det_J") == pytest.approx(arm.det_jacobian(th[1] - 0.1, 0.25, 0.15), abs=1e-15)


def test_sensor_offset_from_a_straight_seam_gives_that_error(single):
    seam = json.dumps({"x0": 0.0, "y0": 0.0, "phi0_deg": 30.0, "segments": [{"type": "line", "length": 1.0}]})
    f = single("sensor", parameters={"seam": seam, "v_weld": 0.01})
    c, s = math.cos(math.radians(30)), math.sin(math.radians(30))
    f.init(x_E=0.0, y_E=0.0, phi_E=math.radians(30))
    for k in range(1, 11):
        t = 0.1 * k
        # torch 2 mm behind and 3 mm to the right of R, heading 0.05 rad off
        ahead, left = -0.002, -0.003
        x = 0.01 * t * c + ahead * c - left * s
        y = 0.01 * t * s + ahead * s + left * c
        f.step(0.1, x_E=x, y_E=y, phi_E=math.radians(30))
        assert (f.get("e_1"), f.get("e_2"), f.get("e_3")) == pytest.approx((0.002, 0.003, 0.0), abs=1e-12)
        assert f.get("s_R") == pytest.approx(0.01 * t, abs=1e-15)
    assert f.get("v_R") == 0.01 and f.get("omega_R") == 0.0 and not f.get("seam_end")


def test_sensor_feed_forward_follows_curvature_and_stops_at_the_end(single):
    f = single("sensor", parameters={"range_max": 1.0}).init(x_E=0.28, y_E=0.4, phi_E=0.0)
    seam = Seam(PAPER_SEAM)
    f.step(25.0, x_E=0.5, y_E=0.45, phi_E=0.5)        # s = 0.1875 m, on the left arc
    assert f.get("omega_R") == pytest.approx(0.0075 / (0.3 / (math.pi / 2)), rel=1e-12)
    assert (f.get("x_R"), f.get("y_R")) == pytest.approx(seam.at(0.1875)[:2], abs=1e-12)
    f.step(120.0, x_E=1.05, y_E=0.88, phi_E=0.0)       # t = 145 s, beyond the seam end
    assert f.get("seam_end") and f.get("v_R") == 0.0 and f.get("s_R") == pytest.approx(seam.length)


def test_sensor_stops_when_the_seam_is_lost(single):
    f = single("sensor").init(x_E=0.28, y_E=0.4, phi_E=0.0)
    with pytest.raises(FMICallException):
        f.step(0.01, x_E=0.40, y_E=0.4, phi_E=0.0)
    assert any("seam lost" in msg for _, msg in f.log)


def test_manipulator_controller_equals_the_pure_law(single):
    f = single("manipulator_controller").init()
    rnd = random.Random(7)
    role = ROLES["manipulator_controller"]
    for _ in range(20):
        # the reference as at the start: a change of v_R or omega_R would be taken as a junction (§8.8)
        inp = {**_inputs("manipulator_controller", rnd), "v_R": role.variable("v_R").start,
               "omega_R": role.variable("omega_R").start}
        f.step(0.01, **inp)
        want = tracking.manipulator_law(inp["e_1"], inp["e_2"], inp["e_3"], inp["v_R"], inp["omega_R"],
                                        inp["theta_1"], inp["theta_2"], inp["theta_3"], inp["v_P"], inp["omega_P"],
                                        4.8, 0.521, 0.25, 0.15, 0.07, 1e-3, 0.02, hold=0.01, exact=True)
        got = tuple(f.get(n) for n in ("dtheta_1", "dtheta_2", "dtheta_3", "v_E", "omega_E"))
        assert got == want[:5]           # the default: step-exact rates for the last step, 10 ms


def test_manipulator_controller_is_finite_at_the_singularity_and_warns(single):
    f = single("manipulator_controller").init()
    f.step(0.01, theta_1=0.3, theta_2=0.0, theta_3=0.5, e_1=0.001, e_2=0.001, v_R=0.0075)
    assert all(math.isfinite(f.get(n)) for n in ("dtheta_1", "dtheta_2", "dtheta_3"))
    assert any(status == 1 and "damped least squares" in msg for status, msg in f.log)


def test_platform_controller_schedule_and_avoidance_equal_the_pure_laws(single):
    f = single("platform_controller").init()
    sched = Schedule(TABLE_1)
    for t_end in (5.0, 19.99, 20.0, 59.0, 61.0, 130.0, 150.0):
        f.step(t_end - f.t)
        v, w = sched.at(t_end)
        assert (f.get("v_P_cmd"), f.get("omega_P_cmd")) == (v, w)
        assert (f.get("omega_rW"), f.get("omega_lW")) == platform.wheel_speeds(v, w, 0.105, 0.025)
    for limit in (0.0, 20.0):           # without and with the wheel-step limit (docs/model.md §6.6)
        g = single("platform_controller", parameters={"mode": "singularity_avoidance", "jump_count": 0,
                                                      "wheel_accel_max": limit}).init()
        rnd = random.Random(3)
        for _ in range(20):
            held = (g.get("omega_rW"), g.get("omega_lW"))
            inp = _inputs("platform_controller", rnd)
            g.step(0.01, **inp)
            want = avoidance.platform_twist(inp["theta_1"], inp["theta_2"], inp["dtheta_1"], inp["dtheta_2"],
                                            inp["v_P"], inp["omega_P"], 0.25, 0.15, math.pi / 6, 0.005, 0.01, 0.5,
                                            math.radians(5))
            want = platform.smooth_twist(*want, *held, limit * 0.01, 0.105, 0.025)
            assert (g.get("v_P_cmd"), g.get("omega_P_cmd")) == want
            assert max(abs(g.get("omega_rW") - held[0]), abs(g.get("omega_lW") - held[1])) <= limit * 0.01 + 1e-12 \
                or limit == 0.0


# --- two builds of the law code side by side in one process -------------------------------
def test_fmus_from_two_law_versions_run_side_by_side(tmp_path, fmus, single):
    laws = tmp_path / "laws"
    shutil.copytree(PACKAGE_DIR / "laws", laws)
    src = (laws / "tracking.py").read_text()
    changed = src.replace("return v_R * cos(e_3) + k_1 * e_1, v_R * e_2", "return 2.0 * (v_R * cos(e_3) + k_1 * e_1), v_R * e_2")
    assert changed != src
    (laws / "tracking.py").write_text(changed)
    variant, built = build_fmu("manipulator_controller", tmp_path / "variant", laws_dir=laws)
    assert built
    assert built_module(variant) != built_module(fmus["manipulator_controller"])
    a = single("manipulator_controller").init()
    b = Single(variant, name="variant")
    try:
        b.init()
        inp = dict(e_1=0.004, e_2=0.001, e_3=0.1, v_R=0.0075, omega_R=0.0, theta_1=1.0, theta_2=1.9,
                   theta_3=-1.1, v_P=0.0, omega_P=0.0)
        for _ in range(3):        # interleaved: each keeps its own code
            a.step(0.01, **inp)
            b.step(0.01, **inp)
            v_E = 0.0075 * math.cos(0.1) + 4.8 * 0.004
            assert a.get("v_E") == pytest.approx(v_E, rel=1e-15)
            assert b.get("v_E") == pytest.approx(2 * v_E, rel=1e-15)
    finally:
        b.close()


def test_interfaces_doc_is_generated_from_the_contract():
    from weldcosim.docs import DOC, interfaces_markdown
    assert DOC.read_text() == interfaces_markdown(), "run: python -m weldcosim.docs"
    for role in ROLES.values():
        for v in role.variables:
            assert f"| `{v.name}` |" in DOC.read_text()


def test_platform_watchdog_stops_oscillating_commands(single):
    # without the wheel-step limit, which keeps steps of 10 ms below jump_max (docs/model.md §6.6)
    f = single("platform_controller", parameters={"mode": "singularity_avoidance", "wheel_accel_max": 0.0}).init()
    th = dict(theta_1=1.0, theta_2=1.9, theta_3=-1.1)
    f.step(0.01, v_P=0.0, omega_P=0.0, **th)
    with pytest.raises(FMICallException):
        for k in range(10):                 # joint rates flipping sign every step
            f.step(0.01, v_P=0.0, omega_P=0.0, dtheta_1=0.5 * (-1) ** k, dtheta_2=0.0, **th)
    assert 3 <= k <= 5
    assert any("oscillate" in msg for _, msg in f.log)


def test_plant_runs_in_fmpy_simulate_fmu_with_input_signals(fmus):
    """fmpy's own simulation loop as the host: constant wheel speeds give the expected circle."""
    import numpy as np
    from fmpy import simulate_fmu
    signals = np.array([(0.0, 1.0, 0.6), (30.0, 1.0, 0.6)],
                       dtype=[("time", np.float64), ("omega_rW", np.float64), ("omega_lW", np.float64)])
    res = simulate_fmu(str(fmus["plant"]), stop_time=30.0, output_interval=0.05, input=signals,
                       start_values={"x_P0": 0.0, "y_P0": 0.0, "phi_P0": 0.0}, output=["x_P", "y_P", "phi_P"])
    b, r = 0.105, 0.025
    v, w = r * 1.6 / 2, r * 0.4 / (2 * b)
    radius = v / w
    assert np.hypot(res["x_P"], res["y_P"] - radius) == pytest.approx(np.full(len(res), radius), abs=1e-9)
    assert res["phi_P"][-1] == pytest.approx(w * 30.0, abs=1e-9)


def test_outputs_stay_readable_after_a_refused_step(single):
    f = single("sensor").init(x_E=0.28, y_E=0.4, phi_E=0.0)
    f.step(0.01, x_E=0.28, y_E=0.4, phi_E=0.0)
    s_R = f.get("s_R")
    with pytest.raises(FMICallException, match="discard"):
        f.step(0.01, x_E=0.9, y_E=0.4, phi_E=0.0)          # seam lost: refused
    assert f.get("s_R") == s_R                           # still at the last accepted time
    assert f.get("e_1") == pytest.approx(0.28 + 0.0075 * 0.01 - 0.9)    # and consistent with the inputs


def test_plant_refuses_a_step_beyond_a_joint_limit(single):
    """theta_1 starts at 55.58 deg (Table 2) with an upper limit of 56 deg: 0.1 rad/s crosses it in 0.07 s."""
    f = single("plant", parameters={"theta_1_max": math.radians(56.0)}).init(dtheta_1=0.1)
    for _ in range(7):
        f.step(0.01)
    with pytest.raises(FMICallException):
        f.step(0.01)
    assert any("joint 1 limit: theta_1 = 56.0" in msg and "theta_1_max" in msg for _, msg in f.log), f.log
