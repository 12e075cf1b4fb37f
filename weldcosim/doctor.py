"""``weldcosim doctor``: can these FMUs run here, and what does a non-Python host need?

The FMUs are Python (pythonfmu): their binary starts or joins a Python
interpreter and imports the FMU's code.  In a Python host (fmpy, libcosimpy,
ecospy) they use that host's interpreter; a host that is not a Python process
(libcosim's or ecos's command line, a C program) needs libpython preloaded and
the packages' directory on ``PYTHONPATH``.  :func:`host_environment` gives
those lines for this interpreter; :func:`probe` loads every FMU.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import sysconfig
from pathlib import Path

__all__ = ["libpython", "host_environment", "probe", "add_parser", "cmd_doctor"]


def libpython() -> str:
    """The shared libpython of this interpreter (what a non-Python host must preload).

    Returns
    -------
    str
        Its path; the bare library name when the interpreter has no shared library there.
    """
    name = sysconfig.get_config_var("INSTSONAME") or sysconfig.get_config_var("LDLIBRARY") or ""
    for d in (sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("LIBPL")):
        if d and name and (Path(d) / name).exists():
            return str(Path(d) / name)
    return name


def host_environment() -> dict:
    """The environment a non-Python host needs to run these FMUs with this interpreter's packages.

    Returns
    -------
    dict
        ``LD_PRELOAD`` (libpython) and ``PYTHONPATH`` (this interpreter's
        package directories, where numpy and pythonfmu are).
    """
    dirs = []
    for key in ("purelib", "platlib"):
        d = sysconfig.get_paths()[key]
        if d not in dirs:
            dirs.append(d)
    return {"LD_PRELOAD": libpython(), "PYTHONPATH": os.pathsep.join(dirs)}


def probe(fmu_dir: str | Path) -> list[str]:
    """Instantiate, initialize, step once and free every built-in FMU in this interpreter.

    Parameters
    ----------
    fmu_dir : str or Path
        Where the built-in FMUs are.

    Returns
    -------
    list of str
        One line per FMU: ``"ok"`` or what failed.
    """
    from . import scenario
    from .master import Master
    lines = []
    s = scenario.load(scenario.DEFAULT_SCENARIO)
    try:
        system = s.system(fmu_dir)
        res = Master(system, 0.01, record=False, log=lambda *a: None).run(0.01)
        for name, inst in system.instances.items():
            ok = res.completed or res.instance != name
            lines.append(f"{name:24s} {inst.path.name:28s} {'ok' if ok else 'FAILED: ' + str(res.reason)}")
    except Exception as exc:       # what cannot be loaded is the answer here, not a traceback
        lines.append(f"FAILED: {type(exc).__name__}: {exc}")
    return lines


def add_parser(sub: "argparse._SubParsersAction", fmu_help: str) -> None:
    """Register ``doctor`` on the command line's subparsers.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The subparsers of :func:`weldcosim.cli.parser`.
    fmu_help : str
        The help text of ``--fmu-dir``.
    """
    d = sub.add_parser("doctor", help="check that the FMUs run here; print what a non-Python host needs",
                       description="Load and step the FMUs in this interpreter and in a fresh subprocess, "
                                   "print the versions they run on and the environment lines (libpython "
                                   "preload, PYTHONPATH) a host that is not a Python process needs.")
    d.add_argument("--fmu-dir", metavar="DIR", help=fmu_help)
    d.set_defaults(func=cmd_doctor)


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
    import numpy
    import pythonfmu
    from . import paths
    from .build import build_all
    fmu_dir = Path(args.fmu_dir or paths.default_fmu_dir())
    build_all(fmu_dir, log=None)
    print(f"python    {sys.version.split()[0]} ({sys.executable})")
    print(f"numpy     {numpy.__version__}")
    print(f"pythonfmu {pythonfmu.__version__}")
    print(f"FMUs      {fmu_dir}")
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
