#!/usr/bin/env python3
"""Events and checkpoints on the in-process fast path against the C interface, in one run.

    python benchmarks/bench_features.py [--stop 20] [--repeat 2]

Paper Case 1 at H = 1 ms through ``run_scenario`` (the pipeline ``weldcosim run``
uses), once with four ``[[events]]`` (a bias, a dropout, a wheel slip, a ramp) and
once with ``--checkpoint-every 5``, each on the fast path and through the C
interface (``fmi_c``), the runs alternating.  Before the FMU-unit interface
(``weldcosim/unit.py``) both features switched the whole run to the C interface,
so the C figure is what they cost then.  Each figure is the CPU time of the step
loop only (from the first step to the last, the checkpoints' writes included).
Prints figures and whether the two paths' results are the same bit for bit;
asserts nothing (speed is measured here, never in tests).
"""
import argparse
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

EVENTS = [{"at": 5.0, "input": "sensor.y_E", "action": "bias", "value": 0.001, "duration": 3.0},
          {"at": 9.0, "input": "manipulator_controller.e_2", "action": "set", "value": 0.0, "duration": 0.5},
          {"at": 12.0, "input": "plant.omega_rW", "action": "scale", "value": 0.95},
          {"at": 14.0, "input": "sensor.x_E", "action": "ramp", "value": 0.0005, "duration": 2.0}]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], allow_abbrev=False)
    ap.add_argument("--stop", type=float, default=20.0, help="simulated time [s] (default 20)")
    ap.add_argument("--repeat", type=int, default=2, help="runs of each kind, alternating (default 2)")
    args = ap.parse_args()
    import numpy as np
    from weldcosim import scenario as sc
    from weldcosim.observers import Observer
    from weldcosim.runner import run_scenario

    class CpuClock(Observer):
        def started(self, execution):
            self.t0 = time.process_time()

        def stepped(self, execution, step, t):
            if step == execution.n_steps:
                self.cpu = time.process_time() - self.t0

    base = sc.load(sc.SCENARIO_DIR / "paper_case1.toml").with_overrides({"run.step": 0.001, "run.stop": args.stop})
    with_events = sc.from_data(dict(base.data, events=EVENTS), base.path, base.overrides)
    tmp = Path(tempfile.mkdtemp(prefix="bench_features_"))
    os.environ.setdefault("XDG_CACHE_HOME", str(tmp / "cache"))      # the checkpoints' key: a temporary one
    kinds = {"events": (with_events, {}), "checkpoint every 5 s": (base, {"checkpoint_every": 5.0})}
    cpu: dict = {}
    data: dict = {}
    print(f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, Python {platform.python_version()}, "
          f"load average {os.getloadavg()[0]:.1f}; Case 1, H = 1 ms, {args.stop:g} s")
    for r in range(args.repeat):
        for name, (s, extra) in kinds.items():
            for fmi_c in (False, True):
                clock = CpuClock()
                more = {"checkpoint": tmp / f"cp_{fmi_c}.wcp"} if extra else {}
                res = run_scenario(s, figures=False, observers=[clock], fmi_c=fmi_c, log=lambda *a: None,
                                   **extra, **more)
                res.run.raise_for_status()
                cpu.setdefault((name, fmi_c), []).append(clock.cpu)
                data[(name, fmi_c)] = res.data.to_numpy()
    print(f"{'':24s} {'fast path':>14s} {'C interface':>14s}   (CPU s of the loop, each run)")
    for name in kinds:
        fast, c = cpu[(name, False)], cpu[(name, True)]
        same = np.array_equal(data[(name, False)], data[(name, True)])
        print(f"{name:24s} {' '.join(f'{x:6.2f}' for x in fast):>14s} {' '.join(f'{x:6.2f}' for x in c):>14s}"
              f"   fast path {min(c) / min(fast):.2f}x faster (best of each); results {'bit-identical' if same else 'DIFFER'}")
    print(f"load average {os.getloadavg()[0]:.1f} at the end")


if __name__ == "__main__":
    main()
