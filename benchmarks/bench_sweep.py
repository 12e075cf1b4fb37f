#!/usr/bin/env python3
"""A sweep of 8 runs on 1 worker and on N workers: the wall time and the speed-up.

    python benchmarks/bench_sweep.py [--workers N] [--stop T] [--engine local|dask]

Each run is paper Case 2 for T seconds at H = 1 ms with another k_phi, in its
own process.  Prints the figures and the machine's load average (the
speed-up can only approach N where N cores are free); asserts nothing.
"""
import argparse
import os
import platform
import tempfile
import time
from pathlib import Path

from weldcosim.build import build_all
from weldcosim.sweep import load_sweep, run_sweep

SWEEP = '''
base = "paper_case2"
[set]
"run.stop" = {stop}
"run.step" = 0.001
[grid]
"components.platform_controller.parameters.k_phi" = [0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5, 0.55]
'''


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], allow_abbrev=False)
    ap.add_argument("--workers", type=int, default=2, help="workers of the parallel sweep")
    ap.add_argument("--stop", type=float, default=30.0, help="simulated time of each run [s]")
    ap.add_argument("--engine", choices=["local", "dask"], default="local", help="where the runs go")
    args = ap.parse_args()
    build_all(log=None)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench.toml"
        path.write_text(SWEEP.format(stop=args.stop))
        sweep = load_sweep(path)
        print(f"8 runs of Case 2, {args.stop:g} s at H = 1 ms; Python {platform.python_version()}, "
              f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f} at the start")
        walls = {}
        for n in (1, args.workers):
            t0 = time.perf_counter()
            df = run_sweep(sweep, Path(tmp) / f"w{n}", workers=n, engine=args.engine, stream=open(os.devnull, "w"))
            walls[n] = time.perf_counter() - t0
            print(f"  {n} worker{'s' if n > 1 else ''}: {walls[n]:6.1f} s "
                  f"({(df['status'] == 'completed').sum()} of {len(df)} completed), "
                  f"load average {os.getloadavg()[0]:.2f}")
        print(f"  speed-up with {args.workers} workers: {walls[1] / walls[args.workers]:.2f}x")


if __name__ == "__main__":
    main()
