"""Run the four FMUs in libcosim (Open Simulation Platform) and print the torch and
reference positions as JSON.  Run by tests/test_interop.py in its own process:
libcosim steps the FMUs from worker threads, and keeping that out of the test
process keeps one host's threads from touching the other's interpreter state.

    python tests/libcosim_case1.py FMU_DIR STEP STOP
"""
import json
import sys
from pathlib import Path

from fmpy import read_model_description
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimObserver import CosimObserver
from libcosimpy.CosimSlave import CosimLocalSlave

from weldcosim.build import fmu_path
from weldcosim.contract import DEFAULT_CONNECTIONS, ROLES


def main(fmu_dir, step, stop):
    log_output_level(CosimLogLevel.WARNING)
    ex = CosimExecution.from_step_size(step_size=int(round(step * 1e9)))
    idx, vr = {}, {}
    for role in ROLES:
        path = fmu_path(role, Path(fmu_dir))
        idx[role] = ex.add_local_slave(CosimLocalSlave(fmu_path=str(path), instance_name=role))
        vr[role] = {v.name: v.valueReference for v in read_model_description(str(path)).modelVariables}
    for a, av, b, bv, _ in DEFAULT_CONNECTIONS:
        ex.connect_real_variables(idx[a], vr[a][av], idx[b], vr[b][bv])
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    ok = ex.simulate_until(target_time=int(round(stop * 1e9)))

    def last(role, *names):
        return obs.last_real_values(slave_index=idx[role], variable_references=[vr[role][n] for n in names])
    out = {"ok": bool(ok), "plant": dict(zip(("x_E", "y_E"), last("plant", "x_E", "y_E"))),
           "sensor": dict(zip(("x_R", "y_R"), last("sensor", "x_R", "y_R")))}
    print("RESULT " + json.dumps(out), flush=True)


if __name__ == "__main__":
    main(sys.argv[1], float(sys.argv[2]), float(sys.argv[3]))
