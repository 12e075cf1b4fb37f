"""Run an exported system in another FMI host and print the torch and reference positions
as JSON, every SAMPLE seconds.  Run by tests/test_hosts.py in its own process: the hosts'
native code steps the FMUs from worker threads and is fragile at interpreter exit.

    python tests/host_run.py HOST FILE STEP STOP SAMPLE [container]
    HOST: libcosim-ssp | libcosim-osp | libcosim-fmu | ecos | fmpy-fmu

With ``container`` the system is one FMU (weldcosim export --format fmu) whose instance is
``welding`` and whose outputs are named ``plant.x_E``; ``libcosim-fmu`` loads a bare FMU.
"""
import json
import sys
import time

SIGNALS = (("plant", "x_E"), ("plant", "y_E"), ("sensor", "x_R"), ("sensor", "y_R"))
CONTAINER = "welding"


def libcosim(kind, path, step, stop, sample, signals):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    log_output_level(CosimLogLevel.WARNING)
    ns = int(round(step * 1e9))
    if kind == "fmu":
        from libcosimpy.CosimSlave import CosimLocalSlave
        ex = CosimExecution.from_step_size(step_size=ns)
        ex.add_local_slave(CosimLocalSlave(fmu_path=path, instance_name=CONTAINER))
    else:
        ex = (CosimExecution.from_ssp_file(path, step_size=ns) if kind == "ssp"
              else CosimExecution.from_osp_config_file(path))
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    refs = {}
    for inst, var in signals:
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


def ecos(path, step, stop, sample, signals):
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
        rows.append([k * step] + [sim.get_real(f"{inst}::{var}") for inst, var in signals])
    wall = time.perf_counter() - t0
    sim.terminate()
    return rows, wall


def fmpy_fmu(path, step, stop, sample):
    """fmpy's simulate_fmu on one FMU, as a user calls it (communication step = output interval)."""
    from fmpy import simulate_fmu
    t0 = time.perf_counter()
    res = simulate_fmu(path, stop_time=stop, output_interval=step)
    wall = time.perf_counter() - t0
    every = int(round(sample / step))
    rows = [[float(res["time"][k])] + [float(res[f"{i}.{v}"][k]) for i, v in SIGNALS]
            for k in range(every, len(res), every)]
    return rows, wall


def main(host, path, step, stop, sample, container=False):
    signals = [(CONTAINER, f"{i}.{v}") for i, v in SIGNALS] if container else SIGNALS
    if host == "fmpy-fmu":
        rows, wall = fmpy_fmu(path, step, stop, sample)
    elif host == "ecos":
        rows, wall = ecos(path, step, stop, sample, signals)
    else:
        rows, wall = libcosim(host.split("-")[1], path, step, stop, sample, signals)
    print("RESULT " + json.dumps({"columns": ["time"] + [f"{i}.{v}" for i, v in SIGNALS], "rows": rows,
                                  "wall_s": wall, "steps": int(round(stop / step))}), flush=True)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], float(sys.argv[3]), float(sys.argv[4]), float(sys.argv[5]),
         sys.argv[6:] == ["container"])
