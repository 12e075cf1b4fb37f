"""Exit-status stress: run a scenario many times in subprocesses and count the exit codes.

    python benchmarks/stress_exit.py [--runs 200] [--jobs 2] [--stop 5] [--scenario paper_case2]

Each run is a fresh ``python -m weldcosim run`` (its own interpreter, its own
FMU instances) writing into its own temporary directory; the script prints
how many runs ended with each exit status and the stderr tail of any that
did not exit 0 (134 is glibc's abort on heap corruption, -6 a SIGABRT).
"""
from __future__ import annotations

import argparse
import collections
import concurrent.futures as cf
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def one(i: int, scenario: str, stop: float, fmu_dir: str, root: str, python: str) -> tuple[int, int, str]:
    out = Path(root) / f"run{i:04d}"
    p = subprocess.run([python, "-m", "weldcosim", "run", scenario, "--stop", str(stop), "--out", str(out),
                        "--fmu-dir", fmu_dir], capture_output=True, text=True)
    return i, p.returncode, p.stderr[-2000:]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], allow_abbrev=False)
    ap.add_argument("--runs", type=int, default=200, help="number of runs (default 200)")
    ap.add_argument("--jobs", type=int, default=2, help="runs in parallel (default 2)")
    ap.add_argument("--stop", type=float, default=5.0, help="simulated time of each run [s] (default 5)")
    ap.add_argument("--scenario", default=None, help="scenario file (default: the shipped paper_case2)")
    ap.add_argument("--fmu-dir", default=None, help="FMU directory (default: a temporary one, built once)")
    ap.add_argument("--python", default=sys.executable, help="interpreter to run weldcosim with")
    args = ap.parse_args()
    from weldcosim import scenario as sc
    from weldcosim.build import build_all
    scenario = args.scenario or str(sc.SCENARIO_DIR / "paper_case2.toml")
    with tempfile.TemporaryDirectory() as root:
        fmu_dir = args.fmu_dir or os.path.join(root, "fmus")
        build_all(fmu_dir, log=None)
        codes: collections.Counter = collections.Counter()
        bad = []
        t0 = time.perf_counter()
        with cf.ThreadPoolExecutor(args.jobs) as pool:
            for i, rc, err in pool.map(lambda k: one(k, scenario, args.stop, fmu_dir, root, args.python),
                                       range(args.runs)):
                codes[rc] += 1
                if rc != 0:
                    bad.append((i, rc, err))
        wall = time.perf_counter() - t0
    print(f"{args.runs} runs of {Path(scenario).name} (stop {args.stop:g} s), {args.jobs} in parallel, "
          f"{wall:.1f} s; load average {os.getloadavg()[0]:.2f}")
    for rc, n in sorted(codes.items()):
        print(f"  exit {rc:4d}: {n}")
    for i, rc, err in bad[:5]:
        print(f"--- run {i}: exit {rc}\n{err.strip()[-600:]}")
    return 0 if not bad else 1


if __name__ == "__main__":
    sys.exit(main())
