#!/usr/bin/env python3
"""The loader's prediction of a seam_standoff run (docs/model.md §6.9) against the closed loop, on seams the
project has never seen.

    python benchmarks/prediction_vs_loop.py [--seeds 4,10,12] [--step 20] [--fmu-dir DIR]

For every seam of ``benchmarks/unseen_seams.py``'s family of each seed that the loader accepts in
``seam_standoff``: the least wheel clearance and theta_2 range predicted (``scenario.case2_check``) and welded
(the fast path of ``benchmarks/acceptance_table.py``) under Gauss-Seidel and Jacobi at H = ``--step`` ms.  One
line per run, then the extremes of predicted - welded.  Figures are deterministic.  Asserts nothing.
"""
from __future__ import annotations

import argparse
import math
import statistics
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import acceptance_table  # noqa: E402  (the benchmark next to this one: its fast path)
import unseen_seams  # noqa: E402

from weldcosim import contract, scenario  # noqa: E402
from weldcosim.assembly import build_shipped  # noqa: E402
from weldcosim.scenario import case2_check  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], allow_abbrev=False)
    ap.add_argument("--seeds", default="4,10,12", help="the families' seeds, comma-separated")
    ap.add_argument("--step", type=float, default=20.0, help="H [ms]")
    ap.add_argument("--fmu-dir", help="where the FMUs are built and looked up")
    args = ap.parse_args(argv)
    build_shipped(args.fmu_dir)
    h = 1e-3 * args.step
    rows = []
    with tempfile.TemporaryDirectory(prefix="prediction_vs_loop_") as out:
        for seed in (int(x) for x in args.seeds.split(",") if x.strip()):
            for case in unseen_seams.generate(seed):
                try:
                    s = scenario.load(unseen_seams.write_case(case, "seam_standoff", Path(out)))
                except scenario.ScenarioError:
                    continue            # refused before the run: nothing to compare
                p = {**contract.ROLES["platform_controller"].defaults(), **s.parameters("platform_controller")}
                pred = case2_check._prediction(s, p)
                for scheme in unseen_seams.SCHEMES:
                    m = acceptance_table.measure_scenario(s.with_overrides(unseen_seams.settings(scheme, h)),
                                                          case.name, args.fmu_dir, deviation=False)
                    if not m["completed"] or m["clearance"] is None:
                        print(f"{case.name} {scheme}: did not complete")
                        continue
                    d = 1e3 * (pred.clearance - m["clearance"]["min_m"])
                    t2 = max(abs(math.degrees(pred.theta_2[0]) - m["theta_2_deg"][0]),
                             abs(math.degrees(pred.theta_2[1]) - m["theta_2_deg"][1]))
                    rows.append((case.name, scheme, d, t2))
                    print(f"{case.name} {scheme}: predicted {1e3 * pred.clearance:.1f} mm ({pred.wheel}, {pred.t:.1f} s), "
                          f"welded {1e3 * m['clearance']['min_m']:.1f} mm ({m['clearance']['wheel']}, "
                          f"{m['clearance']['time_s']:.1f} s): {d:+.2f} mm; theta_2 range to {t2:.2f} deg", flush=True)
    if rows:
        hi, lo = max(rows, key=lambda r: r[2]), min(rows, key=lambda r: r[2])
        print(f"\n{len(rows)} runs: predicted - welded clearance at most {hi[2]:+.2f} mm ({hi[0]}, {hi[1]}), at least "
              f"{lo[2]:+.2f} mm ({lo[0]}, {lo[1]}), mean |.| {statistics.mean(abs(r[2]) for r in rows):.2f} mm; "
              f"theta_2 range to {max(r[3] for r in rows):.2f} deg")
    return 0


if __name__ == "__main__":
    sys.exit(main())
