"""An instantiated FMU as the master's step loop sees it.

Preallocated ctypes buffers for its Real inputs and outputs, and direct
calls of ``fmi2SetReal`` / ``fmi2DoStep`` / ``fmi2GetReal`` through the
shared library (fmpy's typed wrappers cost about twice as much per call).
Every failed FMI call raises :class:`UnitCallError`, which names the unit, so
the master knows who failed without tracking it in the hot loop.
"""
from __future__ import annotations

import ctypes
import math
import os
import shutil
from typing import TYPE_CHECKING, Any, Callable, Sequence

import numpy as np
from fmpy import calloc, extract, free
from fmpy.fmi1 import FMICallException
from fmpy.model_description import ScalarVariable
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2True)

from .contract import STOP_TO_STDERR_ENV
from .system import Connection, Instance
from .safeio import temp_dir

if TYPE_CHECKING:
    from .unit import InputModifier, Sampler, Unit

__all__ = ["RunningFMU", "fmpy_method", "UnitCallError", "NonFiniteOutput", "OutputBlock", "first_non_finite",
           "logs_shown_here", "FMI_STATUS"]

FMI_STATUS = ("ok", "warning", "discard", "error", "fatal", "pending")
_TRUE = ctypes.c_int(fmi2True)
"""The names of the FMI 2.0 status codes, by value."""


class UnitCallError(Exception):
    """An FMI call of ``unit`` returned ``status`` (discard or worse).

    Parameters
    ----------
    unit : Unit
        The FMU that failed.
    function : str
        The FMI function (``"fmi2DoStep"``).
    status : int
        The status it returned (an index of :data:`FMI_STATUS`).
    """

    def __init__(self, unit: "Unit", function: str, status: int) -> None:
        name = FMI_STATUS[status] if 0 <= status < len(FMI_STATUS) else str(status)
        super().__init__(f"{function} returned {name}")
        self.unit, self.function, self.status = unit, function, status


class NonFiniteOutput(UnitCallError):
    """An output of ``unit`` read by the master is NaN or infinite: the run stops there.

    Parameters
    ----------
    unit : RunningFMU or InProcessFMU
        The FMU whose output it is.
    variable : str
        The output's name.
    value : float
        What was read.
    """

    def __init__(self, unit: "Unit", variable: str, value: float) -> None:
        Exception.__init__(self, f"output {variable} = {value} is not finite")
        self.unit, self.function, self.status = unit, "fmi2GetReal", 2     # as a discard: terminate allowed
        self.variable, self.value = variable, value


def first_non_finite(unit: "Unit", values: Sequence[float] | np.ndarray) -> NonFiniteOutput | None:
    """The first non-finite value of a unit's Real outputs, as the error naming it (None: all finite).

    Parameters
    ----------
    unit : RunningFMU or InProcessFMU
        Its ``real_out`` names the values.
    values : sequence of float or numpy.ndarray
        Its Real outputs, in ``real_out`` order.

    Returns
    -------
    NonFiniteOutput or None
    """
    bad = np.flatnonzero(~np.isfinite(np.asarray(values, dtype=float)))
    return NonFiniteOutput(unit, unit.real_out[bad[0]], float(values[bad[0]])) if bad.size else None


class OutputBlock:
    """The Real output buffers of the C-interface units as slices of one array.

    ``fmi2GetReal`` writes into the slices, so one numpy check of the whole block per macro
    step (:meth:`check`) finds a NaN or an infinity in any output, without a Python loop over
    the variables in the hot loop.  Must be made before the inputs are wired.

    Parameters
    ----------
    units : sequence of Unit
        The run's units in step order; those that are :class:`RunningFMU` with Real outputs join.
    """

    def __init__(self, units: Sequence["Unit"]) -> None:
        self.units: list[RunningFMU] = [u for u in units if isinstance(u, RunningFMU) and u.out_n]
        self.values = np.zeros(sum(u.out_n for u in self.units))
        offset = 0
        for u in self.units:
            u.out_vals = (ctypes.c_double * u.out_n).from_buffer(self.values.data, offset * 8)
            u.out_np = self.values[offset:offset + u.out_n]
            offset += u.out_n

    def check(self) -> None:
        """Raise for the first non-finite output, in step order.

        Raises
        ------
        NonFiniteOutput
            Naming the unit and the variable.
        """
        if not math.isfinite(self.values.sum()):      # one numpy reduction; an overflow finds no culprit
            for u in self.units:
                exc = first_non_finite(u, u.out_np)
                if exc is not None:
                    raise exc



