#!/usr/bin/env python3
"""CPU time and modules of the command line's start: ``weldcosim --version``, ``--help``, ``CMD --help``.

    python benchmarks/bench_startup.py [--repeat N] [--checkout DIR]

Each case runs in a fresh interpreter (``python -c``, the console script's own ``main``), N times;
prints the least CPU time (user + system, interpreter start included), the number of modules
loaded and which of pandas, fmpy, matplotlib, numpy they include; a bare ``python -c pass`` for
the floor. ``--checkout DIR`` measures another checkout (``PYTHONPATH=DIR``), e.g. one of main,
for a before-and-after. Asserts nothing (tests/test_cli.py checks the modules, not the time).
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile

PROBE = ("import resource, sys\nfrom weldcosim.cli import main\ntry:\n    main(sys.argv[1:])\nexcept SystemExit:\n"
         "    pass\nr = resource.getrusage(resource.RUSAGE_SELF)\nsys.stdout.flush()\n"
         "print('\\n' + __import__('json').dumps({'cpu': r.ru_utime + r.ru_stime, 'modules': len(sys.modules), "
         "'heavy': [m for m in ('pandas', 'fmpy', 'matplotlib', 'numpy') if m in sys.modules]}), file=sys.stderr)\n")
FLOOR = ("import resource, sys\nr = resource.getrusage(resource.RUSAGE_SELF)\n"
         "print(__import__('json').dumps({'cpu': r.ru_utime + r.ru_stime, 'modules': len(sys.modules), "
         "'heavy': []}), file=sys.stderr)\n")
CASES = (["--version"], ["--help"], ["run", "--help"], ["export", "--help"], ["sweep", "--help"],
         ["check-fmu", "--help"])


def measure(code, argv, env, repeat, cwd):
    best = None
    for _ in range(repeat):
        r = subprocess.run([sys.executable, "-c", code, *argv], capture_output=True, text=True, env=env, timeout=120,
                           cwd=cwd)
        got = json.loads(r.stderr.strip().splitlines()[-1])
        best = got if best is None or got["cpu"] < best["cpu"] else best
    return best


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], allow_abbrev=False)
    ap.add_argument("--repeat", type=int, default=5, help="runs of each case (the least CPU time is printed)")
    ap.add_argument("--checkout", help="measure this checkout instead of the installed weldcosim")
    args = ap.parse_args()
    env = dict(os.environ)
    if args.checkout:
        env["PYTHONPATH"] = args.checkout
    cwd = args.checkout or tempfile.gettempdir()       # python -c puts the current directory first on sys.path
    where = subprocess.run([sys.executable, "-c", "import weldcosim; print(weldcosim.__file__)"], env=env,
                           capture_output=True, text=True, cwd=cwd).stdout.strip()
    print(f"weldcosim from {where}; Python {sys.version.split()[0]}; os.getloadavg() = "
          f"{', '.join(f'{x:.1f}' for x in os.getloadavg())}")
    floor = measure(FLOOR, [], env, args.repeat, cwd)
    print(f"{'python -c pass':28s} {floor['cpu']:6.3f} s CPU  {floor['modules']:4d} modules")
    for argv in CASES:
        m = measure(PROBE, argv, env, args.repeat, cwd)
        print(f"{'weldcosim ' + ' '.join(argv):28s} {m['cpu']:6.3f} s CPU  {m['modules']:4d} modules  "
              f"heavy: {', '.join(m['heavy']) or '-'}")


if __name__ == "__main__":
    main()
