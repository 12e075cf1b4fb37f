"""``weldcosim doctor``: the FMUs load and step here and in a subprocess; what a non-Python host needs
(:mod:`weldcosim.doctor`)."""
from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

from .. import compiled, paths
from ..doctor import host_environment, probe
from .common import fmu_help

__all__ = ["cmd_doctor", "add_doctor_arguments"]


def add_doctor_arguments(d: argparse.ArgumentParser) -> None:
    """The options of ``weldcosim doctor``.

    Parameters
    ----------
    d : argparse.ArgumentParser
    """
    d.add_argument("--fmu-dir", metavar="DIR", help=fmu_help())


def cmd_doctor(args: argparse.Namespace) -> int:
    """``weldcosim doctor``: run the checks and print the environment lines.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed ``doctor`` options.

    Returns
    -------
    int
        0 when the FMUs load in both places, 1 otherwise.
    """
    import numpy                      # numpy, pythonfmu: 0.15 s CPU, not for --help
    import pythonfmu

    from ..assembly import build_shipped
    fmu_dir = Path(args.fmu_dir or paths.default_fmu_dir())
    build_shipped(fmu_dir)
    print(f"python    {sys.version.split()[0]} ({sys.executable})")
    print(f"numpy     {numpy.__version__}")
    print(f"pythonfmu {pythonfmu.__version__}")
    print(f"FMUs      {fmu_dir}")
    why = compiled.unavailable()
    print(f"laws      {'compiled by mypyc, ' + str(compiled.cache_dir()) if why is None else 'Python only: ' + why}")
    failed = 0
    print("in this interpreter:")
    for line in probe(fmu_dir):
        failed += "FAILED" in line
        print(f"  {line}")
    print("in a fresh subprocess:")
    code = ("import sys; from weldcosim.doctor import probe; "
            "lines = probe(sys.argv[1]); print(chr(10).join(lines)); sys.exit(any('FAILED' in l for l in lines))")
    run = subprocess.run([sys.executable, "-c", code, str(fmu_dir)], capture_output=True, text=True, timeout=300)
    for line in (run.stdout.strip() or f"FAILED (exit {run.returncode}): {run.stderr.strip()[-500:]}").splitlines():
        print(f"  {line}")
    failed += run.returncode != 0
    env = host_environment()
    print("a host that is not a Python process (ecos or libcosim command line, a C program) needs:")
    for k, v in env.items():
        print(f"  export {k}={v}")
    print("doctor: " + ("the FMUs load and step here" if not failed else "some checks FAILED (above)"))
    return 0 if not failed else 1
