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
    # the cycle runs through a joint rate one way and a commanded platform twist the other
    assert "manipulator_controller.dtheta_" in msg
    assert "platform_controller.v_P_cmd" in msg or "platform_controller.omega_P_cmd" in msg
    assert "delayed" in msg


def test_connection_errors_name_the_variable(fmus):
    s = system(fmus)
    with pytest.raises(MasterError, match="did you mean 'x_E'"):
        s.connect("plant.x_e", "sensor.x_E")
    with pytest.raises(MasterError, match=r"sensor\.x_E is an input, expected output$"):
        s.connect("sensor.x_E", "plant.omega_rW")
    with pytest.raises(MasterError, match="units differ"):
        s.connect("plant.theta_1", "sensor.x_E")
    with pytest.raises(MasterError, match="not found"):
        System().add("ghost", "nowhere/Ghost.fmu")
    with pytest.raises(MasterError, match=r"plant\.b: expected a number \[m\], found 'wide'"):
        s.instance("plant").set_parameter("b", "wide")
    with pytest.raises(MasterError, match="finite"):
        s.instance("plant").set_parameter("b", math.nan)


def test_records_a_subset_at_an_interval(fmus):
    m = Master(system(fmus), 0.01, outputs=["plant.x_E", "sensor.seam_end"], output_interval=0.05)
    df = m.run(1.0).raise_for_status().data
    assert list(df.columns) == ["time", "plant.x_E", "sensor.seam_end"]
    assert np.allclose(df["time"], np.arange(21) * 0.05)
    with pytest.raises(MasterError, match="multiple of the step"):
        Master(system(fmus), 0.01, output_interval=0.015)


def _e1(R, E):
    return (math.cos(E["plant.phi_E"]) * (R["sensor.x_R"] - E["plant.x_E"])
            + math.sin(E["plant.phi_E"]) * (R["sensor.y_R"] - E["plant.y_E"]))


def test_gauss_seidel_sees_this_step_and_jacobi_the_previous_one(fmus):
    gs = Master(system(fmus), 0.01).run(3.0).raise_for_status().data
    ja = Master(system(fmus), 0.01, scheme="jacobi").run(3.0).raise_for_status().data
    for k in (50, 100, 250):
        # Gauss-Seidel: the sensor steps after the plant and sees the torch pose of the same time
        assert gs.iloc[k]["sensor.e_1"] == pytest.approx(_e1(gs.iloc[k], gs.iloc[k]), abs=1e-12)
        # Jacobi: it sees the pose of the previous macro step
        assert ja.iloc[k]["sensor.e_1"] == pytest.approx(_e1(ja.iloc[k], ja.iloc[k - 1]), abs=1e-12)
        assert ja.iloc[k]["sensor.e_1"] != pytest.approx(_e1(ja.iloc[k], ja.iloc[k]), abs=1e-9)


def test_failure_mid_run_keeps_results_and_frees_everything(fmus):
    # a measuring range below the start error: the sensor refuses the first step
    s = system(fmus, params={"sensor": {"range_max": 0.004}})
    res = Master(s, 0.01, log=lambda *a: None).run(5.0)
    assert res.status == "stopped" and not res.completed
    assert res.instance == "sensor" and "seam lost" in res.reason and "range_max" in res.reason
    assert res.time == pytest.approx(0.01) and res.steps == 0
    assert res.data is not None and len(res.data) == 1      # the start row
    with pytest.raises(SimulationError, match="seam lost") as exc:
        res.raise_for_status()
    assert exc.value.instance == "sensor" and exc.value.results is res.data
    # the instances were freed: the same FMUs run again in this process
    df = Master(system(fmus), 0.01).run(0.5).raise_for_status().data
    assert len(df) == 51


def test_fmu_log_messages_reach_the_user_with_the_instance_name(fmus):
    got = []
    s = system(fmus, params={"platform_controller": {"mode": "bogus"}})
    res = Master(s, 0.01, log=lambda *rec: got.append(rec)).run(1.0)
    assert not res.completed and "parameter mode" in res.reason
    assert any(inst == "platform_controller" and "parameter mode" in msg for inst, _, _, msg in got)


