"""Shared fixtures: the four FMUs built once per test session into a temporary
directory, simulations shared by several tests computed once, a small driver
for one FMU under fmpy, and a guard that no test writes into the checkout."""
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from weldcosim import compiled
from weldcosim.build import build_all, fmu_path
from weldcosim.contract import ROLES
from weldcosim.observers import Manipulator
from weldcosim.paths import FMU_DIR_ENV

ROOT = Path(__file__).resolve().parent.parent
_SESSION_FMUS = Path(tempfile.mkdtemp(prefix="weldcosim_test_fmus_"))
_IGNORED = ("__pycache__", ".pytest_cache", ".egg-info", ".venv/")


def _untracked():
    """Files git does not track in the checkout (ignored ones included), or None outside git."""
    try:
        out = subprocess.run(["git", "status", "--porcelain", "--ignored", "--untracked-files=all"], cwd=ROOT,
                             capture_output=True, text=True, timeout=60)
    except (OSError, subprocess.SubprocessError):
        return None
    if out.returncode != 0:
        return None
    return {line[3:] for line in out.stdout.splitlines()
            if line[:2] in ("??", "!!") and not any(p in line for p in _IGNORED)}


def pytest_configure(config):
    # every FMU a test or a command it starts builds goes here, never into the checkout's fmus/
    os.environ[FMU_DIR_ENV] = str(_SESSION_FMUS)
    # the compiled laws: the user's cache, also for tests that move XDG_CACHE_HOME (one compile, not one each)
    os.environ.setdefault(compiled.CACHE_ENV, str(compiled.cache_dir()))
    os.environ.setdefault("MPLBACKEND", "Agg")
    config._weldcosim_untracked = _untracked()


def pytest_sessionfinish(session, exitstatus):
    before = getattr(session.config, "_weldcosim_untracked", None)
    after = _untracked()
    shutil.rmtree(_SESSION_FMUS, ignore_errors=True)
    if before is None or after is None:
        return
    new = sorted(after - before)
    if new:
        session.config.pluginmanager.get_plugin("terminalreporter").write_line(
            "FAILED: tests wrote into the checkout: " + ", ".join(new[:20]), red=True)
        session.exitstatus = 1


# The order of the run: the longest tests first, so that under pytest-xdist (the README's
# `-n auto --dist worksteal`) the workers end together on short tests instead of one of them
# finishing a long test alone.  Seconds of one test measured on the 2-core VM while other
# developers loaded it (load average 6-8, -n 2); only the order depends on them (every test runs).
HEAVY_S = {
    "tests/test_install.py::": 90.0,         # a wheel into a fresh virtual environment, scenarios run from it
    "tests/test_stops.py::test_a_batch_of_runs_exits_cleanly_every_time": 99.0,
    "tests/test_exit.py::test_a_python_host_exits_without_a_use_after_free_in_pythonfmu": 96.0,     # fmpy under valgrind
    "tests/test_container.py::test_fmpy_simulate_fmu_follows_our_jacobi_on_a_seam_standoff_seam": 95.0,
    "tests/test_acceptance.py::test_case1_reproduces_the_paper_convergence": 57.0,     # Case 1 at 1 ms, shared
    "tests/test_inprocess.py::test_every_shipped_scenario_is_bit_identical_both_ways[paper_case1": 45.0,
    "tests/test_coupling.py::test_laws_hold_under_every_coupling_and_step[": 0.0,   # by its step, below
    "tests/test_container.py::test_ecos_command_line_runs_the_container_with_the_preload": 33.0,
    "tests/test_bad_inputs_security.py::test_a_10_m_measured_seam_at_1_mm_loads_without_gigabytes": 32.0,
    "tests/test_monolithic.py::test_cosimulation_converges_to_the_continuous_closed_loop[": 30.0,
    "tests/test_replacements.py::test_kanayama_removes_the_lateral_offset_of_case1": 30.0,
    "tests/test_inprocess.py::test_every_shipped_scenario_is_bit_identical_both_ways[": 20.0,
    "tests/test_container.py::test_fmpy_simulate_fmu_matches_our_jacobi[": 20.0,
}
SLOW_S, FAST_S = 8.0, 0.5
COUPLING_1MS_S = 12.0       # 4-27 s at 1 ms (the compiled loop); the cost of a whole seam goes as 1 / H


def _cost(item):
    for prefix, seconds in HEAVY_S.items():
        if item.nodeid.startswith(prefix):
            if seconds == 0.0:       # the coupling matrix, by its step
                h_ms = float(item.nodeid.rsplit("-", 1)[1].removesuffix("ms]"))
                return COUPLING_1MS_S / h_ms + FAST_S
            return seconds
    return SLOW_S if item.get_closest_marker("slow") else FAST_S


def pytest_collection_modifyitems(session, config, items):
    # tests that share a module- or class-scoped fixture stay together (it is set up once per run of them)
    groups = {}
    for i, item in enumerate(items):
        info = getattr(item, "_fixtureinfo", None)
        shared = sorted(name for name, defs in (info.name2fixturedefs.items() if info else ())
                        if defs and defs[-1].scope in ("module", "class", "package"))
        key = (item.module.__name__, tuple(shared)) if shared and item.module is not None else i
        groups.setdefault(key, []).append(item)
    ordered = sorted(groups.values(), key=lambda g: -max(_cost(it) for it in g))    # stable: ties keep order
    items[:] = [item for group in ordered for item in group]


@pytest.fixture(scope="session")
def fmu_dir():
    build_all(_SESSION_FMUS, log=None)
    return _SESSION_FMUS


@pytest.fixture(scope="session")
def fmus(fmu_dir):
    return {role: fmu_path(role, fmu_dir) for role in ROLES}