def logs_shown_here() -> None:
    """Tell our component FMUs in this process that the master shows their log messages.

    They then leave stderr alone (elsewhere they also write why they refuse a step there:
    :data:`weldcosim.contract.STOP_TO_STDERR_ENV`).
    """
    os.environ[STOP_TO_STDERR_ENV] = "0"


def fmpy_method(fmu: Any, function: str) -> Callable[..., Any]:
    """fmpy's typed call of an FMI function: its C name without the ``fmi2``/``fmi3`` prefix, lower initial.

    Parameters
    ----------
    fmu : fmpy.fmi2.FMU2Slave or fmpy.fmi3.FMU3Slave
    function : str
        The C name (``"fmi2GetFMUstate"`` -> ``getFMUstate``).

    Returns
    -------
    callable
    """
    return getattr(fmu, function[4].lower() + function[5:])


class RunningFMU:
    """One instance of a :class:`~weldcosim.system.Instance`, extracted and loaded: a
    :class:`~weldcosim.unit.Unit` through the FMU's C interface.

    The FMI version's names are class attributes (:class:`weldcosim.running3.RunningFMU3` sets
    FMI 3.0's); every call is named by its C function, fmpy's typed calls derive from it
    (:func:`fmpy_method`).

    Parameters
    ----------
    inst : Instance
        The instance to load.
    log : callable
        The FMI logger callback ``(env, instance, status, category, message)``.
    """

    FMI = "fmi2"
    """The prefix of the version's C functions."""
    TYPES: dict[str, tuple[str, type[ctypes._SimpleCData] | None]] = {
        "Real": ("Real", ctypes.c_double), "Integer": ("Integer", ctypes.c_int),
        "Boolean": ("Boolean", ctypes.c_int), "String": ("String", None)}
    """Contract type -> the version's type name in get/set calls and its C type (String: not read raw)."""
    STATE = {"get": "fmi2GetFMUstate", "set": "fmi2SetFMUstate", "free": "fmi2FreeFMUstate",
             "serialize": "fmi2SerializeFMUstate", "deserialize": "fmi2DeSerializeFMUstate"}
    """The FMU-state functions (their spelling differs between versions)."""
    SIZED = False
    """Array get/set calls also take the number of values (FMI 3.0)."""

    def __init__(self, inst: Instance, log: Callable[..., None]) -> None:
        self.inst = inst
        self.name = inst.name
        self.unzip = extract(str(inst.path), unzipdir=temp_dir("fmu"))   # named: removed after a SIGKILL
        self.fmu = self._slave(inst, log)
        self.failed = False       # a call failed: do not terminate
        self.fatal = False        # fmi2Fatal: FMI allows no further call, not even freeInstance
        self.instantiated = False
        self.initialized = False  # left initialization mode: terminate is allowed
        outs = [v for v in inst.md.modelVariables if v.causality == "output"]
        self.real_out = [v.name for v in outs if v.type == "Real"]
        self.other_out = [v for v in outs if v.type != "Real"]
        n = len(self.real_out)
        self.out_vr = (ctypes.c_uint * n)(*[inst.variables[v].valueReference for v in self.real_out])
        self.out_n = n
        self.out_vals: Any = (ctypes.c_double * n)()       # ctypes arrays: indexed like a list of float
        self.out_np = np.ctypeslib.as_array(self.out_vals) if n else np.zeros(0)
        self.prev_np = np.zeros(n)                  # outputs at the start of the macro step
        self.prev_vals = self.prev_np               # the name the in-process units read it by
        self.index = {name: i for i, name in enumerate(self.real_out)}
        self.read_previously = False                # some input reads prev_np
        self.modifiers: list[tuple[int, InputModifier]] | None = None   # manipulators' (input index, f)
        self.in_n = 0
        self.in_vr: Any = (ctypes.c_uint * 0)()
        self.in_vals: Any = (ctypes.c_double * 0)()
        self.in_conns: list[Connection] = []
        self.in_src: list[tuple[Unit, int, bool]] = []
        self.other_in: list[tuple[Any, int, int, str, bool]] = []
        self.other_prev: list[Any] = []
        self.has_previous_other = False
        real = self.TYPES["Real"][0]
        self._set_name, self._get_name = f"{self.FMI}Set{real}", f"{self.FMI}Get{real}"

    def _slave(self, inst: Instance, log: Callable[..., None]) -> Any:
        """fmpy's slave of the version, and the logger it will be instantiated with."""
        md = inst.md
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = fmi2CallbackLoggerTYPE(log)
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        try:
            from fmpy.logging import addLoggerProxy
            addLoggerProxy(ctypes.byref(self.callbacks))
        except Exception:   # formatting of variadic messages only; plain messages still arrive
            pass
        return FMU2Slave(guid=md.guid, unzipDirectory=self.unzip,
                         modelIdentifier=md.coSimulation.modelIdentifier, instanceName=inst.name)

    def _instantiate(self) -> tuple[Any, ...]:
        """The version's instantiate call; returns what its DoStep takes after t and h."""
        self.fmu.instantiate(callbacks=self.callbacks, loggingOn=True)
        return (_TRUE,)                 # noSetFMUStatePriorToCurrentPoint

    # --- set-up -------------------------------------------------------------------
    def instantiate(self) -> None:
        """As :meth:`weldcosim.unit.Unit.instantiate`; binds the library's hot-loop functions."""
        logs_shown_here()
        self._step_tail = self._instantiate()
        self.instantiated = True
        # the library's functions again, without fmpy's argtypes: the hot loop passes arguments
        # converted once (ctypes objects), which saves converting them on every call
        self._raw = ctypes.CDLL(self.fmu.dll._name)
        self.c = ctypes.c_void_p(self.fmu.component)
        self._in_size, self._out_size = ctypes.c_size_t(self.in_n), ctypes.c_size_t(self.out_n)
        # the wiring precedes instantiation: the buffers are final
        sized_in, sized_out = ((self._in_size,), (self._out_size,)) if self.SIZED else ((), ())
        self._set_args = (self.c, self.in_vr, self._in_size, self.in_vals, *sized_in)
        self._get_args = (self.c, self.out_vr, self._out_size, self.out_vals, *sized_out)
        self._set_real, self._get_real = getattr(self._raw, self._set_name), getattr(self._raw, self._get_name)
        self._do_step = getattr(self._raw, f"{self.FMI}DoStep")

    def _fmi(self, function: str, fn: Callable[..., Any], *args: Any, **kwargs: Any) -> Any:
        """A typed fmpy call outside the hot loop; its failure as :class:`UnitCallError`."""
        try:
            return fn(*args, **kwargs)
        except FMICallException as exc:
            raise UnitCallError(self, function, exc.status) from None

    def setup_experiment(self, start_time: float, stop_time: float | None) -> None:
        """As :meth:`weldcosim.unit.Unit.setup_experiment`."""
        self._fmi(f"{self.FMI}SetupExperiment", self.fmu.setupExperiment, startTime=start_time, stopTime=stop_time)

    def enter_initialization_mode(self) -> None:
        """As :meth:`weldcosim.unit.Unit.enter_initialization_mode`."""
        self._fmi(f"{self.FMI}EnterInitializationMode", self.fmu.enterInitializationMode)

    def exit_initialization_mode(self) -> None:
        """As :meth:`weldcosim.unit.Unit.exit_initialization_mode`."""
        self._fmi(f"{self.FMI}ExitInitializationMode", self.fmu.exitInitializationMode)

    def set_parameters(self) -> None:
        """As :meth:`weldcosim.unit.Unit.set_parameters`: fmpy's typed calls (once per run)."""
        for name, value in self.inst.parameters.items():
            v = self.inst.variables[name]
            function = f"{self.FMI}Set{self.TYPES[v.type][0]}"
            self._fmi(function, fmpy_method(self.fmu, function), [v.valueReference], [value])

    def set_input_modifiers(self, modifiers: Sequence[tuple[int, "InputModifier"]]) -> None:
        """As :meth:`weldcosim.unit.Unit.set_input_modifiers`."""
        self.modifiers = list(modifiers) or None

    def wire_inputs(self, conns: Sequence[Connection], running: dict[str, "Unit"],
                    reads_previous: Callable[[Connection], bool]) -> None:
        """As :meth:`weldcosim.unit.Unit.wire_inputs`."""
        variables = self.inst.variables
        real = [c for c in conns if variables[c.dst_var].type == "Real"]
        # Integer, Boolean, String connections: rare, through fmpy's typed calls
        self.other_in = []
        for c in conns:
            kind = variables[c.dst_var].type
            if kind != "Real":
                src = running[c.src]
                self.other_in.append((src, src.inst.variables[c.src_var].valueReference,
                                      variables[c.dst_var].valueReference, kind, reads_previous(c)))
        self.other_prev = [None] * len(self.other_in)
        n = len(real)
        self.in_vr = (ctypes.c_uint * n)(*[variables[c.dst_var].valueReference for c in real])
        self.in_vals = (ctypes.c_double * n)()
        self.in_n = n
        self.in_conns = real
        self.in_src = []
        for c in real:
            src, prev = running[c.src], reads_previous(c)
            src.read_previously |= prev
            self.in_src.append((src, src.index[c.src_var], prev))
        self.has_previous_other = any(prev for *_, prev in self.other_in)

    # --- the hot loop ---------------------------------------------------------------
    def keep_previous(self) -> None:
        """As :meth:`weldcosim.unit.Unit.keep_previous`."""
        self.prev_np[:] = self.out_np

    def snapshot_other(self) -> None:
        """As :meth:`weldcosim.unit.Unit.snapshot_other`."""
        for j, (src, s_vr, _, kind, prev) in enumerate(self.other_in):
            if prev:
                self.other_prev[j] = src._get(kind, s_vr)

    @property
    def prev_list(self) -> list[float]:
        """As :attr:`weldcosim.unit.Unit.prev_list`"""
        return self.prev_np.tolist()

    def exchange(self) -> None:
        """As :meth:`weldcosim.unit.Unit.exchange`."""
        self.gather()
        self.push()

    def gather(self) -> None:
        """As :meth:`weldcosim.unit.Unit.gather`."""
        vals = self.in_vals
        for j, (src, i, prev) in enumerate(self.in_src):
            vals[j] = src.prev_np[i] if prev else src.out_vals[i]
        if self.modifiers is not None:              # manipulators acting on this step (weldcosim.events)
            for j, modify in self.modifiers:
                vals[j] = modify(vals[j])

    def push(self) -> None:
        """As :meth:`weldcosim.unit.Unit.push`: one raw set call of the Real buffer, fmpy's typed calls
        for the others."""
        if self.in_n:
            st = self._set_real(*self._set_args)
            if st > 1:
                raise UnitCallError(self, self._set_name, st)
        for j, (src, s_vr, d_vr, kind, prev) in enumerate(self.other_in):
            value = self.other_prev[j] if prev else None
            if value is None:           # not read at the start of a step (initialization): as it is now
                value = src._get(kind, s_vr)
            function = f"{self.FMI}Set{self.TYPES[kind][0]}"
            try:
                fmpy_method(self.fmu, function)([d_vr], value)
            except FMICallException as exc:
                raise UnitCallError(self, function, exc.status) from None

    def step(self, t: float, h: float) -> None:
        """As :meth:`weldcosim.unit.Unit.step`."""
        st = self._do_step(self.c, ctypes.c_double(t), ctypes.c_double(h), *self._step_tail)
        if st > 1:
            raise UnitCallError(self, f"{self.FMI}DoStep", st)

    def cycle(self, t: float, h: float) -> None:
        """As :meth:`weldcosim.unit.Unit.cycle`: the three calls, one after the other."""
        self.exchange()
        self.step(t, h)
        self.pull()

    def cycler(self) -> Callable[[float, float], None]:
        """As :meth:`weldcosim.unit.Unit.cycler`: :meth:`cycle` itself."""
        return self.cycle

    def pull(self) -> None:
        """As :meth:`weldcosim.unit.Unit.pull`: one raw get call into the buffer (the run's
        :class:`OutputBlock` checks it)."""
        if self.out_n:
            st = self._get_real(*self._get_args)
            if st > 1:
                raise UnitCallError(self, self._get_name, st)

    def _get(self, kind: str, vr: int) -> list[Any]:
        function = f"{self.FMI}Get{self.TYPES[kind][0]}"
        try:
            return list(fmpy_method(self.fmu, function)([vr]))
        except FMICallException as exc:
            raise UnitCallError(self, function, exc.status) from None

    def get_value(self, kind: str, vr: int) -> list[Any]:
        """As :meth:`weldcosim.unit.Unit.get_value`: fmpy's typed get call."""
        return self._get(kind, vr)

    def get_number(self, v: ScalarVariable) -> float:
        """As :meth:`weldcosim.unit.Unit.get_number`."""
        return float(self._get(v.type, v.valueReference)[0])

    # --- recording ------------------------------------------------------------------
    def samplers(self, wanted: set[str] | None) -> "Sampler":
        """As :meth:`weldcosim.unit.Unit.samplers`: Real outputs are copied from the last :meth:`pull`,
        Boolean and Integer ones read with one raw get call per type."""
        idx = [i for i, v in enumerate(self.real_out) if wanted is None or f"{self.name}.{v}" in wanted]
        n = len(idx)
        take = np.array(idx, dtype=np.intp)
        whole = idx == list(range(self.out_n))

        def fill_real(row: np.ndarray, c: int) -> int:
            if whole:
                row[c:c + n] = self.out_np
            else:
                np.take(self.out_np, take, out=row[c:c + n])
            return c + n
        others = [v for v in self.other_out if v.type in ("Boolean", "Integer")
                  and (wanted is None or f"{self.name}.{v.name}" in wanted)]
        groups = []
        for kind in ("Boolean", "Integer"):
            vs = [v for v in others if v.type == kind]
            if vs:
                fmi_type, ctype = self.TYPES[kind]
                assert ctype is not None          # Boolean and Integer have one
                size = ctypes.c_size_t(len(vs))
                groups.append((f"{self.FMI}Get{fmi_type}", (size, size) if self.SIZED else (size,),
                               (ctypes.c_uint * len(vs))(*[v.valueReference for v in vs]), len(vs),
                               (ctype * len(vs))()))
        order = [v.name for kind in ("Boolean", "Integer") for v in others if v.type == kind]

        def fill_other(row: np.ndarray, c: int) -> int:
            for function, (size, *n_values), vrs, k, buf in groups:
                st = getattr(self._raw, function)(self.c, vrs, size, buf, *n_values)
                if st > 1:
                    raise UnitCallError(self, function, st)
                row[c:c + k] = buf
                c += k
            return c
        return [self.real_out[i] for i in idx], fill_real, order, fill_other

    # --- FMU state ------------------------------------------------------------------
    def get_state(self) -> object:
        """As :meth:`weldcosim.unit.Unit.get_state`."""
        return self._fmi(self.STATE["get"], fmpy_method(self.fmu, self.STATE["get"]))

    def set_state(self, state: object) -> None:
        """As :meth:`weldcosim.unit.Unit.set_state`."""
        self._fmi(self.STATE["set"], fmpy_method(self.fmu, self.STATE["set"]), state)
        self.pull()

    def free_state(self, state: object) -> None:
        """As :meth:`weldcosim.unit.Unit.free_state`."""
        self._fmi(self.STATE["free"], fmpy_method(self.fmu, self.STATE["free"]), state)

    def restore_outputs(self, out: np.ndarray, prev: np.ndarray) -> None:
        """As :meth:`weldcosim.unit.Unit.restore_outputs`."""
        self.out_np[:] = out
        self.prev_np[:] = prev

    def serialize_state(self, state: object) -> bytes:
        """As :meth:`weldcosim.unit.Unit.serialize_state`."""
        return bytes(self._fmi(self.STATE["serialize"], fmpy_method(self.fmu, self.STATE["serialize"]), state))

    def deserialize_state(self, blob: bytes) -> object:
        """As :meth:`weldcosim.unit.Unit.deserialize_state`."""
        return self._fmi(self.STATE["deserialize"], fmpy_method(self.fmu, self.STATE["deserialize"]), blob)

    # --- tear-down ------------------------------------------------------------------
    def close(self) -> None:
        """As :meth:`weldcosim.unit.Unit.close`; also releases pythonfmu's interpreter state before unloading.

        pythonfmu's binary keeps a global ``shared_ptr<PyState>`` that its
        static destructor releases at exit and its ``finalizePythonInterpreter``
        (an ELF destructor) releases again afterwards, on the destroyed pointer:
        a double release that corrupts the heap at process exit ("corrupted
        double-linked list", exit 134) whenever the library is still loaded
        then — and glibc never unloads the first one (it defines
        ``STB_GNU_UNIQUE`` symbols).  Releasing it here, while the library is
        loaded and no instance of it is left, leaves both exit-time releases
        with a null pointer.
        """
        try:
            if self.instantiated and not self.fatal:
                if self.initialized and not self.failed:
                    try:
                        self.fmu.terminate()
                    except Exception:
                        pass
                getattr(self.fmu, f"{self.FMI}FreeInstance")(self.fmu.component)
                self.instantiated = False
            release = getattr(self.fmu.dll, "finalizePythonInterpreter", None) if self.fmu.dll else None
            if release is not None:
                release.restype = None
                release()
            if not self.instantiated:       # a fatal instance is never freed, so its library stays
                self.fmu.freeLibrary()
        finally:
            shutil.rmtree(self.unzip, ignore_errors=True)
