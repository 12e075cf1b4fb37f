"""The in-process fast path for pythonfmu FMUs gives what the C interface gives, bit for bit."""
import textwrap

import pytest
from pythonfmu import FmuBuilder

from weldcosim import scenario
from weldcosim.build import build_fmu, built_module
from weldcosim.inprocess import InProcessFMU
from weldcosim.master import Execution, Master, Observer, System
from weldcosim.paths import PACKAGE_DIR
from weldcosim.running import RunningFMU
from weldcosim.runner import run_scenario

SHIPPED = sorted(p.stem for p in scenario.SCENARIO_DIR.glob("*.toml"))


class Kinds(Observer):
    """Which kind of unit drives each instance."""

    def prepare(self, execution):
        self.kinds = {u.name: type(u) for u in execution.units}


def _csv(name, tmp_path, fmu_dir, fmi_c, stop=None):
    s = scenario.load(scenario.SCENARIO_DIR / f"{name}.toml")
    if stop is not None:
        s = s.with_overrides({"run.stop": min(stop, s.stop)})
    kinds = Kinds()
    out = tmp_path / f"{name}_{'c' if fmi_c else 'py'}"
    res = run_scenario(s, out, fmu_dir=fmu_dir, figures=False, observers=[kinds], fmi_c=fmi_c,
                       log=lambda *a: None)
    return res, (out / "results.csv").read_bytes(), kinds.kinds


@pytest.mark.parametrize("name", ["paper_case1", "paper_case2"])     # every shipped one: the slow test below
def test_the_paper_cases_are_bit_identical_both_ways_over_their_first_seconds(name, tmp_path, fmu_dir):
    fast, fast_csv, kinds = _csv(name, tmp_path, fmu_dir, fmi_c=False, stop=5.0)
    slow, slow_csv, c_kinds = _csv(name, tmp_path, fmu_dir, fmi_c=True, stop=5.0)
    assert set(kinds.values()) == {InProcessFMU} and set(c_kinds.values()) == {RunningFMU}
    assert fast.run.status == slow.run.status and fast.run.steps == slow.run.steps > 0
    assert fast_csv == slow_csv


@pytest.mark.slow
@pytest.mark.parametrize("name", SHIPPED)
def test_every_shipped_scenario_is_bit_identical_both_ways(name, tmp_path, fmu_dir):
    # its first 30 s (every shipped seam to its end through the C interface would cost more than a
    # minute of CI; these 30 s hold the start transient and the paper cases' first curvature jump)
    fast, fast_csv, kinds = _csv(name, tmp_path, fmu_dir, fmi_c=False, stop=30.0)
    slow, slow_csv, c_kinds = _csv(name, tmp_path, fmu_dir, fmi_c=True, stop=30.0)
    assert set(kinds.values()) == {InProcessFMU} and set(c_kinds.values()) == {RunningFMU}
    assert fast.run.status == slow.run.status and fast.run.steps == slow.run.steps > 0
    assert fast_csv == slow_csv


def _system(fmus, params=None):
    from weldcosim.contract import DEFAULT_CONNECTIONS, ROLES
    s = System()
    for role in ROLES:
        s.add(role, fmus[role], (params or {}).get(role))
    for a, av, b, bv, d in DEFAULT_CONNECTIONS:
        s.connect(f"{a}.{av}", f"{b}.{bv}", delayed=d)
    return s


def test_a_refused_step_stops_both_ways_with_the_same_reason_and_rows(fmus):
    # a measuring range below the start error: the sensor refuses the first step (fmi2Discard)
    res = {c: Master(_system(fmus, {"sensor": {"range_max": 0.004}}), 0.01, log=lambda *a: None, fmi_c=c).run(2.0)
           for c in (False, True)}
    for r in res.values():
        assert r.status == "stopped" and r.instance == "sensor" and "seam lost" in r.reason
    assert res[False].reason == res[True].reason and res[False].steps == res[True].steps == 0
    assert res[False].data.equals(res[True].data)
    assert [m for m in res[False].messages] == [m for m in res[True].messages]


