"""Run an exported system in another FMI host and print the torch and reference positions
as JSON, every SAMPLE seconds.  Run by tests/test_hosts.py in its own process: the hosts'
native code steps the FMUs from worker threads and is fragile at interpreter exit.

    python tests/host_run.py HOST FILE STEP STOP SAMPLE
    HOST: libcosim-ssp | libcosim-osp | ecos
"""
import json
import sys
import time

SIGNALS = (("plant", "x_E"), ("plant", "y_E"), ("sensor", "x_R"), ("sensor", "y_R"))


def libcosim(kind, path, step, stop, sample):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    log_output_level(CosimLogLevel.WARNING)
    ns = int(round(step * 1e9))
    ex = (CosimExecution.from_ssp_file(path, step_size=ns) if kind == "ssp"
          else CosimExecution.from_osp_config_file(path))
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    refs = {}
    for inst, var in SIGNALS:
        idx = ex.slave_index_from_instance_name(inst)
        vr = next(v.reference for v in ex.slave_variables(idx) if v.name.decode() == var)
        refs[(inst, var)] = (idx, vr)
    rows, k, n = [], 0, int(round(stop / step))
    every = int(round(sample / step))
    t0 = time.perf_counter()
    while k < n:
        k = min(k + every, n)
        assert ex.simulate_until(target_time=k * ns), f"libcosim stopped before t = {k * step} s"
        rows.append([k * step] + [obs.last_real_values(slave_index=i, variable_references=[vr])[0]
                                  for i, vr in refs.values()])
    return rows, time.perf_counter() - t0


def ecos(path, step, stop, sample):
    from ecospy import EcosSimulation
    sim = EcosSimulation(step_size=step, ssp_path=path)
    sim.init(parameter_set="initialValues")
    rows, k, n = [], 0, int(round(stop / step))
    every = int(round(sample / step))
    t0 = time.perf_counter()
    while k < n:
        m = min(every, n - k)
        sim.step(m)
        k += m
        rows.append([k * step] + [sim.get_real(f"{inst}::{var}") for inst, var in SIGNALS])
    wall = time.perf_counter() - t0
    sim.terminate()
    return rows, wall


def main(host, path, step, stop, sample):
    if host == "ecos":
        rows, wall = ecos(path, step, stop, sample)
    else:
        rows, wall = libcosim(host.split("-")[1], path, step, stop, sample)
    print("RESULT " + json.dumps({"columns": ["time"] + [f"{i}.{v}" for i, v in SIGNALS], "rows": rows,
                                  "wall_s": wall, "steps": int(round(stop / step))}), flush=True)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], float(sys.argv[3]), float(sys.argv[4]), float(sys.argv[5]))
