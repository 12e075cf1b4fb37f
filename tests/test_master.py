"""The co-simulation master: ordering, loops, schemes, recording, life cycle, errors."""
import math

import numpy as np
import pytest

from weldcosim.contract import DEFAULT_CONNECTIONS, ROLES
from weldcosim.master import Master, MasterError, SimulationError, System


def system(fmus, delayed=True, params=None):
    s = System()
    for role in ROLES:
        s.add(role, fmus[role], (params or {}).get(role))
    for a, av, b, bv, d in DEFAULT_CONNECTIONS:
        s.connect(f"{a}.{av}", f"{b}.{bv}", delayed=d and delayed)
    return s


def test_order_comes_from_model_structure(fmus):
    assert system(fmus).order() == ["plant", "sensor", "platform_controller", "manipulator_controller"]


def test_algebraic_loop_is_an_error_naming_the_cycle(fmus):
    with pytest.raises(MasterError) as exc:
        system(fmus, delayed=False).order()
    msg = str(exc.value)
    assert "algebraic loop" in msg
    assert "manipulator_controller.dtheta_" in msg and "platform_controller.v_P_cmd" in msg \
        or "platform_controller.omega_P_cmd" in msg
    assert "delayed" in msg


def test_connection_errors_name_the_variable(fmus):
    s = system(fmus)
    with pytest.raises(MasterError, match="did you mean 'x_E'"):
        s.connect("plant.x_e", "sensor.x_E")
    with pytest.raises(MasterError, match="is a input, expected output|expected output"):
        s.connect("sensor.x_E", "plant.omega_rW")
    with pytest.raises(MasterError, match="units differ"):
        s.connect("plant.theta_1", "sensor.x_E")
    with pytest.raises(MasterError, match="not found"):
        System().add("ghost", "nowhere/Ghost.fmu")
    with pytest.raises(MasterError, match="expected a Real"):
        s.instance("plant").set_parameter("b", "wide")
    with pytest.raises(MasterError, match="finite"):
        s.instance("plant").set_parameter("b", math.nan)


def test_records_a_subset_at_an_interval(fmus):
    m = Master(system(fmus), 0.01, outputs=["plant.x_E", "sensor.seam_end"], output_interval=0.05)
    df = m.run(1.0)
    assert list(df.columns) == ["time", "plant.x_E", "sensor.seam_end"]
    assert np.allclose(df["time"], np.arange(21) * 0.05)
    with pytest.raises(MasterError, match="multiple of the step"):
        Master(system(fmus), 0.01, output_interval=0.015)


def _e1(R, E):
    return (math.cos(E["plant.phi_E"]) * (R["sensor.x_R"] - E["plant.x_E"])
            + math.sin(E["plant.phi_E"]) * (R["sensor.y_R"] - E["plant.y_E"]))


def test_gauss_seidel_sees_this_step_and_jacobi_the_previous_one(fmus):
    gs = Master(system(fmus), 0.01).run(3.0)
    ja = Master(system(fmus), 0.01, scheme="jacobi").run(3.0)
    for k in (50, 100, 250):
        # Gauss-Seidel: the sensor steps after the plant and sees the torch pose of the same time
        assert gs.iloc[k]["sensor.e_1"] == pytest.approx(_e1(gs.iloc[k], gs.iloc[k]), abs=1e-12)
        # Jacobi: it sees the pose of the previous macro step
        assert ja.iloc[k]["sensor.e_1"] == pytest.approx(_e1(ja.iloc[k], ja.iloc[k - 1]), abs=1e-12)
        assert ja.iloc[k]["sensor.e_1"] != pytest.approx(_e1(ja.iloc[k], ja.iloc[k]), abs=1e-9)


def test_failure_mid_run_keeps_results_and_frees_everything(fmus):
    # a measuring range below the start error: the sensor refuses the first step
    s = system(fmus, params={"sensor": {"range_max": 0.004}})
    with pytest.raises(SimulationError) as exc:
        Master(s, 0.01, log=lambda *a: None).run(5.0)
    err = exc.value
    assert err.instance == "sensor" and "seam lost" in str(err) and "range_max" in str(err)
    assert err.results is not None and len(err.results) >= 1
    # the instances were freed: the same FMUs run again in this process
    df = Master(system(fmus), 0.01).run(0.5)
    assert len(df) == 51


def test_fmu_log_messages_reach_the_user_with_the_instance_name(fmus):
    got = []
    s = system(fmus, params={"platform_controller": {"mode": "bogus"}})
    with pytest.raises(SimulationError) as exc:
        Master(s, 0.01, log=lambda *rec: got.append(rec)).run(1.0)
    assert "parameter mode" in str(exc.value)
    assert any(inst == "platform_controller" and "parameter mode" in msg for inst, _, _, msg in got)


def test_step_and_scheme_are_checked(fmus):
    with pytest.raises(MasterError, match="step"):
        Master(system(fmus), 0.0)
    with pytest.raises(MasterError, match="scheme"):
        Master(system(fmus), 0.01, scheme="newton")
