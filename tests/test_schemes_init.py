"""How the schemes initialize, on a toy loop of two gains y = k u (feedthrough in
initialization mode): Gauss-Seidel passes once, Jacobi iterates to the fixed point and
says so when there is none."""
import textwrap

import pytest
from pythonfmu import FmuBuilder

from weldcosim.master import Master, MasterError, System

GAIN = '''
from pythonfmu import Fmi2Slave, Fmi2Causality, Fmi2Variability, Fmi2Initial, Real


class ToyGain(Fmi2Slave):
    """y = k u, evaluated whenever y is read (so also in initialization mode)."""

    def __init__(self, **kw):
        super().__init__(**kw)
        self.k, self.u = 1.0, 1.0
        self.register_variable(Real("k", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                                    initial=Fmi2Initial.exact, start=1.0))
        self.register_variable(Real("u", causality=Fmi2Causality.input, variability=Fmi2Variability.continuous,
                                    start=1.0))
        self.register_variable(Real("y", causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                                    initial=Fmi2Initial.calculated, getter=lambda: self.k * self.u))

    def do_step(self, t, h):
        return True
'''


@pytest.fixture(scope="module")
def gain(tmp_path_factory):
    d = tmp_path_factory.mktemp("gain")
    script = d / "toy_gain_fmu.py"
    script.write_text(textwrap.dedent(GAIN))
    return FmuBuilder.build_FMU(script, dest=d, needsExecutionTool=False)


def loop(gain, k):
    s = System()
    s.add("a", gain, {"k": k})
    s.add("b", gain, {"k": k})
    s.connect("a.y", "b.u", delayed=True)
    s.connect("b.y", "a.u")
    return s


def test_jacobi_iterates_a_contracting_loop_to_its_fixed_point(gain):
    df = Master(loop(gain, 0.5), 0.1, scheme="jacobi").run(0.1).raise_for_status().data
    assert abs(df["a.y"].iloc[0]) <= 1e-15 and abs(df["b.y"].iloc[0]) <= 1e-15     # the fixed point is 0


def test_gauss_seidel_passes_once_with_the_delayed_start_value(gain):
    df = Master(loop(gain, 0.5), 0.1).run(0.1).raise_for_status().data
    # order b, a (b.y drives a.u within the step): b reads its delayed start value 1, a reads b's 0.5
    assert df["b.y"].iloc[0] == 0.5 and df["a.y"].iloc[0] == 0.25


def test_jacobi_names_an_initialization_without_fixed_point(gain):
    with pytest.raises(MasterError, match="Jacobi initialization: the inputs still change .* no fixed point"):
        Master(loop(gain, 2.0), 0.1, scheme="jacobi").run(0.1)
