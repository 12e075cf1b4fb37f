"""A fixed-step FMI 2.0 co-simulation master on fmpy's FMU2Slave.

Domain-agnostic: it knows FMUs, variables and connections, nothing of
welding.  Usage::

    system = System()
    system.add("plant", "fmus/Plant.fmu", {"b": 0.105})
    system.connect("controller.u", "plant.u")
    system.connect("plant.y", "controller.y", delayed=False)
    results = Master(system, step=0.01).run(stop_time=10.0)   # a DataFrame

Coupling schemes
----------------
``gauss-seidel``: the FMUs step one after the other in an order derived
from their ModelStructure: an FMU whose input feeds an output directly
(direct feedthrough) steps after the FMU that drives that input, so it sees
the value at the end of the step; FMUs whose outputs depend on no input
(states only) step first, and so read their inputs as they were at the start
of the step (zero-order hold).  A connection declared ``delayed`` always
delivers the value of the previous macro step and imposes no order: that is
how a loop between two direct-feedthrough FMUs is broken.  A loop that is
not broken is an error naming the cycle.

``jacobi``: every FMU reads the values of the previous macro step and all
step "in parallel".
"""
from __future__ import annotations

import ctypes
import difflib
import math
import shutil
import time as _time
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import fmpy
import numpy as np
import pandas as pd
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE,
                       fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2True)
from fmpy import calloc, free

SCHEMES = ("gauss-seidel", "jacobi")
MAX_STEPS = 10**9                  # beyond this a run is a typo in step or stop time
MAX_RECORD_BYTES = 8 * 2**30       # recorded results are kept in memory
_STATUS = ["ok", "warning", "discard", "error", "fatal", "pending"]


class MasterError(Exception):
    """A system cannot be built or run; the message says where and why."""


class SimulationError(MasterError):
    """A run stopped early.  ``results`` holds everything recorded until then."""

    def __init__(self, message, results=None, time=None, instance=None):
        super().__init__(message)
        self.results = results
        self.time = time
        self.instance = instance


@dataclass
class Connection:
    src: str
    src_var: str
    dst: str
    dst_var: str
    delayed: bool = False

    def __str__(self):
        return f"{self.src}.{self.src_var} -> {self.dst}.{self.dst_var}{' (delayed)' if self.delayed else ''}"


def unit_of(v):
    """A variable's unit: its own, else its declared type's (FMI 2.0)."""
    return v.unit or (v.declaredType.unit if v.declaredType is not None else None)


def _split(ref):
    inst, dot, var = ref.partition(".")
    if not dot or not inst or not var:
        raise MasterError(f"'{ref}': expected '<instance>.<variable>'")
    return inst, var


def _suggest(name, names):
    names = list(names)
    same = [n for n in names if n.lower() == name.lower()]
    close = same or difflib.get_close_matches(name, names, n=1)
    return f" (did you mean '{close[0]}'?)" if close else ""