def test_a_bad_parameter_is_reported_the_same_both_ways(fmus):
    res = {c: Master(_system(fmus, {"platform_controller": {"mode": "bogus"}}), 0.01, log=lambda *a: None,
                     fmi_c=c).run(1.0) for c in (False, True)}
    assert not res[False].completed and "parameter mode" in res[False].reason
    assert res[False].reason.split(" (")[0] == res[True].reason.split(" (")[0]
    # the FMU's own message, then the host's fatal line (whose wording is the host's)
    fast_msgs = [m for m in res[False].messages if m[1] != "fatal"]
    assert fast_msgs == [m for m in res[True].messages if m[1] != "fatal"]
    assert any(m[1] == "fatal" for m in res[False].messages)


def _rewound(fmus, fmi_c):
    """Outputs of steps 11-15, then again after restoring every FMU's state of step 10."""
    master = Master(_system(fmus), 0.01, log=lambda *a: None, fmi_c=fmi_c)
    ex = Execution(master, 0.0, 1.0, [])
    try:
        ex.load()
        ex.instantiate()
        ex.initialize()
        step = master.scheme.stepper(ex.units)
        for k in range(10):
            step(0.01 * k, 0.01)
        saved = [u.serialize_state(u.get_state()) for u in ex.units]
        runs = []
        for _ in range(2):
            rows = []
            for k in range(10, 15):
                step(0.01 * k, 0.01)
                rows.append([list(u.out_np) for u in ex.units])
            runs.append(rows)
            for u, blob in zip(ex.units, saved):
                u.set_state(u.deserialize_state(blob))
        return runs
    finally:
        ex.finish()


def test_fmu_state_restores_a_step_in_process_as_through_the_c_interface(fmus):
    fast, c = _rewound(fmus, False), _rewound(fmus, True)
    assert fast[0] == fast[1] and c[0] == c[1]
    assert fast == c


TOY = '''
from pythonfmu import Fmi2Slave, Fmi2Causality, Fmi2Variability, Fmi2Initial, Real


class Boom(Fmi2Slave):
    """y = t; raises in the third step."""

    def __init__(self, **kw):
        super().__init__(**kw)
        self.y = 0.0
        self.register_variable(Real("y", causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                                    initial=Fmi2Initial.exact, start=0.0))

    def do_step(self, t, h):
        self.log(f"step at {t:.2f}")
        if t > 0.015:
            raise RuntimeError("boom")
        self.y = t + h
        return True
'''


def test_an_exception_in_the_slave_is_fatal_both_ways(tmp_path):
    script = tmp_path / "boom_toy_fmu.py"
    script.write_text(textwrap.dedent(TOY))
    path = FmuBuilder.build_FMU(script, dest=tmp_path, needsExecutionTool=False)
    res = {}
    for c in (False, True):
        s = System()
        s.add("boom", path)
        res[c] = Master(s, 0.01, log=lambda *a: None, fmi_c=c).run(0.05)
    for r in res.values():
        assert r.status == "stopped" and r.instance == "boom" and "returned fatal" in r.reason
        assert r.steps == 2 and list(r.data["boom.y"]) == [0.0, 0.01, 0.02]
    assert [m for m in res[False].messages if m[1] == "ok"] == [m for m in res[True].messages if m[1] == "ok"]
    assert "boom" in res[False].messages[-1][3]      # the fast path names the exception


def test_two_builds_of_one_role_run_side_by_side_in_process(tmp_path, fmus):
    laws = tmp_path / "laws"
    import shutil
    shutil.copytree(PACKAGE_DIR / "laws", laws)
    src = (laws / "tracking.py").read_text()
    changed = src.replace("return v_R * cos(e_3) + k_1 * e_1, v_R * e_2", "return 2.0 * (v_R * cos(e_3) + k_1 * e_1), v_R * e_2")
    assert changed != src
    (laws / "tracking.py").write_text(changed)
    variant, _ = build_fmu("manipulator_controller", tmp_path / "variant", laws_dir=laws)
    assert built_module(variant) != built_module(fmus["manipulator_controller"])
    s = _system(fmus)
    s.add("variant", variant)
    for v in ("e_1", "e_2", "e_3", "v_R", "omega_R"):
        s.connect(f"sensor.{v}", f"variant.{v}")
    for v in ("theta_1", "theta_2", "theta_3", "v_P", "omega_P"):
        s.connect(f"plant.{v}", f"variant.{v}")
    kinds = Kinds()
    df = Master(s, 0.01, log=lambda *a: None).run(0.5, observers=[kinds]).raise_for_status().data
    assert kinds.kinds["variant"] is InProcessFMU and kinds.kinds["manipulator_controller"] is InProcessFMU
    one, two = df["manipulator_controller.v_E"].iloc[1:], df["variant.v_E"].iloc[1:]
    assert (two - 2 * one).abs().max() < 1e-12 and one.abs().min() > 0


