"""Faults and events: each takes effect at its step and nowhere else."""
import numpy as np
import pytest

from weldcosim import scenario as sc
from weldcosim.events import Event, Events
from weldcosim.master import Master, MasterError


def _scenario(**over):
    s = sc.load(sc.SCENARIO_DIR / "straight.toml")
    return s.with_overrides({"run.stop": 3.0, "run.step": 0.01, **over})


def _run(fmu_dir, events):
    s = _scenario()
    ev = Events(events)
    res = Master(s.system(fmu_dir), s.step, log=lambda *a: None, fmi_c=True).run(s.stop, observers=[ev])
    assert res.completed
    return res.data, ev


def test_a_bias_acts_on_its_steps_only(fmu_dir):
    base, _ = _run(fmu_dir, [])
    df, ev = _run(fmu_dir, [Event(1.0, "sensor.y_E", "bias", 0.002, 0.5)])
    assert ev.applied[0] == list(range(100, 150))           # the steps from 1.00 s to 1.49 s
    t = df["time"].to_numpy()
    same = (df.to_numpy() == base.to_numpy()).all(axis=1)
    assert same[t <= 1.0 + 1e-9].all()                       # bit for bit before the event
    assert not same[np.searchsorted(t, 1.01 - 1e-9)]          # and the first affected step differs
    # the plant steps first, unchanged; the sensor sees the torch 2 mm further in y, so its
    # e = Rot(-phi_E)(R - E) moves by -2 mm cos(phi_E) across the welding direction
    k = np.searchsorted(t, 1.01 - 1e-9)
    assert df["plant.y_E"].iloc[k] == base["plant.y_E"].iloc[k]
    jump = df["sensor.e_2"].iloc[k] - base["sensor.e_2"].iloc[k]
    assert jump == pytest.approx(-0.002 * np.cos(df["plant.phi_E"].iloc[k]), rel=1e-6)


def test_set_scale_and_ramp_values_per_step():
    h = 0.01
    ramp = Event(1.0, "x.u", "ramp", 2.0, 1.0)
    assert ramp.factor(0.99, h) is None and ramp.factor(1.0, h) == 0.0
    assert ramp.factor(1.5, h) == pytest.approx(1.0) and ramp.factor(5.0, h) == 2.0
    dropout = Event(2.0, "x.u", "set", 0.0, 0.3)
    assert [dropout.factor(t, h) for t in (1.99, 2.0, 2.29, 2.3)] == [None, 0.0, 0.0, None]


def test_a_sensor_dropout_and_a_wheel_slip_change_the_run_from_their_time(fmu_dir):
    base, _ = _run(fmu_dir, [])
    df, ev = _run(fmu_dir, [Event(2.0, "manipulator_controller.e_2", "set", 0.0, 0.2),
                            Event(2.5, "plant.omega_rW", "scale", 0.95)])
    assert ev.applied[0] == list(range(200, 220)) and ev.applied[1] == list(range(250, 300))
    t = df["time"].to_numpy()
    same = (df.to_numpy() == base.to_numpy()).all(axis=1)
    assert same[t <= 2.0 + 1e-9].all() and not same[-1]


@pytest.mark.parametrize("event, message", [
    (Event(1.0, "nobody.u", "set", 0.0), "no instance 'nobody'"),
    (Event(1.0, "sensor.range_max", "set", 0.0), "expected a Real input of sensor"),
    (Event(1.0, "sensor.e_2", "bias", 0.0), "expected a Real input of sensor, found a Real output"),
])
def test_an_event_on_something_other_than_an_input_is_refused(fmu_dir, event, message):
    s = _scenario()
    with pytest.raises(MasterError, match=message):
        Master(s.system(fmu_dir), s.step, log=lambda *a: None, fmi_c=True).run(s.stop, observers=[Events([event])])


@pytest.mark.parametrize("table, key", [
    ({"at": 1.0, "input": "sensor.y_E", "action": "shove", "value": 1.0}, "action"),
    ({"at": 1.0, "input": "sensor.y_E", "action": "ramp", "value": 1.0}, "duration"),
    ({"at": -1.0, "input": "sensor.y_E", "action": "set", "value": 1.0}, "at"),
    ({"at": 1.0, "input": "y_E", "action": "set", "value": 1.0}, "input"),
    ({"at": 99.0, "input": "sensor.y_E", "action": "set", "value": 1.0}, "events\\[0\\].at"),
])
def test_bad_events_in_a_scenario_name_the_key(table, key):
    s = sc.load(sc.SCENARIO_DIR / "straight.toml")
    data = dict(s.data, events=[table], run={"stop": 10.0})
    with pytest.raises(sc.ScenarioError, match=key):
        sc.from_data(data, s.path)