class Instance:
    """One FMU in a system: its model description, parameters and direct feedthrough."""

    def __init__(self, name, path, parameters=None):
        self.name = name
        self.path = Path(path)
        if not self.path.is_file():
            raise MasterError(f"instance '{name}': FMU file {self.path} not found")
        try:
            self.md = read_model_description(str(self.path))
        except Exception as exc:
            raise MasterError(f"instance '{name}': cannot read {self.path}: {exc}") from None
        if self.md.fmiVersion != "2.0" or self.md.coSimulation is None:
            raise MasterError(f"instance '{name}': {self.path} is not an FMI 2.0 co-simulation FMU")
        binary = f"binaries/{fmpy.platform}/{self.md.coSimulation.modelIdentifier}{fmpy.sharedLibraryExtension}"
        with zipfile.ZipFile(self.path) as z:
            if binary not in z.namelist():
                raise MasterError(f"instance '{name}': {self.path} has no binary for this platform ({binary})")
        self.variables = {v.name: v for v in self.md.modelVariables}
        self.parameters = {}
        for k, v in (parameters or {}).items():
            self.set_parameter(k, v)
        # direct feedthrough: for each output, the inputs it depends on
        self.feedthrough = {}
        for unknown in self.md.outputs:
            deps = unknown.dependencies
            if deps is None:         # no attribute: depends on every input
                deps = [v for v in self.md.modelVariables if v.causality == "input"]
            self.feedthrough[unknown.variable.name] = {d.name for d in deps if d.causality == "input"}
        self.feedthrough_inputs = set().union(*self.feedthrough.values()) if self.feedthrough else set()

    def variable(self, name, causality=None):
        v = self.variables.get(name)
        if v is None:
            raise MasterError(f"instance '{self.name}' ({self.path.name}) has no variable '{name}'"
                              f"{_suggest(name, self.variables)}")
        if causality and v.causality not in causality:
            raise MasterError(f"{self.name}.{name} is a {v.causality}, expected {' or '.join(causality)}")
        return v

    def set_parameter(self, name, value):
        v = self.variable(name, ("parameter", "input"))
        expected = {"Real": (int, float), "Integer": (int,), "Boolean": (bool,), "String": (str,)}[v.type]
        if isinstance(value, bool) and v.type != "Boolean" or not isinstance(value, expected):
            raise MasterError(f"{self.name}.{name}: expected a {v.type}, found {value!r}")
        if v.type == "Real":
            value = float(value)
            if not math.isfinite(value):
                raise MasterError(f"{self.name}.{name}: expected a finite number, found {value!r}")
        if v.type == "Integer" and not -2**31 <= value < 2**31:
            raise MasterError(f"{self.name}.{name}: {value} is beyond the 32-bit range of an FMI Integer")
        self.parameters[name] = value


@dataclass
class System:
    """FMU instances and the connections between them."""
    instances: dict = field(default_factory=dict)
    connections: list = field(default_factory=list)

    def add(self, name, path, parameters=None):
        if name in self.instances:
            raise MasterError(f"instance '{name}' is defined twice")
        self.instances[name] = Instance(name, path, parameters)
        return self.instances[name]

    def instance(self, name):
        if name not in self.instances:
            raise MasterError(f"no instance '{name}'{_suggest(name, self.instances)}; "
                              f"instances: {', '.join(self.instances)}")
        return self.instances[name]

    def connect(self, src, dst, delayed=False):
        """Connect output ``'inst.var'`` to input ``'inst.var'``; replaces an earlier connection to dst."""
        s_inst, s_var = _split(src)
        d_inst, d_var = _split(dst)
        sv = self.instance(s_inst).variable(s_var, ("output",))
        dv = self.instance(d_inst).variable(d_var, ("input",))
        if sv.type != dv.type:
            raise MasterError(f"cannot connect {src} ({sv.type}) to {dst} ({dv.type})")
        su, du = unit_of(sv), unit_of(dv)
        if su != du and su and du:
            raise MasterError(f"cannot connect {src} [{su}] to {dst} [{du}]: units differ")
        self.disconnect(dst)
        self.connections.append(Connection(s_inst, s_var, d_inst, d_var, delayed))

    def disconnect(self, dst):
        d_inst, d_var = _split(dst)
        self.connections = [c for c in self.connections if (c.dst, c.dst_var) != (d_inst, d_var)]

    def order(self):
        """Gauss-Seidel order of the instances (raises MasterError on an algebraic loop)."""
        edges = {n: [] for n in self.instances}          # src -> [(dst, connection)]
        indeg = {n: 0 for n in self.instances}
        for c in self.connections:
            if not c.delayed and c.dst_var in self.instances[c.dst].feedthrough_inputs:
                edges[c.src].append((c.dst, c))
                indeg[c.dst] += 1
        # FMUs whose outputs depend on no input first, then the declared order
        names = list(self.instances)
        rank = {n: (bool(self.instances[n].feedthrough_inputs), i) for i, n in enumerate(names)}
        ready = sorted((n for n in names if indeg[n] == 0), key=rank.get)
        order = []
        while ready:
            n = ready.pop(0)
            order.append(n)
            for d, _ in edges[n]:
                indeg[d] -= 1
                if indeg[d] == 0:
                    ready.append(d)
            ready.sort(key=rank.get)
        if len(order) < len(names):
            raise MasterError("algebraic loop: " + self._cycle(edges, set(names) - set(order)) +
                              "; declare one of these connections delayed")
        return order

    @staticmethod
    def _cycle(edges, nodes):
        """One cycle among ``nodes`` (those Kahn's algorithm could not order), as text."""
        # nodes left over either lie on a cycle or downstream of one: follow edges from
        # each until a node on the current path repeats
        for start in sorted(nodes):
            path, on_path = [], {}
            stack = [(start, iter([(d, c) for d, c in edges[start] if d in nodes]))]
            on_path[start] = 0
            while stack:
                n, it = stack[-1]
                nxt = next(it, None)
                if nxt is None:
                    stack.pop()
                    on_path.pop(n, None)
                    if path:
                        path.pop()
                    continue
                d, c = nxt
                if d in on_path:
                    cyc = path[on_path[d]:] + [c]
                    return " -> ".join(f"{x.src}.{x.src_var} => {x.dst}.{x.dst_var}" for x in cyc)
                on_path[d] = len(path) + 1
                path.append(c)
                stack.append((d, iter([(e, k) for e, k in edges[d] if e in nodes])))
        return ", ".join(sorted(nodes))