def _not_pythonfmu(src, dst):
    """A copy of ``src`` whose model description names another tool: the master takes its C interface."""
    import zipfile
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                data = data.replace(b'generationTool="PythonFMU', b'generationTool="Other')
            zout.writestr(item, data)
    return dst


@pytest.mark.parametrize("scheme", ["gauss-seidel", "jacobi"])
def test_in_process_and_c_interface_units_mix_in_one_run(fmus, tmp_path, scheme):
    mixed = dict(fmus, plant=_not_pythonfmu(fmus["plant"], tmp_path / "Plant.fmu"))
    kinds = Kinds()
    a = Master(_system(mixed), 0.01, scheme=scheme, log=lambda *a: None).run(2.0, observers=[kinds])
    assert kinds.kinds["plant"] is RunningFMU and kinds.kinds["sensor"] is InProcessFMU
    b = Master(_system(fmus), 0.01, scheme=scheme, log=lambda *a: None, fmi_c=True).run(2.0)
    assert a.completed and b.completed and a.data.equals(b.data)


def _kinds_of_io(fmus, fmi_c=False):
    """Which in-process units set their inputs and read their outputs in one call each."""
    class Bulk(Observer):
        def started(self, execution):
            self.bulk = {u.name: u._bulk_get is not None for u in execution.units}
    o = Bulk()
    Master(_system(fmus), 0.01, log=lambda *a: None, fmi_c=fmi_c).run(0.02, observers=[o]).raise_for_status()
    return o.bulk


def test_kit_components_exchange_in_one_call_each_and_plain_slaves_variable_by_variable(fmus):
    from components.plant import Plant
    assert set(_kinds_of_io(fmus).values()) == {True}
    p = Plant(instance_name="p")
    set_inputs, get_outputs = p._bulk_io(["omega_rW", "dtheta_2"], ["x_E", "det_J"])
    by_name = {v.name: v for v in p.vars.values()}
    set_inputs([0.5, -0.25])
    assert (p.omega_rW, p.dtheta_2, p._stale) == (0.5, -0.25, True)
    assert get_outputs() == (by_name["x_E"].getter(), by_name["det_J"].getter()) and not p._stale
    # a variable whose setter is not the kit's (a subclass changed it), or a property: one by one
    by_name["dtheta_2"].setter = lambda value: None
    assert p._bulk_io(["dtheta_2"], []) is None and p._bulk_io(["omega_rW"], ["x_E"]) is not None

    class Guarded(Plant):
        omega_rW = property(lambda self: 0.0, lambda self, v: None)
    assert Guarded(instance_name="g")._bulk_io(["omega_rW"], []) is None


class _Fused(Observer):
    """Whether each in-process unit steps in one call (InProcessFMU.cycle); ``off`` makes it take the three."""

    def __init__(self, off=False):
        self.off = off

    def started(self, execution):
        self.fused = {u.name: u._fused is not None for u in execution.units}
        if self.off:
            for u in execution.units:
                u._fused = None


@pytest.mark.parametrize("scheme", ["gauss-seidel", "jacobi"])
def test_kit_units_step_in_one_call_and_give_what_the_three_calls_give(fmus, scheme):
    runs = {}
    for off in (False, True):
        o = _Fused(off)
        res = Master(_system(fmus), 0.01, scheme=scheme, log=lambda *a: None).run(3.0, observers=[o])
        assert res.completed
        runs[off] = (o.fused, res.data, res.messages)
    assert set(runs[False][0].values()) == {True}
    assert runs[False][1].equals(runs[True][1]) and runs[False][2] == runs[True][2]


