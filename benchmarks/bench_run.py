#!/usr/bin/env python3
"""Macro steps per second of the co-simulation: the paper's Case 1 at H = 1 ms.

    python benchmarks/bench_run.py [--stop T] [--repeat N] [--fmi 2|3] [--fmi-c]

--fmi 3 runs the FMI 3.0 builds of the FMUs (through fmpy's FMI 3.0 interface: the C path);
--fmi-c drives FMI 2.0 FMUs through their C interface too (default: the in-process fast path).

Prints figures; asserts nothing (speed is measured here, never in tests).
"""
import argparse
import platform
import resource
import time

from weldcosim import monolithic, scenario
from weldcosim.build import build_all, fmi_dir
from weldcosim.master import Master


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], allow_abbrev=False)
    ap.add_argument("--stop", type=float, default=140.0, help="simulated time [s] (default: the whole seam)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--fmi", type=int, choices=[2, 3], default=2, help="FMI version of the FMUs (default 2)")
    ap.add_argument("--fmi-c", action="store_true", help="FMI 2.0 FMUs through their C interface")
    args = ap.parse_args()
    build_all(log=None, fmi=args.fmi)
    s = scenario.load(scenario.SCENARIO_DIR / "paper_case1.toml")
    s = s.with_overrides({"run.step": 0.001})
    path = "FMI 3.0, C interface" if args.fmi == 3 else "FMI 2.0, " + ("C interface" if args.fmi_c else "fast path")
    print(f"Case 1, H = 1 ms, {args.stop:g} s simulated, {path}, Python {platform.python_version()}, "
          f"{platform.machine()}")
    for interval, label in ((0.01, "record every 10 ms"), (0.001, "record every step")):
        rates, whole = [], []
        for _ in range(args.repeat):
            m = Master(s.system(fmi_dir(None, args.fmi)), 0.001, output_interval=interval, fmi_c=args.fmi_c)
            res = m.run(args.stop).raise_for_status()
            rates.append(res.steps / res.timings.loop)
            whole.append(res.steps / res.timings.total)
            steps, total = res.steps, res.timings.total
            del res                  # one run's results in memory at a time (peak RSS)
        print(f"  co-simulation, {label:18s}: {max(rates):8.0f} macro steps/s (best of {args.repeat}; "
              f"median {sorted(rates)[len(rates) // 2]:.0f}), loop {steps / max(rates):.2f} s, "
              f"whole run {total:.2f} s ({max(whole):.0f} steps/s counting load and initialization)")
    t0 = time.perf_counter()
    monolithic.simulate(s, 0.001, stop=args.stop)
    wall = time.perf_counter() - t0
    print(f"  monolithic (no FMI)              : {args.stop / 0.001 / wall:8.0f} steps/s")
    print(f"  peak RSS: {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MiB")


if __name__ == "__main__":
    main()
