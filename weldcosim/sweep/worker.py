"""The body of a sweep's worker process: one run after another, each in a fresh set of FMU instances.

``python -m weldcosim.sweep.worker [--for DIR]`` reads a run's ``spec.json`` path per line on stdin, does
the run (load the scenario, apply the overrides, run it, write its files, ``run.json`` last) and
answers ``done`` on stdout; its own output goes to stderr, which carries
:data:`~weldcosim.sweep.engines.RUN_END` after each run. ``python -m weldcosim.sweep.worker
SPEC`` does the one run. A run that was interrupted, or an error other than a wrong scenario,
ends the process (status 130, or 1 with the traceback on stderr): the engine then writes the
run's row and starts a fresh process for the next run.

The worker's runs share one extraction of each FMU (by content: :func:`weldcosim.extraction.keep_extracted`);
the FMUs' Python modules, named by their build, import once per process.
"""
from __future__ import annotations

import json
import os
import sys
import time
import traceback
from pathlib import Path
from typing import TextIO

from ..extraction import forget_extracted, keep_extracted
from ..runner import run_scenario
from ..scenario import ScenarioError, load
from .engines import RUN_END, make_row, write_row

__all__ = ["run_one", "serve"]


def run_one(spec_path: str | Path) -> int:
    """Do the run a ``spec.json`` describes and write its ``run.json``.

    Parameters
    ----------
    spec_path : str or Path
        The spec (:func:`weldcosim.sweep.engines.execute` writes it).

    Returns
    -------
    int
        0 when ``run.json`` is written (the run completed, stopped, or its scenario is wrong),
        130 when it was interrupted (no ``run.json``: the sweep redoes it).
    """
    spec = json.loads(Path(spec_path).read_text())
    out = Path(spec["out"])
    t0 = time.perf_counter()
    try:
        s = load(spec["base"]).with_overrides(spec["overrides"])
        res = run_scenario(s, out, fmu_dir=spec.get("fmu_dir"), figures=False, fmi_c=spec.get("fmi_c", False),
                           log=lambda *a: None)
    except KeyboardInterrupt:
        return 130
    except ScenarioError as exc:
        write_row(out / "run.json", make_row(spec, "error", str(exc), time.perf_counter() - t0))
        return 0
    status = res.run.status
    if status == "interrupted":
        return 130
    write_row(out / "run.json", make_row(spec, status, res.run.reason, time.perf_counter() - t0, res.summary))
    return 0


def serve(commands: TextIO, answers: TextIO) -> int:
    """Do the run of each spec path read from ``commands``, answering ``done`` on ``answers``.

    Parameters
    ----------
    commands, answers : file
        The engine's pipes.

    Returns
    -------
    int
        0 at the end of ``commands``; else the status of the run that ended the process.
    """
    keep_extracted()
    try:
        return _serve(commands, answers)
    finally:
        forget_extracted()


def _serve(commands: TextIO, answers: TextIO) -> int:
    for line in commands:
        if not line.strip():
            continue
        try:
            code = run_one(line.strip())
        except KeyboardInterrupt:
            code = 130
        except Exception:             # the row says why: the traceback's last line (stderr)
            traceback.print_exc()
            code = 1
        sys.stdout.flush()
        sys.stderr.write(f"{RUN_END}\n" if code == 0 else "")
        sys.stderr.flush()
        if code != 0:
            return code
        answers.write("done\n")
        answers.flush()
    return 0


def _main(argv: list[str]) -> int:
    """The process: one spec given, or the engine's loop on stdin and stdout (``--for DIR``: a label)."""
    if argv and argv[0] != "--for":
        try:
            return run_one(argv[0])
        except Exception:
            traceback.print_exc()
            return 1
    answers = os.fdopen(os.dup(1), "w")
    os.dup2(2, 1)                 # what a run prints goes to stderr, not into the answers
    return serve(sys.stdin, answers)


if __name__ == "__main__":
    code = _main(sys.argv[1:])
    sys.stdout.flush()
    sys.stderr.flush()
    # run.json is written: skip the interpreter's teardown, which can crash natively after
    # pythonfmu FMUs ran in this process (as weldcosim's own entry points do, weldcosim/cli.py)
    os._exit(code)