def test_the_kits_one_call_step_sets_steps_and_reads_or_refuses():
    from components.plant import Plant
    p = Plant(instance_name="p")
    p.setup_experiment(0.0)
    p.exit_initialization_mode()
    cycle = p._bulk_step(["omega_rW", "omega_lW"], ["x_P", "theta_2"])
    by_name = {v.name: v for v in p.vars.values()}
    out = cycle([2.0, 1.0], 0.0, 0.01)
    assert (p.omega_rW, p.omega_lW) == (2.0, 1.0) and p._time == 0.01
    assert out == (by_name["x_P"].getter(), by_name["theta_2"].getter()) and out[0] != p.x_P0
    before = (p.x_P, p._time)
    assert cycle([float("nan"), 1.0], 0.01, 0.01) is None      # a non-finite input: the step is refused
    assert (p.x_P, p._time) == before
    by_name["omega_rW"].setter = lambda value: None            # not the kit's setter: no one-call step
    assert p._bulk_step(["omega_rW"], []) is None


def test_the_kits_vouched_step_skips_the_input_check_only_and_returns_the_outputs_it_checked():
    from components.plant import Plant
    runs = []
    for vouched in (False, True):
        p = Plant(instance_name="p")
        p.setup_experiment(0.0)
        p.exit_initialization_mode()
        outs = list(p._outputs)
        cycle = (p._vouched_step if vouched else p._bulk_step)(["omega_rW", "omega_lW"], outs)
        runs.append([cycle([2.0, 1.0 + 0.1 * k], 0.01 * k, 0.01) for k in range(5)])
        by_name = {v.name: v for v in p.vars.values()}
        assert runs[-1][-1] == tuple(by_name[n].getter() for n in outs)
        if vouched:
            # only for every Real output in the contract's order: those the step checks
            assert p._vouched_step(["omega_rW"], outs[:2]) is None
            assert p._vouched_step([], outs) is not None
            # an output that became NaN is still refused, and the FMU stays where it was
            before = (p.x_P, p._time)
            p.l_1 = float("nan")                 # set behind the kit: compute_outputs sees it
            assert cycle([2.0, 1.0], p._time, 0.01) is None and (p.x_P, p._time) == before
        else:
            # a host that cannot vouch (ecos, libcosim, the C interface) still has a NaN input refused
            assert cycle([float("nan"), 1.0], p._time, 0.01) is None
            assert not p.do_step(p._time, 0.01) and p.omega_rW != p.omega_rW
    assert runs[0] == runs[1]



def test_the_kits_vouched_step_gives_floats_as_fmi2getreal_would_and_says_so():
    import numpy as np
    from components.plant import Plant

    class NumpyPlant(Plant):           # a component whose outputs are numpy scalars
        def compute_outputs(self, t):
            super().compute_outputs(t)
            self.x_E, self.det_J = np.float32(self.x_E), np.float64(self.det_J)

    p = NumpyPlant(instance_name="p")
    p.setup_experiment(0.0)
    p.exit_initialization_mode()
    cycle = p._vouched_step(["omega_rW", "omega_lW"], list(p._outputs))
    assert cycle.floats is True              # the host keeps the tuple as it is (inprocess: cycler)
    out = cycle([2.0, 1.0], 0.0, 0.01)
    assert {type(v) for v in out} == {float}
    assert out[p._outputs.index("x_E")] == float(np.float32(p.x_E))
    q = Plant(instance_name="q")             # floats already: the very objects the component set
    q.setup_experiment(0.0)
    q.exit_initialization_mode()
    out = q._vouched_step(["omega_rW", "omega_lW"], list(q._outputs))([2.0, 1.0], 0.0, 0.01)
    assert out[q._outputs.index("x_E")] is q.x_E

class _Vouched(Observer):
    def started(self, execution):
        self.vouched = {u.name: getattr(u, "_vouched", None) for u in execution.units}


class _OlderKit(Observer):
    """Each unit's vouched step as an older kit's (``older``): without ``floats``, its outputs not converted."""

    def __init__(self, older=True):
        self.older = older

    def started(self, execution):
        self.units = list(execution.units)
        for u in self.units:
            step = u._fused
            if self.older:
                u._fused = lambda vals, t, h, step=step: step(vals, t, h)
        self.kinds = set()

    def stepped(self, execution, step, t):
        self.kinds |= {type(u.out_vals) for u in self.units}


