#!/usr/bin/env python3
"""A sweep of 8 runs on 1 worker and on N workers: the wall time and the speed-up.

    python benchmarks/bench_sweep.py [--workers N] [--stop T] [--engine local|dask]
    python benchmarks/bench_sweep.py --overhead N [--engine local|dask]

Each run is paper Case 2 for T seconds at H = 1 ms with another k_phi.
Prints the figures and the machine's load average (the speed-up can only
approach N where N cores are free); asserts nothing.

``--overhead N``: N runs of 0.01 s (10 macro steps) on one worker, so that a
run's cost is what the sweep pays around it (process start, imports, FMU
extraction, the files): wall time and CPU time (this process and its
children, user + system) per run.
"""
import argparse
import os
import platform
import resource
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
    ap.add_argument("--overhead", type=int, metavar="N", help="N runs of 0.01 s on one worker: the cost per run")
    args = ap.parse_args()
    build_all(log=None)
    if args.overhead:
        return overhead(args.overhead, args.engine)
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


def _cpu() -> float:
    return sum(getattr(resource.getrusage(w), f) for w in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN)
               for f in ("ru_utime", "ru_stime"))


def overhead(n: int, engine: str) -> None:
    text = ('base = "paper_case2"\n[set]\n"run.stop" = 0.01\n"run.step" = 0.001\n[grid]\n'
            f'"components.platform_controller.parameters.k_phi" = {[0.2 + 0.01 * i for i in range(n)]}\n')
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "overhead.toml"
        path.write_text(text)
        sweep = load_sweep(path)
        print(f"{n} runs of Case 2, 0.01 s at H = 1 ms, 1 worker, engine {engine}; Python "
              f"{platform.python_version()}, {os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f}")
        c0, t0 = _cpu(), time.perf_counter()
        df = run_sweep(sweep, Path(tmp) / "o", workers=1, engine=engine, stream=open(os.devnull, "w"))
        wall, cpu = time.perf_counter() - t0, _cpu() - c0
        print(f"  {(df['status'] == 'completed').sum()} of {len(df)} completed in {wall:.1f} s: "
              f"per run {wall / n:.3f} s wall, {cpu / n:.3f} s CPU (this process and its children); "
              f"load average {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
