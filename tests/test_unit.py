"""One FMU-unit interface: events and checkpoints on the fast path give what the C interface gives,
bit for bit; manipulators change inputs, observers ask to stop."""
import json

import numpy as np
import pytest

from weldcosim import scenario as sc
from weldcosim.checkpoint import checkpoint_state, load_checkpoint
from weldcosim.events import Event, Events
from weldcosim.inprocess import InProcessFMU
from weldcosim.master import Master, Observer, StopRequest
from weldcosim.observers import Manipulator
from weldcosim.resume import resume
from weldcosim.running import RunningFMU
from weldcosim.runner import run_scenario

EVENTS = [Event(0.5, "sensor.y_E", "bias", 0.002, 0.5),               # a lateral disturbance
          Event(1.2, "manipulator_controller.e_2", "set", 0.0, 0.2),  # a sensor dropout
          Event(1.5, "plant.omega_rW", "scale", 0.95),                 # a wheel slip, to the end
          Event(1.0, "sensor.x_E", "ramp", 0.001, 0.8),                # a growing bias, then held
          Event(1.6, "sensor.y_E", "bias", -0.001, 0.3)]               # a second event on one input


@pytest.fixture(autouse=True)
def _own_key(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))


class Kinds(Observer):
    def prepare(self, execution):
        self.kinds = {type(u) for u in execution.units}
        # the in-process unit is no stand-in for an fmpy object any more (no self.fmu = self)
        assert not any(hasattr(u, "fmu") for u in execution.units if isinstance(u, InProcessFMU))


def _scenario(stop=2.5):
    return sc.load(sc.SCENARIO_DIR / "straight.toml").with_overrides({"run.stop": stop, "run.step": 0.01})


def _events_run(fmu_dir, fmi_c, events):
    s = _scenario()
    ev, kinds = Events(events), Kinds()
    res = Master(s.system(fmu_dir), s.step, log=lambda *a: None, fmi_c=fmi_c).run(
        s.stop, observers=[kinds], manipulators=[ev])
    assert res.completed
    return res.data.to_numpy(), ev.applied, kinds.kinds


def test_events_on_the_fast_path_are_bit_identical_to_the_c_interface(fmu_dir):
    fast, fast_applied, kinds = _events_run(fmu_dir, False, EVENTS)
    slow, slow_applied, c_kinds = _events_run(fmu_dir, True, EVENTS)
    assert kinds == {InProcessFMU} and c_kinds == {RunningFMU}
    assert fast_applied == slow_applied and all(fast_applied.values())
    assert fast.shape == slow.shape and np.array_equal(fast, slow)      # exactly, every value
    base, _, _ = _events_run(fmu_dir, False, [])
    assert not np.array_equal(fast, base)                             # and the events did act
    assert np.array_equal(fast[:51], base[:51])                       # not before the first (0.5 s)


def test_a_scenario_with_events_runs_on_the_fast_path(tmp_path, fmu_dir):
    s = _scenario()
    data = dict(s.data, events=[{"at": 0.5, "input": "sensor.y_E", "action": "bias", "value": 0.002,
                                 "duration": 0.5}])
    s = sc.from_data(data, s.path, s.overrides)
    out = {}
    for fmi_c in (False, True):
        kinds = Kinds()
        res = run_scenario(s, tmp_path / str(fmi_c), fmu_dir=fmu_dir, figures=False, observers=[kinds],
                           fmi_c=fmi_c, log=lambda *a: None)
        assert kinds.kinds == ({RunningFMU} if fmi_c else {InProcessFMU})
        assert res.summary["events"][0]["steps"] == 50
        out[fmi_c] = (tmp_path / str(fmi_c) / "results.csv").read_bytes()
    assert out[False] == out[True]


