"""A Python host (fmpy here) that loads our FMUs exits without touching freed memory.

pythonfmu's binary released its interpreter state twice at process exit: a use-after-free
in ``finalizePythonInterpreter`` that aborted about one run in thirty after the results were
written ("free(): corrupted unsorted chunks", SIGABRT; it once failed CI in the cross-check
replay).  The kit's exit hook (``weldcosim.fmucore.guard_exit``) releases it while the library
is whole.  valgrind sees the use-after-free on every run, so it is the check; in CI a missing
valgrind fails the test instead of skipping it.
"""
import os
import shutil
import subprocess
import sys

import pytest

from weldcosim.build import build_all, fmi_dir
from weldcosim.fmucore import guard_exit

HOST = """
import sys
from fmpy import simulate_fmu
for path in sys.argv[1:]:
    r = simulate_fmu(path, stop_time=0.05, output_interval=0.005)
    print("RESULT", path, len(r), flush=True)
# a read of freed memory, for valgrind to report: the proof that it checks this process (the
# loader's own false positives come and go with the environment's size)
import ctypes
libc = ctypes.CDLL(None)
libc.malloc.restype = ctypes.c_void_p
block = libc.malloc(64)
libc.free(ctypes.c_void_p(block))
ctypes.string_at(block, 8)
"""


def require_valgrind() -> str:
    found = shutil.which("valgrind")
    if found:
        return found
    if os.environ.get("CI", "").lower() == "true":
        pytest.fail("CI=true and valgrind is missing (apt-get install valgrind): the exit of a Python host "
                    "cannot be checked", pytrace=False)
    pytest.skip("valgrind missing: the exit of a Python host UNTESTED here")


@pytest.mark.slow
def test_a_python_host_exits_without_a_use_after_free_in_pythonfmu(fmu_dir):
    valgrind = require_valgrind()
    build_all(fmu_dir, log=None, fmi=3)
    fmus = [str(fmu_dir / "Sensor.fmu"), str(fmi_dir(fmu_dir, 3) / "Sensor.fmu")]     # FMI 2.0 and 3.0
    run = subprocess.run([valgrind, "--num-callers=8", sys.executable, "-c", HOST, *fmus],
                         capture_output=True, text=True, timeout=600, env={**os.environ, "PYTHONMALLOC": "malloc"})
    assert run.returncode == 0, run.stderr[-3000:]
    assert run.stdout.count("RESULT") == 2, run.stdout
    # valgrind's reports, one per error, blank-line separated; none may be in pythonfmu's release
    lines = [line.split("== ", 1)[-1] if line.startswith("==") else line for line in run.stderr.splitlines()]
    reports = [r for r in "\n".join(lines).split("\n\n") if r.lstrip().startswith("Invalid")]
    assert reports, "valgrind reported no invalid access at all: is it checking this process?"
    assert [r for r in reports if "finalizePythonInterpreter" in r.split("Address")[0]] == []


def test_the_exit_hook_is_registered_only_for_a_binary_the_host_has_loaded(tmp_path):
    import weldcosim.fmucore as core
    never_loaded = tmp_path / "binaries" / "linux64" / "Sensor.so"
    never_loaded.parent.mkdir(parents=True)
    never_loaded.write_bytes(b"\x7fELF not really")
    before = set(core._GUARDED)
    guard_exit(str(never_loaded))                  # RTLD_NOLOAD: no handle, nothing registered
    guard_exit(str(tmp_path / "missing.so"))
    assert core._GUARDED == before
