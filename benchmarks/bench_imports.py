#!/usr/bin/env python3
"""CPU time of importing each module a weldcosim module imports inside a function, not at its top.

    python benchmarks/bench_imports.py [MODULE ...] [--repeat N]

Each import runs in a fresh interpreter that has already imported what every
weldcosim command imports (``weldcosim.cli``), so a figure is what deferring that
import saves a command that does not need it (``weldcosim --version``, ``--help``, a
sweep worker).  The comments beside those imports quote these figures; the rule
they follow is in the README (*Layout*) and tests/test_imports.py.  Prints
the median of N runs (default 5) and the machine; asserts nothing.
"""
import argparse
import os
import platform
import statistics
import subprocess
import sys

MODULES = ("pandas", "fmpy", "matplotlib.pyplot", "scipy.spatial", "scipy.interpolate", "numpy",
           "distributed", "weldcosim.master", "weldcosim.runner", "weldcosim.plots", "weldcosim.scenario",
           "weldcosim.export.ssp", "weldcosim.checkfmu", "weldcosim.sweep.study")

PROBE = ("import time, weldcosim.cli\nt = time.process_time()\nimport {m}\n"
         "print(time.process_time() - t)\n")


def cost(module: str) -> float:
    """CPU seconds of ``import module`` after ``import weldcosim.cli``, in a fresh interpreter."""
    r = subprocess.run([sys.executable, "-c", PROBE.format(m=module)], capture_output=True, text=True, check=True)
    return float(r.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], allow_abbrev=False)
    ap.add_argument("modules", nargs="*", default=list(MODULES))
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    print(f"Python {platform.python_version()} on {platform.machine()}, {os.cpu_count()} cores; "
          f"CPU time of the import after weldcosim.cli, median of {args.repeat}")
    for m in args.modules:
        runs = [cost(m) for _ in range(args.repeat)]
        print(f"  {m:24s} {statistics.median(runs):6.3f} s  [{min(runs):.3f}-{max(runs):.3f}]")


if __name__ == "__main__":
    main()
