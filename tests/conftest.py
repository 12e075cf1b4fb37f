"""Shared fixtures: the four FMUs built once per test session, and a small
driver for one FMU under fmpy."""
import math
import shutil

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from weldcosim.build import build_all, fmu_path
from weldcosim.contract import ROLES


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("fmus")
    build_all(out, log=None)
    return out


@pytest.fixture(scope="session")
def fmus(fmu_dir):
    return {role: fmu_path(role, fmu_dir) for role in ROLES}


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
