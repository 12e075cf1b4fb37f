#!/usr/bin/env python3
"""results.csv: file size and write time of the lossless format against the old 10 digits.

    python benchmarks/bench_writer.py [--stop T] [--repeat N]

Records paper Case 1 (H = 1 ms, every 10 ms, as a run writes it) once, then formats the rows
as :class:`weldcosim.writers.CSVWriter` does (chunks of 1000 rows, ``np.savetxt``) with
``%.10g`` (before) and ``%.17g`` (:data:`weldcosim.writers.FLOAT_FORMAT`), and reads them
back. Prints figures; asserts nothing.
"""
import argparse
import io
import platform
import time

import numpy as np

from weldcosim import scenario
from weldcosim.build import build_all
from weldcosim.master import Master
from weldcosim.writers import FLOAT_FORMAT


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], allow_abbrev=False)
    ap.add_argument("--stop", type=float, default=140.0, help="simulated time [s] (default: the whole seam)")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    build_all(log=None)
    s = scenario.load(scenario.SCENARIO_DIR / "paper_case1.toml")
    res = Master(s.system(), 0.001, output_interval=0.01).run(args.stop).raise_for_status()
    rows = res.data.to_numpy(dtype=float)
    print(f"Case 1, H = 1 ms, {args.stop:g} s, {len(rows)} rows x {rows.shape[1]} columns, "
          f"Python {platform.python_version()}, {platform.machine()}")
    for fmt in ("%.10g", FLOAT_FORMAT):
        best, text = float("inf"), ""
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            out = io.StringIO()
            for i in range(0, len(rows), 1000):
                np.savetxt(out, rows[i:i + 1000], fmt=fmt, delimiter=",")
            best = min(best, time.perf_counter() - t0)
            text = out.getvalue()
        back = np.array([[float(v) for v in line.split(",")] for line in text.splitlines()])
        exact = np.array_equal(back.view(np.int64), rows.view(np.int64))
        worst = np.nanmax(np.abs(back - rows) / np.maximum(np.abs(rows), 1e-300))
        print(f"  {fmt:6s}: {len(text.encode()) / 2**20:6.2f} MiB, written in {best:.3f} s (best of "
              f"{args.repeat}; {1e6 * best / len(rows):.1f} us/row), round trip "
              f"{'exact, bit for bit' if exact else f'NOT exact (largest relative error {worst:.1e})'}")


if __name__ == "__main__":
    main()
