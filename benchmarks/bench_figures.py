#!/usr/bin/env python3
"""The figures of a default run: CPU and wall time of ``make_figures`` on paper Case 1.

    python benchmarks/bench_figures.py [--stops 140,1400] [--every H] [--repeat N] [--out DIR]
                                       [--cache DIR]

Records paper Case 1 (H = 1 ms, every 10 ms as ``weldcosim run`` does; ``--every`` another
interval) through the master once per stop time (default 140 s, the whole seam, and 1400 s, a
run ten times as long), then draws each run's figures as the run does
(:func:`weldcosim.plots.make_figures` with the scenario's report context), ``--repeat`` times.
Prints the process CPU time and wall time of each figure and of all of them (the best of the
repeats, and the first, which pays matplotlib's font set-up), each PNG's size in bytes and pixels,
and the ratio of the long run's CPU to the short one's; asserts nothing. ``--out`` keeps the PNGs (to compare them by eye with
another version's). ``--cache DIR`` keeps the recorded runs as ``.npz`` (numbers only, read
without pickle), so that two versions of the figures can be timed on the same runs, seconds
apart: run it once from each checkout with the same DIR.
"""
import argparse
import os
import platform
import tempfile
import time
from pathlib import Path
from unittest import mock

import numpy as np
import pandas as pd

from weldcosim import plots, scenario
from weldcosim.build import build_all
from weldcosim.master import Master
from weldcosim.results import ReportContext

TITLE = "paper_case1  (H = 1 ms, gauss-seidel)"


def record(s, stop: float, every: float, cache: str | None) -> pd.DataFrame:
    """Case 1 run to ``stop``, from ``cache`` when it holds it."""
    path = Path(cache) / f"case1_{stop:g}s_every{every:g}.npz" if cache else None
    if path is not None and path.is_file():
        with np.load(path, allow_pickle=False) as z:
            return pd.DataFrame({k: z[k] for k in z.files})
    df = Master(s.system(), s.step, output_interval=every).run(stop).raise_for_status().data
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez(path, **{c: df[c].to_numpy() for c in df.columns})
    return df


def draw(df: pd.DataFrame, ctx: ReportContext, repeat: int, out: str | None) -> tuple[dict, list, dict]:
    """CPU and wall time [s] of each figure (every repeat) and of all of them; each PNG's bytes and pixels."""
    per: dict[str, list] = {}
    sizes: dict[str, tuple] = {}
    real_save = plots._save
    mark = [0.0, 0.0]

    def timed_save(fig, path):      # the CPU since the previous figure was saved is this figure's
        result = real_save(fig, path)
        now = (time.process_time(), time.perf_counter())
        per.setdefault(Path(path).name, []).append((now[0] - mark[0], now[1] - mark[1]))
        sizes[Path(path).name] = (Path(result).stat().st_size, fig.canvas.get_width_height(physical=True))
        mark[:] = now
        return result
    totals = []
    with tempfile.TemporaryDirectory() as tmp, mock.patch.object(plots, "_save", timed_save):
        for i in range(repeat):
            where = Path(out) / str(len(df)) if out else Path(tmp) / str(i)
            mark[:] = [time.process_time(), time.perf_counter()]
            c0, w0 = mark
            plots.make_figures(df, where, ctx, title=TITLE)
            totals.append((time.process_time() - c0, time.perf_counter() - w0))
    return per, totals, sizes


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], allow_abbrev=False)
    ap.add_argument("--stops", default="140,1400", help="simulated times [s], comma-separated (default 140,1400)")
    ap.add_argument("--every", type=float, default=0.01, help="recording interval [s] (default 10 ms)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--out", help="keep the figures here, one directory per run")
    ap.add_argument("--cache", help="keep the recorded runs here (.npz) and reuse them")
    args = ap.parse_args()
    build_all(log=None)
    s = scenario.load(scenario.SCENARIO_DIR / "paper_case1.toml")
    ctx = ReportContext.from_scenario(s)
    stops = [float(x) for x in args.stops.split(",")]
    runs = {stop: record(s, stop, args.every, args.cache) for stop in stops}
    print(f"{plots.__file__}; Python {platform.python_version()}, {os.cpu_count()} cores, "
          f"load average {os.getloadavg()[0]:.2f}")
    best = {}
    for stop, df in runs.items():
        per, totals, sizes = draw(df, ctx, args.repeat, args.out)
        print(f"Case 1, H = 1 ms, {stop:g} s, {len(df)} rows (every {1e3 * args.every:g} ms):")
        for name, v in per.items():
            size, (px_w, px_h) = sizes[name]
            print(f"  {name:20s} CPU {min(c for c, _ in v):6.3f} s  wall {min(w for _, w in v):6.3f} s  "
                  f"{size / 1e3:6.1f} kB, {px_w} x {px_h} px")
        print(f"  PNGs: {sum(b for b, _ in sizes.values()) / 1e3:.1f} kB in all")
        best[stop] = min(c for c, _ in totals)
        print(f"  all figures: CPU {best[stop]:.3f} s, wall {min(w for _, w in totals):.3f} s "
              f"(best of {args.repeat}; first {totals[0][0]:.3f} s CPU), load average {os.getloadavg()[0]:.2f}")
    if len(best) > 1:
        lo, hi = min(best), max(best)
        print(f"  CPU of the {hi:g} s run's figures / the {lo:g} s run's: {best[hi] / best[lo]:.2f}x")


if __name__ == "__main__":
    main()