class _Running:
    """An instantiated FMU with preallocated exchange buffers (the hot loop's view)."""

    def __init__(self, inst, log):
        self.inst = inst
        self.unzip = extract(str(inst.path))
        md = inst.md
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=self.unzip,
                             modelIdentifier=md.coSimulation.modelIdentifier, instanceName=inst.name)
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = fmi2CallbackLoggerTYPE(log)
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        try:
            from fmpy.logging import addLoggerProxy
            addLoggerProxy(ctypes.byref(self.callbacks))
        except Exception:   # formatting of variadic messages only; plain messages still arrive
            pass
        self.failed = False       # a call failed: do not terminate
        self.fatal = False        # fmi2Fatal: FMI allows no further call, not even freeInstance
        self.instantiated = False
        self.initialized = False  # left initialization mode: terminate is allowed
        outs = [v for v in md.modelVariables if v.causality == "output"]
        self.real_out = [v.name for v in outs if v.type == "Real"]
        self.other_out = [v for v in outs if v.type != "Real"]
        n = len(self.real_out)
        self.out_vr = (ctypes.c_uint * n)(*[inst.variables[v].valueReference for v in self.real_out])
        self.out_vals = (ctypes.c_double * n)()
        self.out_np = np.ctypeslib.as_array(self.out_vals) if n else np.zeros(0)
        self.prev_np = np.zeros(n)
        self.index = {name: i for i, name in enumerate(self.real_out)}

    def instantiate(self):
        self.fmu.instantiate(callbacks=self.callbacks, loggingOn=True)
        self.instantiated = True
        dll = self.fmu.dll
        self.c = self.fmu.component
        self._set_real, self._get_real, self._do_step = dll.fmi2SetReal, dll.fmi2GetReal, dll.fmi2DoStep

    def wire_inputs(self, conns, running):
        """Prepare the copy of connected Real inputs; others go the slow way."""
        real = [c for c in conns if self.inst.variables[c.dst_var].type == "Real"]
        # Integer, Boolean, String connections: rare, through fmpy's typed calls
        self.other_in = []
        for c in conns:
            kind = self.inst.variables[c.dst_var].type
            if kind != "Real":
                src = running[c.src]
                self.other_in.append((src, src.inst.variables[c.src_var].valueReference,
                                      self.inst.variables[c.dst_var].valueReference, kind, c.delayed))
        self.other_prev = [None] * len(self.other_in)
        n = len(real)
        self.in_vr = (ctypes.c_uint * n)(*[self.inst.variables[c.dst_var].valueReference for c in real])
        self.in_vals = (ctypes.c_double * n)()
        self.in_np = np.ctypeslib.as_array(self.in_vals) if n else np.zeros(0)
        self.in_n = n
        self.in_conns = real
        self.in_src = [(running[c.src], running[c.src].index[c.src_var], c.delayed) for c in real]

    def snapshot_other(self, jacobi):
        """Keep the start-of-step values of delayed (or, under Jacobi, all) non-Real inputs."""
        for j, (src, s_vr, _, kind, delayed) in enumerate(self.other_in):
            if delayed or jacobi:
                self.other_prev[j] = getattr(src.fmu, f"get{kind}")([s_vr])

    def gather(self, jacobi):
        vals = self.in_vals
        for j, (src, i, delayed) in enumerate(self.in_src):
            vals[j] = src.prev_np[i] if (delayed or jacobi) else src.out_vals[i]

    def push(self):
        if self.in_n:
            st = self._set_real(self.c, self.in_vr, self.in_n, self.in_vals)
            if st > 1:
                raise FMICallException("fmi2SetReal", st)
        for j, (src, s_vr, d_vr, kind, _) in enumerate(self.other_in):
            value = self.other_prev[j]
            if value is None:
                value = getattr(src.fmu, f"get{kind}")([s_vr])
            getattr(self.fmu, f"set{kind}")([d_vr], value)

    def step(self, t, h):
        st = self._do_step(self.c, t, h, fmi2True)
        if st > 1:
            raise FMICallException("fmi2DoStep", st)

    def pull(self):
        if self.out_vr._length_:
            st = self._get_real(self.c, self.out_vr, len(self.out_vr), self.out_vals)
            if st > 1:
                raise FMICallException("fmi2GetReal", st)

    def close(self):
        try:
            if self.instantiated and not self.fatal:
                if self.initialized and not self.failed:
                    try:
                        self.fmu.terminate()
                    except Exception:
                        pass
                self.fmu.freeInstance()
        finally:
            shutil.rmtree(self.unzip, ignore_errors=True)


