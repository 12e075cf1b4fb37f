#!/usr/bin/env python3
"""Peak memory of ``weldcosim run`` against the run's length, recording every step.

    python benchmarks/bench_memory.py [--stops 28,280] [--every H] [--summary-dir DIR]

Runs paper Case 1 through the command line (``python -m weldcosim run``) in a fresh process for
each stop time, with ``run.output_interval`` = ``--every`` (default 1 ms: every step), and reads
the process's peak resident set size (``ru_maxrss`` of ``os.wait4``). Prints each peak, the CPU
and wall time and the ratio of the longest run's peak to the shortest's (the CLI's memory should
be flat in run length: the recorded rows themselves are the only part that grows); asserts
nothing. ``--summary-dir`` keeps each run's ``summary.json`` (to compare two versions').
"""
import argparse
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def peak(argv: list[str], env: dict) -> tuple[float, float, float, int]:
    """Peak RSS [MiB], CPU [s] (user + system) and wall time [s] of a child process, and its status."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(argv, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, ru = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    err = proc.stderr.read().decode(errors="replace")
    proc.stderr.close()
    if proc.returncode not in (0, 3):
        print(err, file=sys.stderr)
    return ru.ru_maxrss / 1024, ru.ru_utime + ru.ru_stime, time.perf_counter() - t0, proc.returncode


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], allow_abbrev=False)
    ap.add_argument("--stops", default="28,280", help="stop times [s], comma-separated")
    ap.add_argument("--every", type=float, default=0.001, help="recording interval [s] (default: every step)")
    ap.add_argument("--scenario", default="paper_case1")
    ap.add_argument("--summary-dir", help="copy each run's summary.json here as summary_<stop>.json")
    args = ap.parse_args()
    stops = [float(x) for x in args.stops.split(",")]
    env = dict(os.environ)
    print(f"{args.scenario} through the CLI, recording every {1e3 * args.every:g} ms; Python "
          f"{platform.python_version()}, {os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f}")
    peaks = {}
    with tempfile.TemporaryDirectory() as tmp:
        for stop in stops:
            out = Path(tmp) / f"run{stop:g}"
            argv = [sys.executable, "-m", "weldcosim", "run", args.scenario, "--stop", f"{stop:g}", "--out", str(out),
                    "--set", f"run.output_interval={args.every!r}", "--force"]
            mib, cpu, wall, code = peak(argv, env)
            peaks[stop] = mib
            print(f"  {stop:7g} s: peak RSS {mib:7.1f} MiB, CPU {cpu:6.1f} s, wall {wall:6.1f} s, exit {code}")
            if args.summary_dir:
                Path(args.summary_dir).mkdir(parents=True, exist_ok=True)
                shutil.copy(out / "summary.json", Path(args.summary_dir) / f"summary_{stop:g}.json")
    lo, hi = min(stops), max(stops)
    print(f"  peak at {hi:g} s / peak at {lo:g} s: {peaks[hi] / peaks[lo]:.2f}x "
          f"(load average {os.getloadavg()[0]:.2f})")


if __name__ == "__main__":
    main()