@pytest.fixture(scope="session")
def shipped_run(fmu_dir):
    """``shipped_run(name, **run_keys)``: the ScenarioResult of a shipped scenario with
    ``run.<key>`` overrides, simulated once per session (no files written)."""
    from weldcosim import scenario
    from weldcosim.runner import run_scenario
    cache = {}

    def run(name, **changes):
        key = (name, tuple(sorted(changes.items())))
        if key not in cache:
            s = scenario.load(scenario.SCENARIO_DIR / f"{name}.toml")
            overrides = {f"run.{k}": v for k, v in changes.items()}
            if "step" in changes and s.output_interval is not None:
                overrides["run.output_interval"] = max(changes["step"], 0.01)
            cache[key] = run_scenario(s.with_overrides(overrides), fmu_dir=fmu_dir, figures=False,
                                      log=lambda *a: None)
        return cache[key]
    return run


@pytest.fixture(scope="session")
def monolithic_run(tmp_path_factory):
    """``monolithic_run(scenario, h, **kw)``: ``weldcosim.monolithic.simulate(scenario, h, **kw)`` run once per
    test session for tests that run the same closed loop, each caller given its own copy.  The same loop: what
    ``simulate`` reads, so scenarios written differently that come to it share the run (the seam, every role's
    parameters with their defaults, the stop, step, recorded steps and scheme).  Kept as .npz files (no pickle)
    in the temporary directory the pytest-xdist workers of this session share, so a run done by one worker
    serves the others."""
    import hashlib
    import json

    import numpy as np
    import pandas as pd
    from weldcosim import monolithic

    root = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        root = root.parent           # popen-gwN's parent: this session's, shared by its workers
    cache = root / "monolithic_runs"
    cache.mkdir(exist_ok=True)

    def run(s, h, *, stop=None, record_interval=0.01, scheme="gauss-seidel"):
        every = max(1, int(round(record_interval / h)))              # as simulate rounds it
        what = json.dumps([s.seam.to_json(), {role: monolithic._params(s, role) for role in ROLES},
                           s.stop if stop is None else stop, h, every, scheme], sort_keys=True, default=repr)
        path = cache / (hashlib.sha256(what.encode()).hexdigest()[:32] + ".npz")
        if path.is_file():
            with np.load(path, allow_pickle=False) as z:
                if str(z["key"]) == what:
                    return pd.DataFrame(z["values"], columns=list(z["columns"]))
        df = monolithic.simulate(s, h, stop=stop, record_interval=record_interval, scheme=scheme)
        part = path.with_suffix(f".{os.getpid()}.npz")
        np.savez(part, key=np.array(what), columns=np.array(list(df.columns)), values=df.to_numpy())
        os.replace(part, path)       # whole or absent for the other worker
        return df
    return run


class Single:
    """One FMU instance driven directly through fmpy, with its log collected."""

    def __init__(self, path, name="unit", parameters=None):
        self.md = read_model_description(str(path))
        self.dir = extract(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.types = {v.name: v.type for v in self.md.modelVariables}
        self.log = []
        from fmpy.fmi2 import fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2CallbackAllocateMemoryTYPE, \
            fmi2CallbackFreeMemoryTYPE
        from fmpy import calloc, free
        self._cb = fmi2CallbackFunctions()
        self._cb.logger = fmi2CallbackLoggerTYPE(
            lambda env, inst, status, cat, msg: self.log.append((status, msg.decode())))
        self._cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.dir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate(callbacks=self._cb, loggingOn=True)
        self.fmu.setupExperiment(startTime=0.0)
        for k, v in (parameters or {}).items():
            self.set(k, v)
        self.t = 0.0
        self.fatal = False

    def set(self, name, value):
        kind = self.types[name]
        getattr(self.fmu, f"set{kind}")([self.vr[name]], [value])

    def get(self, name):
        kind = self.types[name]
        return getattr(self.fmu, f"get{kind}")([self.vr[name]])[0]

    def init(self, **inputs):
        self.fmu.enterInitializationMode()
        for k, v in inputs.items():
            self.set(k, v)
        try:
            self.fmu.exitInitializationMode()
        except Exception as exc:
            self.fatal = "fatal" in str(exc)
            raise
        return self

    def step(self, h, **inputs):
        for k, v in inputs.items():
            self.set(k, v)
        self.fmu.doStep(self.t, h)
        self.t += h

    def outputs(self):
        return {v.name: self.get(v.name) for v in self.md.modelVariables if v.causality == "output"}

    def close(self):
        if self.fatal:      # FMI 2.0: no call after fmi2Fatal (pythonfmu has freed the instance)
            return
        try:
            self.fmu.terminate()
        except Exception:
            pass
        self.fmu.freeInstance()
        shutil.rmtree(self.dir, ignore_errors=True)


@pytest.fixture
def single(fmus):
    opened = []

    def make(role, **kw):
        s = Single(fmus[role], name=role, **kw)
        opened.append(s)
        return s
    yield make
    for s in opened:
        s.close()


class SetAt(Manipulator):
    """Sets one FMU parameter through the C interface before the step that starts at ``time``
    (a tunable set between steps; the Master needs ``fmi_c=True``, its units then have ``.fmu``)."""

    def __init__(self, instance, name, value, time):
        self.instance, self.name, self.value, self.time = instance, name, value, time

    def step_commencing(self, execution, step, time):
        if abs(time - self.time) < 1e-12:
            unit = next(u for u in execution.units if u.name == self.instance)
            vr = next(v.valueReference for v in unit.inst.md.modelVariables if v.name == self.name)
            unit.fmu.setReal([vr], [self.value])