def test_step_and_scheme_are_checked(fmus):
    with pytest.raises(MasterError, match="step"):
        Master(system(fmus), 0.0)
    with pytest.raises(MasterError, match="scheme"):
        Master(system(fmus), 0.01, scheme="newton")


def test_a_run_reports_its_phases_and_observers_see_every_step(fmus):
    from weldcosim.observers import Observer

    class Count(Observer):
        def __init__(self):
            self.calls = []

        def prepare(self, execution):
            self.calls.append(("prepare", execution.n_steps))

        def started(self, execution):
            self.calls.append(("started", execution.start_time))

        def stepped(self, execution, step, time):
            self.calls.append(("stepped", step, time))

        def finished(self, execution, result):
            self.calls.append(("finished", result.status))

    seen = Count()
    res = Master(system(fmus), 0.01, record=False).run(0.05, observers=[seen])
    assert res.completed and res.data is None and res.steps == 5
    assert seen.calls[:2] == [("prepare", 5), ("started", 0.0)]
    assert [c[1] for c in seen.calls[2:7]] == [1, 2, 3, 4, 5]
    assert seen.calls[6][2] == pytest.approx(0.05) and seen.calls[-1] == ("finished", "completed")
    t = res.timings
    assert t.total >= t.instantiate + t.initialize + t.loop > 0


def test_an_observer_is_called_on_the_steps_it_asks_for_and_the_last_in_the_observers_order(fmus):
    from weldcosim.observers import Observer, StopRequest
    calls = []

    class Every(Observer):
        def __init__(self, name, every, stop_at=None):
            self.name, self.stepped_every, self.stop_at = name, every, stop_at

        def stepped(self, execution, step, time):
            calls.append((self.name, step))
            return StopRequest(self.name) if step == self.stop_at else None

    res = Master(system(fmus), 0.01, record=False).run(0.11, observers=[Every("a", 4), Every("b", 1), Every("c", 3)])
    assert res.completed and res.steps == 11
    # every 4th, every step, every 3rd, and all after the last step, each step's in the observers' order
    assert calls == [("b", 1), ("b", 2), ("b", 3), ("c", 3), ("a", 4), ("b", 4), ("b", 5), ("b", 6), ("c", 6),
                     ("b", 7), ("a", 8), ("b", 8), ("b", 9), ("c", 9), ("b", 10), ("a", 11), ("b", 11), ("c", 11)]
    # a stop request from an observer called every few steps ends the run there
    calls.clear()
    res = Master(system(fmus), 0.01, record=False).run(0.2, observers=[Every("a", 5, stop_at=10)])
    assert res.status == "interrupted" and res.steps == 10 and calls == [("a", 5), ("a", 10)]
    for bad in (0, 2.5, True):
        with pytest.raises(MasterError, match=r"Every.stepped_every: expected a positive integer"):
            Master(system(fmus), 0.01, record=False).run(0.05, observers=[Every("x", bad)])


def test_schemes_are_objects_with_an_order_and_a_delay_rule(fmus):
    from weldcosim.schemes import GaussSeidel, Jacobi, scheme
    s = system(fmus)
    assert scheme("jacobi").order(s) == list(ROLES)
    assert GaussSeidel().order(s) == s.order()
    delayed = next(c for c in s.connections if c.delayed)
    direct = next(c for c in s.connections if not c.delayed)
    assert GaussSeidel().reads_previous(delayed) and not GaussSeidel().reads_previous(direct)
    assert Jacobi().reads_previous(direct)
    # a scheme object runs like its name
    a = Master(system(fmus), 0.01, scheme=Jacobi()).run(0.3).raise_for_status().data
    b = Master(system(fmus), 0.01, scheme="jacobi").run(0.3).raise_for_status().data
    assert a.equals(b)
