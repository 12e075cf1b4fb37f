#!/usr/bin/env python3
"""Bit-identical results across a change: every shipped scenario's results.csv, byte for byte.

    python benchmarks/cmp_results.py write DIR [--checkout PATH] [--stop 20] [--fmi-c] [--set KEY=VALUE ...]
    python benchmarks/cmp_results.py compare DIR_A DIR_B

``write`` runs ``weldcosim run NAME --stop T`` for every shipped scenario
with the code of ``--checkout`` (default: this one; its own FMUs, built into
``DIR/fmus``) and keeps ``DIR/NAME/results.csv``.  ``compare`` compares the
two folders' files byte for byte (as ``cmp`` does) and exits 1 when one
differs or is missing.  Make the baseline from the unchanged checkout first
(``git worktree add``), then ``write`` the changed one and ``compare``.
"""
import argparse
import filecmp
import os
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent.parent


def scenarios(checkout):
    return sorted(p.stem for p in (Path(checkout) / "scenarios").glob("*.toml"))


def write(out, checkout, stop, extra):
    out, checkout = Path(out).resolve(), Path(checkout).resolve()
    env = dict(os.environ, PYTHONPATH=str(checkout), MPLBACKEND="Agg")
    env.pop("WELDCOSIM_FMU_DIR", None)
    failed = 0
    for name in scenarios(checkout):
        t0 = time.perf_counter()
        cmd = [sys.executable, "-m", "weldcosim", "run", name, "--stop", str(stop), "--out", str(out / name),
               "--fmu-dir", str(out / "fmus"), *extra]
        proc = subprocess.run(cmd, cwd=checkout, env=env, capture_output=True, text=True)
        ok = (out / name / "results.csv").exists()
        failed += not ok
        print(f"{name:24s} exit {proc.returncode}  {time.perf_counter() - t0:5.1f} s"
              f"{'' if ok else '  NO results.csv: ' + (proc.stderr.strip().splitlines() or ['?'])[-1]}",
              flush=True)
    return 1 if failed else 0


def compare(a, b):
    a, b = Path(a), Path(b)
    names = sorted({p.parent.name for d in (a, b) for p in d.glob("*/results.csv")})
    bad = 0
    for name in names:
        fa, fb = a / name / "results.csv", b / name / "results.csv"
        if not (fa.exists() and fb.exists()):
            verdict = "MISSING in " + (str(a) if not fa.exists() else str(b))
        else:
            verdict = "identical" if filecmp.cmp(fa, fb, shallow=False) else "DIFFERENT"
        bad += verdict != "identical"
        print(f"{name:24s} {verdict}")
    print(f"{len(names) - bad} of {len(names)} results.csv identical")
    return 1 if bad or not names else 0


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], allow_abbrev=False)
    sub = ap.add_subparsers(dest="cmd", required=True)
    w = sub.add_parser("write", help="run every shipped scenario into DIR")
    w.add_argument("dir")
    w.add_argument("--checkout", default=str(HERE), help="the weldcosim checkout to run (default: this one)")
    w.add_argument("--stop", type=float, default=20.0, help="simulated time [s]")
    w.add_argument("--fmi-c", action="store_true", help="through the C interface")
    w.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="passed to weldcosim run")
    c = sub.add_parser("compare", help="compare two folders written by 'write'")
    c.add_argument("a")
    c.add_argument("b")
    args = ap.parse_args()
    if args.cmd == "write":
        extra = (["--fmi-c"] if args.fmi_c else []) + [x for s in args.set for x in ("--set", s)]
        return write(args.dir, args.checkout, args.stop, extra)
    return compare(args.a, args.b)


if __name__ == "__main__":
    sys.exit(main())