def test_checkpoint_and_resume_on_the_fast_path_equal_the_c_interface_bit_for_bit(tmp_path, fmu_dir):
    s = _scenario(3.0)
    runs = {}
    for fmi_c in (False, True):
        kinds = Kinds()
        cp = tmp_path / f"cp_{fmi_c}.wcp"
        first = run_scenario(s, fmu_dir=fmu_dir, figures=False, log=lambda *a: None, checkpoint_every=1.0,
                             checkpoint=cp, fmi_c=fmi_c, observers=[kinds])
        assert first.completed and kinds.kinds == ({RunningFMU} if fmi_c else {InProcessFMU})
        assert load_checkpoint(cp)["step"] == 200
        runs[fmi_c] = first.data.to_numpy(), cp
    assert np.array_equal(runs[False][0], runs[True][0])
    # the FMU states the two paths saved are the same bytes
    a, b = load_checkpoint(runs[False][1]), load_checkpoint(runs[True][1])
    for u in a["units"]:
        assert np.array_equal(a["states"][u], b["states"][u])
        assert np.array_equal(a["out"][u], b["out"][u]) and np.array_equal(a["prev"][u], b["prev"][u])
    # resumed on the fast path (weldcosim resume), it equals the uninterrupted run
    again = resume(runs[False][1], tmp_path / "resumed", fmu_dir, figures=False)
    assert again.completed and np.array_equal(again.data.to_numpy(), runs[True][0])
    assert json.loads((tmp_path / "resumed" / "summary.json").read_text())["completed"] is True
    # and a fast-path checkpoint resumed through the C interface too
    for fmi_c in (True, False):
        kinds = Kinds()
        res = Master(s.system(fmu_dir), s.step, log=lambda *a: None, fmi_c=fmi_c).run(
            s.stop, observers=[kinds], initial_state=checkpoint_state(a))
        assert kinds.kinds == ({RunningFMU} if fmi_c else {InProcessFMU})
        assert res.completed and np.array_equal(res.data.to_numpy(), runs[False][0])


def test_a_checkpoint_of_another_run_is_refused_before_any_fmu_runs(tmp_path, fmu_dir):
    s = _scenario(2.0)
    cp = tmp_path / "cp.wcp"
    run_scenario(s, fmu_dir=fmu_dir, figures=False, log=lambda *a: None, checkpoint_every=1.0, checkpoint=cp)
    longer = _scenario(3.0)
    with pytest.raises(Exception, match="meta.n_steps: the run has 300 steps, the checkpoint's had 200"):
        Master(longer.system(fmu_dir), 0.01, log=lambda *a: None).run(
            3.0, initial_state=checkpoint_state(load_checkpoint(cp)))


class _StopAt(Observer):
    def __init__(self, step):
        self.step = step

    def stepped(self, execution, step, time):
        return StopRequest("the test") if step == self.step else None


@pytest.mark.parametrize("fmi_c", [False, True])
def test_an_observer_stops_a_run_by_returning_a_stop_request(fmu_dir, fmi_c):
    s = _scenario(1.0)
    res = Master(s.system(fmu_dir), s.step, log=lambda *a: None, fmi_c=fmi_c).run(s.stop, observers=[_StopAt(30)])
    assert res.status == "interrupted" and res.steps == 30
    assert res.reason == "interrupted by the test at t = 0.3 s"
    assert len(res.data) == 31 and res.data["time"].iloc[-1] == pytest.approx(0.3)


class _Hold(Manipulator):
    """Holds the plant's right wheel input at 0 from step 20 on: a manipulator of one's own."""

    def prepare(self, execution):
        self.unit = next(u for u in execution.units if u.name == "plant")
        self.j = next(j for j, c in enumerate(self.unit.in_conns) if c.dst_var == "omega_rW")
        self.seen = []

    def step_commencing(self, execution, step, time):
        self.seen.append(step)
        self.unit.set_input_modifiers([(self.j, lambda x: 0.0)] if step >= 20 else [])


@pytest.mark.parametrize("fmi_c", [False, True])
def test_a_manipulator_changes_an_input_before_each_step(fmu_dir, fmi_c):
    s = _scenario(0.5)
    hold = _Hold()
    master = Master(s.system(fmu_dir), s.step, log=lambda *a: None, fmi_c=fmi_c)
    res = master.run(s.stop, manipulators=[hold])
    base = master.run(s.stop)
    assert hold.seen == list(range(50))
    same = (res.data.to_numpy() == base.data.to_numpy()).all(axis=1)
    assert same[:21].all() and not same[-1]


def test_both_wrappers_offer_every_method_of_the_unit_interface():
    from weldcosim.unit import Unit
    wanted = {n for n in vars(Unit) if not n.startswith("_")}
    for cls in (RunningFMU, InProcessFMU):
        have = set(dir(cls))
        # the buffers and attributes set in __init__ are checked statically (mypy: Execution's units are Unit)
        methods = {n for n in wanted if callable(getattr(Unit, n, None))}
        assert len(methods) >= 24
        assert methods <= have, (cls, methods - have)