def test_an_older_kits_vouched_step_is_converted_by_the_host_with_the_same_rows(fmus):
    o = _OlderKit()
    old = Master(_system(fmus), 0.01, log=lambda *a: None).run(0.5, observers=[o]).raise_for_status().data
    n = _OlderKit(older=False)
    new = Master(_system(fmus), 0.01, log=lambda *a: None).run(0.5, observers=[n]).raise_for_status().data
    assert o.kinds == {list}                  # converted: a list of floats per step, as before
    assert n.kinds == {tuple}                 # the kit's own tuple, no copy
    assert old.to_numpy().tobytes() == new.to_numpy().tobytes()


def test_in_process_units_vouch_only_for_inputs_from_in_process_units(fmus, tmp_path):
    o = _Vouched()
    assert Master(_system(fmus), 0.01, log=lambda *a: None).run(0.5, observers=[o]).completed
    assert set(o.vouched.values()) == {True}
    # the plant through the C interface: its outputs are checked after the macro step, so the units
    # reading them check their inputs themselves; the plant's input comes from in-process units
    mixed = dict(fmus, plant=_not_pythonfmu(fmus["plant"], tmp_path / "Plant.fmu"))
    o = _Vouched()
    a = Master(_system(mixed), 0.01, log=lambda *a: None).run(0.5, observers=[o])
    assert a.completed and o.vouched == {"plant": None, "sensor": False, "manipulator_controller": False,
                                         "platform_controller": False}


def test_the_manipulator_controllers_share_the_held_steps_memory():
    from components.kanayama_controller import KanayamaController
    from components.manipulator_controller import ManipulatorController
    from weldcosim.fmu import TrackingController
    for cls in (ManipulatorController, KanayamaController):
        c = cls(instance_name="m")
        assert isinstance(c, TrackingController) and "advance" not in vars(cls) and "check_step" not in vars(cls)
        c.setup_experiment(0.0, None, None)
        c.exit_initialization_mode()
        var = {v.name: v for v in c.vars.values()}
        var["e_2"].setter(0.001)
        assert c.do_step(0.0, 0.01) and c.do_step(0.01, 0.01)
        # the second step held what the first doStep put out, for the platform twist it was fed
        rates = tuple(var[f"dtheta_{i}"].getter() for i in (1, 2, 3))
        assert c._out[0] == rates and c._hold == 0.01 and len(c._past) == 2
        var["e_2"].setter(0.002)
        read_between = tuple(var[f"dtheta_{i}"].getter() for i in (1, 2, 3))     # a host reads, no step
        assert read_between != rates
        assert c.do_step(0.02, 0.01) and c._past[0][0] == rates


def test_the_recorders_rows_are_bit_identical_both_ways_every_step(fmus):
    # in-process rows are packed in one call, C-interface rows written through the sampler: the same doubles
    outputs = ["plant.x_E", "sensor.seam_end", "sensor.e_2", "manipulator_controller.dtheta_1"]
    res = {c: Master(_system(fmus), 0.01, log=lambda *a: None, fmi_c=c).run(0.5) for c in (False, True)}
    sub = {c: Master(_system(fmus), 0.01, outputs=outputs, log=lambda *a: None, fmi_c=c).run(0.5)
           for c in (False, True)}
    for r in (res, sub):
        a, b = r[False].raise_for_status().data, r[True].raise_for_status().data
        assert len(a) == 51 and list(a.columns) == list(b.columns)
        assert a.to_numpy().tobytes() == b.to_numpy().tobytes()
    assert list(sub[False].data.columns) == ["time", *(o for o in outputs if o != "sensor.seam_end"),
                                             "sensor.seam_end"]          # Boolean and Integer outputs last
    assert sub[False].data["sensor.seam_end"].isin([0.0, 1.0]).all()


def test_a_recorder_run_again_at_another_interval_keeps_its_rows(fmus):
    # every step, the recorder's stepped is one bound call; run again every 5 steps, the method's rule again
    from weldcosim.observers import Recorder
    rec = Recorder()
    for every, rows in ((1, 31), (5, 7)):
        rec.interval = every * 0.01
        Master(_system(fmus), 0.01, log=lambda *a: None, record=False).run(0.3, observers=[rec]).raise_for_status()
        want = Master(_system(fmus), 0.01, output_interval=every * 0.01, log=lambda *a: None).run(0.3).data
        got = rec.frame()
        assert len(got) == rows and got.to_numpy().tobytes() == want.to_numpy().tobytes()
    assert "stepped" not in vars(rec)       # every 5 steps: the class's stepped (step % every)
    n = rec.rows
    rec.stepped(None, 3, 0.03)               # not a multiple of 5, nor the last step: no row
    assert rec.rows == n


