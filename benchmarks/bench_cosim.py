#!/usr/bin/env python3
"""Macro steps per second of paper Case 1 at H = 1 ms, side by side with other hosts, in one run.

    python benchmarks/bench_cosim.py [--stops 20 140] [--memory-stop 1400] [--no-peers] [--no-c]
                                     [--ecos-cpu N] [--baseline DIR] [--repeat N]

Rows, for each stop time: weldcosim with the in-process fast path and through
the C interface (recording every 10 ms and every step), ecospy and
libcosimpy on the same four FMUs (the default wiring, the FMUs' start
values, which are Case 1's), the monolithic loop (the same laws, no FMI;
compiled, and as Python: weldcosim.compiled),
and four do-nothing pythonfmu FMUs in a chain (the floor of any host that
calls pythonfmu FMUs).  Every host runs in its own process (libcosim steps
the FMUs from threads; each process loads its own FMUs), and each figure is
the loop's CPU time only, no loading or initialization: the whole process's
CPU time (every thread: libcosim steps from a thread pool), the main thread's,
and the wall time (which means something on an idle machine only); CPU time,
so that other load on the machine counts less.  ecospy is pinned to one CPU
(``--ecos-cpu``, default the first this process may use: ``taskset -c 1
python benchmarks/bench_cosim.py`` pins it to CPU 1), so that its thread pool
does not take a second core.  Then the ratios, with issue 15's targets, and
the peak memory of a run of ``--memory-stop`` seconds recorded every step.
With ``--repeat N`` every row runs N times, in rounds one after the
other: each host's median (and range), the ratio of the medians, and each
round's ratio with the number of rounds that meet the target (one run of
each is noisier than the targets on a shared machine), and the ratio of each
host's fastest run (load on the machine only adds time: the fastest run is
the nearest to the host's cost alone).  Prints figures;
asserts nothing (speed is measured here, never in tests).  The peers are
optional: a host that is not installed is reported as missing (ecospy needs Debian's libtbb12).
"""
import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import textwrap
from pathlib import Path

H = 0.001


def _cpu_clock():
    """An observer that takes the process's CPU time over the step loop (less sensitive to the
    machine's other load than the wall time)."""
    import time
    from weldcosim.observers import Observer

    class CpuClock(Observer):
        def started(self, execution):
            self.t0, self.th0 = time.process_time(), time.thread_time()

        def stepped(self, execution, step, t):
            if step == execution.n_steps:
                self.cpu, self.thread = time.process_time() - self.t0, time.thread_time() - self.th0
    return CpuClock()


def _clocks():
    import time
    return time.perf_counter(), time.process_time(), time.thread_time()


def _since(clocks):
    """loop_s (wall), cpu_s (the process) and thread_s (the main thread) since ``_clocks()``."""
    now = _clocks()
    return dict(zip(("loop_s", "cpu_s", "thread_s"), (b - a for a, b in zip(clocks, now))))

# --- what runs in a child process ------------------------------------------------------------


def _case1(stop):
    from weldcosim import scenario
    return scenario.load(scenario.SCENARIO_DIR / "paper_case1.toml").with_overrides(
        {"run.step": H, "run.stop": stop})