class Master:
    """Run a :class:`System` with a fixed communication step.

    Parameters
    ----------
    system : System
    step : float
        Communication step H [s].
    scheme : {"gauss-seidel", "jacobi"}
    outputs : list of str, optional
        ``'inst.var'`` outputs to record (default: every output).
    output_interval : float, optional
        Recording interval [s], a multiple of ``step`` (default: every step).
    log : callable(instance, status, category, message), optional
        Receives the FMUs' log messages (default: print warnings and worse).
    """

    def __init__(self, system, step, scheme="gauss-seidel", outputs=None, output_interval=None, log=None):
        if not (isinstance(step, (int, float)) and math.isfinite(step) and step > 0):
            raise MasterError(f"step: expected a positive number of seconds, found {step!r}")
        if scheme not in SCHEMES:
            raise MasterError(f"scheme: expected one of {SCHEMES}, found {scheme!r}")
        self.system, self.step, self.scheme = system, float(step), scheme
        self.every = 1
        if output_interval is not None:
            ratio = output_interval / step
            if ratio < 1 - 1e-9 or abs(ratio - round(ratio)) > 1e-6:
                raise MasterError(f"output_interval {output_interval} s: expected a multiple of the step {step} s")
            self.every = int(round(ratio))
        self.outputs = outputs
        self.order = system.order() if scheme == "gauss-seidel" else list(system.instances)
        self.messages = []            # (instance, status, category, message)
        self._log = log or _print_log
        for ref in outputs or []:
            inst, var = _split(ref)
            system.instance(inst).variable(var, ("output",))

    def _logger(self, env, instance_name, status, category, message):
        rec = (instance_name.decode(errors="replace") if instance_name else "?", _STATUS[status] if 0 <= status < 6 else str(status),
               category.decode(errors="replace") if category else "", message.decode(errors="replace") if message else "")
        self.messages.append(rec)
        self._log(*rec)

    def run(self, stop_time, start_time=0.0, progress=None):
        """Simulate from start_time to stop_time [s]; returns a DataFrame.

        Columns: ``time`` [s] and ``<instance>.<variable>``.  On failure raises
        :class:`SimulationError` carrying the results recorded so far.
        """
        if not (math.isfinite(stop_time) and math.isfinite(start_time)):
            raise MasterError(f"stop time {stop_time} s, start time {start_time} s: expected finite times")
        # enough steps to reach stop_time (a step more rather than stopping short of it), but
        # a stop within 1e-4 of a step of a step boundary is that boundary
        n_steps = int(math.ceil((stop_time - start_time) / self.step - 1e-4))
        if n_steps < 1:
            raise MasterError(f"stop time {stop_time} s: expected at least one step after the start {start_time} s")
        short = stop_time - start_time - (n_steps - 1) * self.step < self.step * (1 - 1e-4)
        rigid = [n for n, i in self.system.instances.items()
                 if short and not i.md.coSimulation.canHandleVariableCommunicationStepSize]
        if rigid:
            raise MasterError(f"stop time {stop_time:g} s is not a multiple of the step {self.step:g} s, and "
                              f"{', '.join(rigid)} cannot take a shorter last step")
        if n_steps > MAX_STEPS:
            raise MasterError(f"{n_steps:.3g} macro steps of {self.step:g} s to reach {stop_time:g} s: expected at "
                              f"most {MAX_STEPS:.0e}; check the step and the stop time")
        system, h = self.system, self.step
        running = {}
        t = t_fail = start_time
        records, k_rec = None, 0
        cols = []
        t_wall = _time.perf_counter()
        current, creating = None, None
        try:
            for name in self.order:
                creating = name
                running[name] = _Running(system.instances[name], self._logger)
            creating = None
            by_dst = {n: [] for n in running}
            for c in system.connections:
                by_dst[c.dst].append(c)
            for name, r in running.items():
                r.wire_inputs(by_dst[name], running)
            seq = [running[n] for n in self.order]
            # recorded columns: (running, indices into out_np) and their names
            rec_plan, bool_plan = [], []
            wanted = set(self.outputs) if self.outputs is not None else None
            for r in seq:
                idx = [i for i, v in enumerate(r.real_out) if wanted is None or f"{r.inst.name}.{v}" in wanted]
                rec_plan.append((r, np.array(idx, dtype=int)))
                cols += [f"{r.inst.name}.{r.real_out[i]}" for i in idx]
                for v in r.other_out:       # Boolean and Integer as numbers (String: not recorded)
                    if v.type in ("Boolean", "Integer") and (wanted is None or f"{r.inst.name}.{v.name}" in wanted):
                        bool_plan.append((r, v))
            # every self.every steps, and the last step in any case
            n_rec = -(-n_steps // self.every) + 1
            size = n_rec * (1 + len(cols) + len(bool_plan)) * 8
            if size > MAX_RECORD_BYTES:
                raise MasterError(f"recording {n_rec} rows of {1 + len(cols) + len(bool_plan)} columns would take "
                                  f"{size / 2**30:.1f} GiB: raise the output interval, record fewer outputs or "
                                  f"shorten the run")
            records = np.full((n_rec, 1 + len(cols) + len(bool_plan)), np.nan)
            cols = ["time"] + cols + [f"{r.inst.name}.{v.name}" for r, v in bool_plan]

            current = None
            # --- initialization -------------------------------------------------
            for r in seq:
                current = r
                r.instantiate()
                r.fmu.setupExperiment(startTime=start_time, stopTime=stop_time)
                self._set_parameters(r)
            for r in seq:
                current = r
                r.fmu.enterInitializationMode()
            done = set()
            for r in seq:
                current = r
                # inputs from FMUs already initialized; the others keep their start values
                for j, (src, i, delayed) in enumerate(r.in_src):
                    if not delayed and src.inst.name in done:
                        r.in_vals[j] = src.out_vals[i]
                    else:
                        r.in_vals[j] = float(r.inst.variables[r.in_conns[j].dst_var].start or 0.0)
                if r.in_n:
                    r.push()
                r.pull()
                done.add(r.inst.name)
            for r in seq:
                current = r
                r.fmu.exitInitializationMode()
                r.initialized = True
                r.pull()

            def record(k, t):
                row = records[k]
                row[0] = t
                c = 1
                for r, idx in rec_plan:
                    row[c:c + len(idx)] = r.out_np[idx]
                    c += len(idx)
                for r, v in bool_plan:
                    row[c] = float(getattr(r.fmu, f"get{v.type}")([r.inst.variables[v.name].valueReference])[0])
                    c += 1

            record(0, start_time)
            k_rec = 1
            jacobi = self.scheme == "jacobi"
            delayed_srcs = {src for r in seq for (src, _, d) in r.in_src if d or jacobi}
            with_other = [r for r in seq if any(d or jacobi for *_, d in r.other_in)]
            report = max(1, n_steps // 200)
            every = self.every
            for k in range(n_steps):
                t = start_time + k * h
                # the last step ends exactly at stop_time (the FMUs take a variable step)
                hk = h if k + 1 < n_steps else max(stop_time - t, 1e-4 * h)
                t_fail = t + hk
                for src in delayed_srcs:
                    src.prev_np[:] = src.out_np
                for r in with_other:
                    r.snapshot_other(jacobi)
                for r in seq:
                    current = r
                    r.gather(jacobi)
                    r.push()
                    r.step(t, hk)
                    r.pull()
                if (k + 1) % every == 0 or k + 1 == n_steps:
                    record(k_rec, t + hk)
                    k_rec += 1
                if progress and (k + 1) % report == 0:
                    progress(start_time + (k + 1) * h, stop_time)
            current = None
        except FMICallException as exc:
            if current is not None:
                current.failed = True
                current.fatal = exc.status >= 4
            name = current.inst.name if current else "?"
            why = [m for (i, s, _, m) in self.messages if i == name and s in ("discard", "error", "fatal")]
            # pythonfmu's own "Fatal py exception" line says less than the FMU's message before it
            why = [m for m in why if not m.startswith("Fatal py exception")] or why
            detail = f": {why[-1]}" if why else ""
            results = self._frame(records, cols, k_rec)
            raise SimulationError(f"{name} failed at t = {t_fail:.6g} s ({exc}){detail}", results, t_fail,
                                  name) from None
        except KeyboardInterrupt:
            raise SimulationError(f"interrupted at t = {t:.6g} s", self._frame(records, cols, k_rec), t,
                                  None) from None
        except MasterError:
            raise
        except Exception as exc:     # an FMU that cannot be loaded or instantiated
            name = current.inst.name if current else creating
            raise SimulationError(f"{name}: {type(exc).__name__}: {exc}", self._frame(records, cols, k_rec),
                                  t, name) from None
        finally:
            for r in running.values():
                try:
                    r.close()
                except Exception:
                    pass
        self.wall_time = _time.perf_counter() - t_wall
        self.steps = n_steps
        return self._frame(records, cols, k_rec)

    @staticmethod
    def _frame(records, cols, n):
        if records is None:
            return None
        return pd.DataFrame(records[:n], columns=cols)

    def _set_parameters(self, r):
        inst = r.inst
        for name, value in inst.parameters.items():
            vr = [inst.variables[name].valueReference]
            kind = inst.variables[name].type
            if kind == "Real":
                r.fmu.setReal(vr, [value])
            elif kind == "Integer":
                r.fmu.setInteger(vr, [value])
            elif kind == "Boolean":
                r.fmu.setBoolean(vr, [value])
            else:
                r.fmu.setString(vr, [value])


def _print_log(instance, status, category, message):
    if status not in ("ok",):
        print(f"[{status}] {instance}: {message}")
