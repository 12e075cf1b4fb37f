"""The component FMUs in another FMI host: libcosim (Open Simulation Platform)."""
import math

import pytest
from fmpy import read_model_description

from weldcosim import scenario
from weldcosim.contract import DEFAULT_CONNECTIONS, ROLES
from weldcosim.master import Master



def test_libcosim_runs_the_four_fmus_like_our_jacobi_master(fmus):
    # libcosimpy is a test dependency (pip install -e ".[test]"): no skip when it is missing
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    H, T = 0.001, 4.0
    ex = CosimExecution.from_step_size(step_size=int(round(H * 1e9)))
    idx, vr = {}, {}
    for role in ROLES:
        idx[role] = ex.add_local_slave(CosimLocalSlave(fmu_path=str(fmus[role]), instance_name=role))
        vr[role] = {v.name: v.valueReference for v in read_model_description(str(fmus[role])).modelVariables}
    for a, av, b, bv, _ in DEFAULT_CONNECTIONS:
        ex.connect_real_variables(idx[a], vr[a][av], idx[b], vr[b][bv])
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    assert ex.simulate_until(target_time=int(round(T * 1e9)))

    def last(role, *names):
        return obs.last_real_values(slave_index=idx[role], variable_references=[vr[role][n] for n in names])
    x_E, y_E = last("plant", "x_E", "y_E")
    x_R, y_R = last("sensor", "x_R", "y_R")
    theirs = math.hypot(x_R - x_E, y_R - y_E)

    # libcosim steps every FMU on the previous step's values: our Jacobi scheme
    s = scenario.load(scenario.SCENARIO_DIR / "paper_case1.toml")
    df = Master(s.system(fmus["plant"].parent), H, scheme="jacobi").run(T)
    r = df.iloc[-1]
    ours = math.hypot(r["sensor.x_R"] - r["plant.x_E"], r["sensor.y_R"] - r["plant.y_E"])
    assert theirs == pytest.approx(0.40e-3, abs=0.1e-3)        # the paper's 0.4 mm at 4 s
    assert abs(theirs - ours) < 5e-6                           # initialization differs slightly