def test_a_modifier_set_between_steps_takes_the_three_calls_and_gives_the_c_interfaces_rows(fmus):
    # the stepper's function (cycler) checks for modifiers every step: from step 10 on, omega_rW halved
    from weldcosim.observers import Manipulator

    class Halve(Manipulator):
        do_steps = 0

        def step_commencing(self, execution, step, time):
            if step == 10:
                for u in execution.units:
                    if u.name == "plant":
                        j = [c.dst_var for c in u.in_conns].index("omega_rW")
                        u.set_input_modifiers([(j, lambda x: 0.5 * x)])
                        if isinstance(u, InProcessFMU):       # count the slave's do_step calls from now on
                            do_step = u.slave.do_step

                            def counted(t, h):
                                self.do_steps += 1
                                return do_step(t, h)
                            u.slave.do_step = counted
    halves = {c: Halve() for c in (False, True)}
    rows = {c: Master(_system(fmus), 0.01, log=lambda *a: None, fmi_c=c).run(0.3, manipulators=[halves[c]])
            .raise_for_status().data for c in (False, True)}
    assert halves[False].do_steps == 20          # steps 10 to 29 through exchange, step (do_step), pull
    plain = Master(_system(fmus), 0.01, log=lambda *a: None).run(0.3).raise_for_status().data
    assert rows[False].to_numpy().tobytes() == rows[True].to_numpy().tobytes()
    assert rows[False].iloc[:11].equals(plain.iloc[:11]) and not rows[False].iloc[12:].equals(plain.iloc[12:])


def test_the_gatherer_and_the_kits_assigner_give_what_the_loops_they_replace_gave():
    # the host's inputs in one generated expression, the kit's inputs set by one unpacking assignment
    from types import SimpleNamespace

    from weldcosim.fmucore import _assigner, _attrs, _reader
    from weldcosim.inprocess import gatherer
    a, b = SimpleNamespace(out_vals=(1.0, 2.0, 3.0)), SimpleNamespace(prev_vals=[4.0, 5.0])
    gather = gatherer([(a, "out_vals", [2, 0]), (b, "prev_vals", [1])])
    assert gather() == (3.0, 1.0, 5.0)
    a.out_vals = (7.0, 8.0, 9.0)                 # replaced after a step: read anew
    assert gather() == (9.0, 7.0, 5.0) and gatherer([])() == ()
    whole = gatherer([(a, "out_vals", None), (b, "prev_vals", [0])], [lambda: (True,)])   # a recorder's row
    assert whole() == (7.0, 8.0, 9.0, 4.0, True)
    passed = gatherer([(a, "out_vals", None), (b, "prev_vals", [0])], [lambda: (True,)], into=lambda *v: v)
    assert passed("buf", 3) == ("buf", 3, 7.0, 8.0, 9.0, 4.0, True)     # a recorder's row, packed at once
    with pytest.raises(ValueError, match="not attribute names"):
        gatherer([(a, "out vals", [0])])
    obj = SimpleNamespace(x=0.0, y=0.0, z=0.0)
    _assigner(("z", "x"))(obj, (1.5, 2.5))
    assert (obj.x, obj.y, obj.z) == (2.5, 0.0, 1.5)
    with pytest.raises(ValueError):
        _assigner(("x", "y"))(obj, (1.0,))       # a short input list is refused, not half applied
    weird = SimpleNamespace()
    _assigner(("not-a-name", "class"))(weird, (1, 2))     # not identifiers: the dict update
    assert vars(weird) == {"not-a-name": 1, "class": 2}
    # the kit's reads: generated for identifiers, attrgetter otherwise; the same tuples
    assert _reader(("z", "x"))(obj) == (1.5, 2.5) and _reader(("y",))(obj) == (0.0,) and _reader(())(obj) == ()
    assert _reader(("class", "not-a-name"))(weird) == (2, 1) and _reader(("class",))(weird) == (2,)
    assert (_attrs(("x", "y"), "read"), _attrs((), "read"), _attrs(("x", "not-a-name"), "read")) == (
        "(self.x, self.y,)", "()", "read(self)")                 # the checked step's reads, written out
