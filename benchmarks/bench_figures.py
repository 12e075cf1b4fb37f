#!/usr/bin/env python3
"""The figures of a default run: CPU and wall time of ``make_figures`` on paper Case 1.

    python benchmarks/bench_figures.py [--stop T] [--every H] [--repeat N] [--out DIR]

Records paper Case 1 (H = 1 ms, 140 s, every 10 ms as ``weldcosim run`` does; ``--every``
another interval) once through the master, then draws the run's figures as the run does
(:func:`weldcosim.plots.make_figures` with the scenario's report context), ``--repeat`` times.
Prints the process CPU time and wall time of each figure and of all of them; asserts nothing.
``--out`` keeps the PNGs (to compare them by eye with another version's).
"""
import argparse
import os
import platform
import tempfile
import time
from pathlib import Path
from unittest import mock

from weldcosim import plots, scenario
from weldcosim.build import build_all
from weldcosim.master import Master
from weldcosim.results import ReportContext


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], allow_abbrev=False)
    ap.add_argument("--stop", type=float, default=140.0, help="simulated time [s] (default: the whole seam)")
    ap.add_argument("--every", type=float, default=0.01, help="recording interval [s] (default 10 ms)")
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--out", help="keep the figures here")
    args = ap.parse_args()
    build_all(log=None)
    s = scenario.load(scenario.SCENARIO_DIR / "paper_case1.toml")
    df = Master(s.system(), s.step, output_interval=args.every).run(args.stop).raise_for_status().data
    ctx = ReportContext.from_scenario(s)
    print(f"Case 1, H = 1 ms, {args.stop:g} s, {len(df)} rows; Python {platform.python_version()}, "
          f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f}")
    per: dict[str, list] = {}
    real_save = plots._save

    def timed_save(fig, path):      # the CPU since the previous figure was saved is this figure's
        out = real_save(fig, path)
        now = (time.process_time(), time.perf_counter())
        per.setdefault(Path(path).name, []).append((now[0] - mark[0], now[1] - mark[1]))
        mark[:] = now
        return out
    totals = []
    with tempfile.TemporaryDirectory() as tmp, mock.patch.object(plots, "_save", timed_save):
        for i in range(args.repeat):
            out = Path(args.out) if args.out else Path(tmp) / str(i)
            mark = [time.process_time(), time.perf_counter()]
            c0, w0 = mark
            plots.make_figures(df, out, ctx, title="paper_case1  (H = 1 ms, gauss-seidel)")
            totals.append((time.process_time() - c0, time.perf_counter() - w0))
    for name, v in per.items():
        print(f"  {name:20s} CPU {min(c for c, _ in v):6.3f} s  wall {min(w for _, w in v):6.3f} s")
    print(f"  all figures: CPU {min(c for c, _ in totals):.3f} s, wall {min(w for _, w in totals):.3f} s "
          f"(best of {args.repeat}; first {totals[0][0]:.3f} s CPU), load average {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
