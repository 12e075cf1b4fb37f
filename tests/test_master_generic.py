"""The master is domain-agnostic: two toy FMUs, Real and Boolean signals,
feedthrough ordering and delayed connections."""
import textwrap

import pytest
from pythonfmu import FmuBuilder

from weldcosim.master import Master, MasterError, System

SOURCE = '''
from pythonfmu import Fmi2Slave, Fmi2Causality, Fmi2Variability, Fmi2Initial, Real, Boolean


class ToySource(Fmi2Slave):
    """Outputs y = end time of the last step and flag = the parity of the step count."""

    def __init__(self, **kw):
        super().__init__(**kw)
        self.y, self.flag, self.n = 0.0, False, 0
        self.register_variable(Real("y", causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                                    initial=Fmi2Initial.exact, start=0.0))
        self.register_variable(Boolean("flag", causality=Fmi2Causality.output,
                                       variability=Fmi2Variability.discrete, initial=Fmi2Initial.exact, start=False))

    def do_step(self, t, h):
        self.n += 1
        self.y, self.flag = t + h, self.n % 2 == 1
        return True
'''

SINK = '''
from pythonfmu import Fmi2Slave, Fmi2Causality, Fmi2Variability, Fmi2Initial, Real, Boolean


class ToySink(Fmi2Slave):
    """Copies its inputs to its outputs within the step (direct feedthrough)."""

    def __init__(self, **kw):
        super().__init__(**kw)
        self.u, self.b, self.u_copy, self.b_copy = 0.0, False, 0.0, False
        self.register_variable(Real("u", causality=Fmi2Causality.input, variability=Fmi2Variability.continuous,
                                    start=0.0))
        self.register_variable(Boolean("b", causality=Fmi2Causality.input, variability=Fmi2Variability.discrete,
                                       start=False))
        self.register_variable(Real("u_copy", causality=Fmi2Causality.output,
                                    variability=Fmi2Variability.continuous, initial=Fmi2Initial.exact, start=0.0))
        self.register_variable(Boolean("b_copy", causality=Fmi2Causality.output,
                                       variability=Fmi2Variability.discrete, initial=Fmi2Initial.exact, start=False))

    def do_step(self, t, h):
        self.u_copy, self.b_copy = self.u, self.b
        return True
'''


@pytest.fixture(scope="module")
def toys(tmp_path_factory):
    d = tmp_path_factory.mktemp("toys")
    paths = {}
    for name, code in (("toy_source_fmu", SOURCE), ("toy_sink_fmu", SINK)):
        script = d / f"{name}.py"
        script.write_text(textwrap.dedent(code))
        paths[name] = FmuBuilder.build_FMU(script, dest=d, needsExecutionTool=False)
    return paths["toy_source_fmu"], paths["toy_sink_fmu"]


def make(toys, delayed):
    s = System()
    s.add("sink", toys[1])          # declared first: the order must still put the source first
    s.add("source", toys[0])
    s.connect("source.y", "sink.u", delayed=delayed)
    s.connect("source.flag", "sink.b", delayed=delayed)
    return s


def test_feedthrough_orders_the_source_first_and_passes_both_types(toys):
    s = make(toys, delayed=False)
    assert s.order() == ["source", "sink"]
    df = Master(s, 0.1).run(0.5).raise_for_status().data
    assert df["sink.u_copy"].iloc[1:].tolist() == pytest.approx(df["time"].iloc[1:].tolist())
    assert df["sink.b_copy"].iloc[1:].tolist() == [1.0, 0.0, 1.0, 0.0, 1.0]


@pytest.mark.parametrize("delayed,scheme", [(True, "gauss-seidel"), (False, "jacobi")])
def test_delayed_and_jacobi_deliver_the_previous_step(toys, delayed, scheme):
    df = Master(make(toys, delayed), 0.1, scheme=scheme).run(0.5).raise_for_status().data
    # one step late: at t_k the sink holds the source's value of t_(k-1)
    assert df["sink.u_copy"].iloc[1:].tolist() == pytest.approx([0.0, 0.1, 0.2, 0.3, 0.4])
    assert df["sink.b_copy"].iloc[1:].tolist() == [0.0, 1.0, 0.0, 1.0, 0.0]


def test_a_loop_downstream_of_other_fmus_is_named(toys):
    s = System()
    for name in ("a", "b", "c"):        # three feedthrough sinks: b <-> c is a loop, b -> a hangs off it
        s.add(name, toys[1])
    s.connect("b.u_copy", "c.u")
    s.connect("c.u_copy", "b.u")
    s.connect("b.u_copy", "a.u")
    with pytest.raises(MasterError, match=r"algebraic loop: .*(b.u_copy => c.u|c.u_copy => b.u)") as exc:
        s.order()
    assert "a.u" not in str(exc.value)


def test_the_last_step_is_recorded_even_between_intervals(toys):
    df = Master(make(toys, False), 0.01, output_interval=0.03).run(0.1).raise_for_status().data
    assert df["time"].tolist() == pytest.approx([0.0, 0.03, 0.06, 0.09, 0.1])
    assert df["sink.u_copy"].iloc[-1] == pytest.approx(0.1)


def test_an_fmu_without_a_binary_for_this_platform_is_refused(toys, tmp_path):
    import zipfile
    stripped = tmp_path / "NoBinary.fmu"
    with zipfile.ZipFile(toys[0]) as src, zipfile.ZipFile(stripped, "w") as dst:
        for item in src.infolist():
            if not item.filename.startswith("binaries/"):
                dst.writestr(item, src.read(item))
    with pytest.raises(MasterError, match="has no binary for this platform"):
        System().add("x", stripped)


def test_a_stop_between_steps_ends_with_a_shorter_step(toys):
    df = Master(make(toys, False), 0.01).run(0.015).raise_for_status().data
    assert df["time"].tolist() == pytest.approx([0.0, 0.01, 0.015])
    assert df["sink.u_copy"].iloc[-1] == pytest.approx(0.015)


def test_absurd_runs_are_refused_before_they_start(toys):
    with pytest.raises(MasterError, match="macro steps"):
        Master(make(toys, False), 1e-300).run(1.0)
    with pytest.raises(MasterError, match="GiB"):
        Master(make(toys, False), 1e-4).run(5e4)       # 5e8 steps x 5 columns: 20 GiB