def child_weldcosim(stop, fmi_c, interval):
    import resource
    from weldcosim.master import Master
    s = _case1(stop)
    clock = _cpu_clock()
    res = Master(s.system(), H, output_interval=interval, fmi_c=fmi_c, log=lambda *a: None).run(
        stop, observers=[clock])
    res.raise_for_status()
    return {"steps": res.steps, "loop_s": res.timings.loop, "cpu_s": clock.cpu, "thread_s": clock.thread,
            "rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}


def child_baseline(stop, fmi_c=False, interval=0.01):
    """Another checkout's master (on PYTHONPATH; its own FMUs in WELDCOSIM_FMU_DIR): "today"."""
    import weldcosim
    from weldcosim.build import build_all
    from weldcosim.master import Master
    build_all(log=None)
    s = _case1(stop)
    clock = _cpu_clock()
    res = Master(s.system(), H, output_interval=interval, fmi_c=fmi_c, log=lambda *a: None).run(
        stop, observers=[clock])
    res.raise_for_status()
    return {"steps": res.steps, "loop_s": res.timings.loop, "cpu_s": clock.cpu, "thread_s": clock.thread,
            "from": weldcosim.__file__}


def child_monolithic(stop):
    from weldcosim import monolithic
    s = _case1(stop)
    clocks = _clocks()
    monolithic.simulate(s, H, stop=stop)
    return {"steps": round(stop / H), **_since(clocks)}


def _wiring():
    from weldcosim.build import fmu_path
    from weldcosim.contract import DEFAULT_CONNECTIONS, ROLES
    return {r: fmu_path(r) for r in ROLES}, DEFAULT_CONNECTIONS


def child_ecospy(stop, cpu):
    os.sched_setaffinity(0, {cpu})          # before ecospy starts its threads: they inherit it
    from ecospy import EcosSimulation, EcosSimulationStructure
    paths, conns = _wiring()
    ss = EcosSimulationStructure()
    for role, p in paths.items():
        ss.add_model(role, str(p))
    for a, av, b, bv, _ in conns:
        ss.make_real_connection(f"{a}::{av}", f"{b}::{bv}")
    sim = EcosSimulation(structure=ss, step_size=H)
    sim.init()
    n = round(stop / H)
    clocks = _clocks()
    sim.step(n)
    took = _since(clocks)
    x = sim.get_real("plant::x_E")
    sim.terminate()
    return {"steps": n, **took, "x_E": x, "cpus": sorted(os.sched_getaffinity(0))}


def child_libcosim(stop):
    from fmpy import read_model_description
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimSlave import CosimLocalSlave
    log_output_level(CosimLogLevel.WARNING)
    paths, conns = _wiring()
    ex = CosimExecution.from_step_size(step_size=int(round(H * 1e9)))
    idx, vr = {}, {}
    for role, p in paths.items():
        idx[role] = ex.add_local_slave(CosimLocalSlave(fmu_path=str(p), instance_name=role))
        vr[role] = {v.name: v.valueReference for v in read_model_description(str(p)).modelVariables}
    for a, av, b, bv, _ in conns:
        ex.connect_real_variables(idx[a], vr[a][av], idx[b], vr[b][bv])
    ex.simulate_until(target_time=int(round(H * 1e9)))       # initialization and a first step
    n = round(stop / H)
    clocks = _clocks()
    ex.simulate_until(target_time=int(round(stop * 1e9)))
    return {"steps": n - 1, **_since(clocks)}


NOOP = '''
from pythonfmu import Fmi2Slave, Fmi2Causality, Fmi2Variability, Fmi2Initial, Real


class {cls}(Fmi2Slave):
    """Does nothing: one input, one output."""

    def __init__(self, **kw):
        super().__init__(**kw)
        self.u, self.y = 0.0, 0.0
        self.register_variable(Real("u", causality=Fmi2Causality.input, variability=Fmi2Variability.continuous,
                                    start=0.0))
        self.register_variable(Real("y", causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                                    initial=Fmi2Initial.exact, start=0.0))

    def do_step(self, t, h):
        return True
'''


def child_floor(stop, fmi_c, tmp):
    from pythonfmu import FmuBuilder
    from weldcosim.master import Master, System
    s = System()
    for i in range(4):
        script = Path(tmp) / f"bench_noop{i}_fmu.py"
        fmu = Path(tmp) / f"Noop{i}.fmu"
        if not fmu.exists():
            script.write_text(textwrap.dedent(NOOP.format(cls=f"Noop{i}")))
            FmuBuilder.build_FMU(script, dest=tmp, needsExecutionTool=False)
        s.add(f"n{i}", fmu)
    for i in range(3):
        s.connect(f"n{i}.y", f"n{i + 1}.u")
    clock = _cpu_clock()
    res = Master(s, H, output_interval=0.01, fmi_c=fmi_c, log=lambda *a: None).run(
        stop, observers=[clock]).raise_for_status()
    return {"steps": res.steps, "loop_s": res.timings.loop, "cpu_s": clock.cpu, "thread_s": clock.thread}


CHILDREN = {"weldcosim": child_weldcosim, "baseline": child_baseline, "monolithic": child_monolithic, "ecospy": child_ecospy,
            "libcosim": child_libcosim, "floor": child_floor}


def run_child(kind, *args, env=None):
    """Run one measurement in a fresh process; its JSON, or the error it ended with."""
    proc = subprocess.run([sys.executable, __file__, "--child", kind, json.dumps(args)], capture_output=True,
                          text=True, env=env)
    for line in proc.stdout.splitlines():
        if line.startswith("RESULT "):
            return json.loads(line[7:])
    tail = (proc.stderr.strip().splitlines() or [f"exit status {proc.returncode}"])[-1]
    return {"error": tail}


# --- the report ---------------------------------------------------------------------------------
def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], allow_abbrev=False)
    ap.add_argument("--stops", type=float, nargs="+", default=[20.0, 140.0], help="simulated times [s]")
    ap.add_argument("--memory-stop", type=float, default=1400.0,
                    help="simulated time of the peak-memory run, recorded every step [s] (0: skip)")
    ap.add_argument("--no-peers", action="store_true", help="leave out ecospy and libcosimpy")
    ap.add_argument("--no-c", action="store_true", help="leave out weldcosim through the C interface")
    ap.add_argument("--ecos-cpu", type=int, default=min(os.sched_getaffinity(0)),
                    help="the CPU ecospy is pinned to (default: the first this process may use)")
    ap.add_argument("--baseline", metavar="DIR", help="a checkout of an earlier weldcosim (git worktree or "
                    "git archive): its master is measured too, as 'today'")
    ap.add_argument("--repeat", type=int, default=1, metavar="N",
                    help="rounds of every row (default 1): medians and each round's ratios")
    ap.add_argument("--child", nargs=2, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        kind, rest = args.child
        print("RESULT " + json.dumps(CHILDREN[kind](*json.loads(rest))), flush=True)
        return
    from weldcosim.build import build_all
    build_all(log=None)
    load = os.getloadavg()
    print(f"Case 1, H = 1 ms; Python {platform.python_version()} on {platform.machine()}, "
          f"{os.cpu_count()} cores (this process may use {sorted(os.sched_getaffinity(0))}), "
          f"load average {load[0]:.2f} at the start")
    print("the step loop only, each host in its own process; ratios from CPU time per macro step "
          "(process: every thread; main: the main thread)")
    tmp = tempfile.mkdtemp(prefix="bench_noop_")
    fast, every = "weldcosim fast path, record 10 ms", "weldcosim fast path, record every step"
    c, c_every = "weldcosim C interface, record 10 ms", "weldcosim C interface, record every step"
    ecos, cosim, mono = f"ecospy (same FMUs, CPU {args.ecos_cpu})", "libcosimpy (same FMUs)", \
        "monolithic loop (no FMI, compiled laws)"
    mono_py = "monolithic loop (no FMI, Python laws)"
    # the loop with the laws as Python (WELDCOSIM_PURE_LAWS: weldcosim.compiled), as before they were compiled
    envs = {mono_py: dict(os.environ, WELDCOSIM_PURE_LAWS="1")}
    base, base_every = "baseline fast path, record 10 ms", "baseline fast path, record every step"
    base_c = "baseline C interface, record 10 ms"
    for stop in args.stops:
        rows = [(fast, ("weldcosim", stop, False, 0.01)), (every, ("weldcosim", stop, False, H))]
        if not args.no_c:
            rows += [(c, ("weldcosim", stop, True, 0.01)), (c_every, ("weldcosim", stop, True, H))]
        if not args.no_peers:
            rows += [(ecos, ("ecospy", stop, args.ecos_cpu)), (cosim, ("libcosim", stop))]
        rows += [(mono, ("monolithic", stop)), (mono_py, ("monolithic", stop)),
                 ("4 do-nothing FMUs, fast path", ("floor", stop, False, tmp))]
        if not args.no_c:
            rows += [("4 do-nothing FMUs, C interface", ("floor", stop, True, tmp))]
        env = None
        if args.baseline:
            env = dict(os.environ, PYTHONPATH=str(Path(args.baseline).resolve()),
                       WELDCOSIM_FMU_DIR=os.path.join(tmp, "baseline_fmus"))
            rows[2:2] = [(base, ("baseline", stop)), (base_every, ("baseline", stop, False, H))]
            if not args.no_c:
                rows.insert(6, (base_c, ("baseline", stop, True, 0.01)))
        # rounds: every row once per round, the rounds one after the other (seconds apart), so that
        # the machine's drift falls on every host alike; each round's ratios, then the medians'
        runs = {label: [] for label, _ in rows}
        for k in range(args.repeat):
            for label, (kind, *a) in rows:
                r = run_child(kind, *a, env=env if kind == "baseline" else envs.get(label))
                runs[label].append(r)
                if "error" in r:
                    print(f"  round {k + 1}: {label}: not measured ({r['error']})")
        rate, main_rate, each = {}, {}, {}
        print(f"\n{stop:g} s simulated ({round(stop / H)} macro steps)"
              + (f", {args.repeat} rounds: the median of each host, its range in brackets" if args.repeat > 1 else ""))
        print(f"  {'':42s}  CPU us/step: process   main  (steps/s)  wall steps/s")
        for label, _ in rows:
            good = [r for r in runs[label] if "error" not in r]
            if not good:
                print(f"  {label:42s}: not measured ({runs[label][0]['error']})")
                continue
            each[label] = [(r["steps"] / r["cpu_s"], r["steps"] / r["thread_s"]) for r in good]
            rate[label] = r_med = statistics.median(x for x, _ in each[label])
            main_rate[label] = statistics.median(y for _, y in each[label])
            wall = statistics.median(r["steps"] / r["loop_s"] for r in good)
            spread = (f"  [{1e6 / max(x for x, _ in each[label]):.1f}-{1e6 / min(x for x, _ in each[label]):.1f}]"
                      if len(good) > 1 else "")
            rss = [r["rss_mib"] for r in good if "rss_mib" in r]
            extra = f", peak RSS {max(rss):.0f} MiB" if rss else ""
            print(f"  {label:42s}: {1e6 / r_med:20.1f} {1e6 / main_rate[label]:6.1f}  "
                  f"({r_med:7.0f})  {wall:7.0f}{spread}{extra}")

        def ratio(a, b, what, target=""):
            if a not in rate or b not in rate:
                return
            line = (f"  {what:50s}: {rate[a] / rate[b]:5.2f}x (main thread {main_rate[a] / main_rate[b]:5.2f}x)"
                    f"{'  target ' + target if target else ''}")
            pairs = list(zip(each[a], each[b]))      # the same round's runs
            if len(pairs) > 1:
                per = [x / y for (x, _), (y, _) in pairs]
                line += f"; rounds {min(per):.2f}-{max(per):.2f}x"
                if target:
                    op, bound = target.split()
                    met = sum((p <= float(bound)) if op == "<=" else (p >= float(bound)) for p in per)
                    line += f", met in {met} of {len(per)}"
                # each host's fastest run: other load on the machine only adds time, so its fastest run
                # is the nearest to what it costs alone
                best = max(x for x, _ in each[a]) / max(x for x, _ in each[b])
                line += f"; fastest runs {best:.2f}x"
            print(line)
        ratio(mono, fast, "cost: fast path / monolithic", "<= 3")
        ratio(mono_py, fast, "cost: fast path / monolithic, Python laws")
        ratio(mono, mono_py, "speed: monolithic, compiled / Python laws")
        ratio(fast, ecos, "speed: fast path / ecospy pinned", ">= 4")
        ratio(fast, cosim, "speed: fast path / libcosimpy", ">= 10")
        ratio(fast, every, "cost: fast path, record every step / every 10 ms", "<= 1.1")
        ratio(fast, c, "speed: fast path / C interface")
        ratio(c, ecos, "speed: C interface / ecospy pinned")
        ratio(c, c_every, "cost: C interface, record every step / every 10 ms")
        ratio(fast, base, "speed: fast path / baseline fast path")
        ratio(every, base_every, "speed: fast path / baseline, record every step")
        ratio(c, base_c, "speed: C interface / baseline C interface")
        ratio(base, base_every, "baseline cost: record every step / every 10 ms")
        ratio(mono, base, "baseline cost: fast path / monolithic")
    if args.memory_stop > 0:
        r = run_child("weldcosim", args.memory_stop, False, H)
        if "error" in r:
            print(f"\npeak memory, {args.memory_stop:g} s recorded every step: not measured ({r['error']})")
        else:
            print(f"\npeak RSS, {args.memory_stop:g} s of Case 1 recorded every step (fast path, in memory): "
                  f"{r['rss_mib']:.0f} MiB ({r['steps'] / r['loop_s']:.0f} steps/s)")
    print(f"load average at the end: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
