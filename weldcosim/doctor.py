"""``weldcosim doctor``: can these FMUs run here, and what does a non-Python host need?

The FMUs are Python (pythonfmu): their binary starts or joins a Python
interpreter and imports the FMU's code.  In a Python host (fmpy, libcosimpy,
ecospy) they use that host's interpreter; a host that is not a Python process
(libcosim's or ecos's command line, a C program) needs libpython preloaded and
the packages' directory on ``PYTHONPATH``.  :func:`host_environment` gives
those lines for this interpreter; :func:`probe` loads every FMU.
"""
from __future__ import annotations

import os
import sys
import sysconfig
from pathlib import Path

from . import compiled

__all__ = ["libpython", "host_environment", "probe"]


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
        One line per FMU: ``"ok"`` and whether its laws run compiled (:mod:`weldcosim.compiled`),
        or what failed.
    """
    # fmpy, pandas: 0.7 s CPU (benchmarks/bench_imports.py) that `weldcosim doctor --help` does not pay
    from . import scenario
    from .assembly import assemble
    from .master import Master
    lines = []
    s = scenario.load(scenario.DEFAULT_SCENARIO)
    try:
        system = assemble(s, fmu_dir)
        res = Master(system, 0.01, record=False, log=lambda *a: None).run(0.01)
        for name, inst in system.instances.items():
            ok = res.completed or res.instance != name
            package = compiled.carried_by(inst.path)
            laws = ("Python laws" if package is None else "compiled laws" if compiled.loaded(package)
                    else "Python laws (its compiled copy does not load here)")
            lines.append(f"{name:24s} {inst.path.name:28s} {'ok' if ok else 'FAILED: ' + str(res.reason)}"
                         f"{', ' + laws if ok else ''}")
    except Exception as exc:       # what cannot be loaded is the answer here, not a traceback
        lines.append(f"FAILED: {type(exc).__name__}: {exc}")
    return lines
