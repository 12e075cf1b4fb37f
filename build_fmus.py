#!/usr/bin/env python3
"""Build the component FMUs (the four built-in ones, the shipped replacements): components/ -> fmus/.

    python build_fmus.py [--fmu-dir DIR] [--force] [--check] [--fmi 2|3]

(``weldcosim build`` does the same from anywhere, by default into
:func:`weldcosim.paths.default_fmu_dir`.)

Up-to-date FMUs are skipped (their module name carries a hash of their
sources); --check validates every FMU with fmpy and fails on any problem;
--fmi 3 builds FMI 3.0 FMUs (pythonfmu3) into DIR/fmi3/.
"""
import argparse
import sys
from pathlib import Path

from weldcosim.build import build_all, validate

DEFAULT_OUT = Path(__file__).resolve().parent / "fmus"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1], allow_abbrev=False)
    ap.add_argument("--fmu-dir", "--out", dest="fmu_dir", default=DEFAULT_OUT,
                    help=f"where the FMUs go (default: {DEFAULT_OUT}); --out is its old name (deprecated)")
    ap.add_argument("--force", action="store_true", help="rebuild even if up to date")
    ap.add_argument("--check", action="store_true", help="validate the FMUs with fmpy")
    ap.add_argument("--fmi", type=int, choices=[2, 3], default=2, help="FMI version (3: into DIR/fmi3/)")
    args = ap.parse_args(argv)
    paths = build_all(args.fmu_dir, force=args.force, fmi=args.fmi)
    if args.check:
        bad = 0
        for path in paths.values():
            problems = validate(path)
            print(f"{'valid   ' if not problems else 'INVALID '} {path}")
            for p in problems:
                print(f"    {p}")
            bad += bool(problems)
        return 1 if bad else 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
