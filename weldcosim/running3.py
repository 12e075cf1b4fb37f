"""An instantiated FMI 3.0 co-simulation FMU as the master's step loop sees it.

:class:`RunningFMU3` has the methods, signatures and buffers of
:class:`weldcosim.running.RunningFMU` (it is a subclass: the copying of
inputs between units, the output block and the recorders are the same), and
drives the FMU through fmpy's ``FMU3Slave``: direct calls of
``fmi3SetFloat64`` / ``fmi3DoStep`` / ``fmi3GetFloat64`` in the hot loop,
fmpy's typed calls for the rest.  Its :attr:`fmu` also answers to the FMI 2.0
names the master, the checkpoints and ``check-fmu`` call (``setupExperiment``,
``getFMUstate``, ``setReal`` ...), so they drive either version alike.

There is no in-process fast path for FMI 3.0: the same Python classes could
run in-process, but the fast path mirrors pythonfmu's (FMI 2.0) C wrapper call
by call, and FMI 3.0 FMUs take the C interface (docs/hosts.md has both speeds).
"""
from __future__ import annotations

import ctypes
import shutil
from typing import Any, Callable, Sequence

import numpy as np
from fmpy import extract
from fmpy.fmi1 import FMICallException
from fmpy.fmi3 import FMU3Slave, fmi3Boolean, fmi3Float64
from fmpy.model_description import ScalarVariable

from .running import RunningFMU, UnitCallError, logs_shown_here
from .safeio import temp_dir
from .system import Instance

__all__ = ["RunningFMU3", "Slave3"]

# contract type -> fmpy's FMU3Slave method suffix and the raw function's C type (String: none)
_FMI3: dict[str, tuple[str, type[ctypes._SimpleCData] | None]]
_FMI3 = {"Real": ("Float64", ctypes.c_double), "Integer": ("Int32", ctypes.c_int32),
         "Boolean": ("Boolean", ctypes.c_bool), "String": ("String", None)}


class Slave3(FMU3Slave):
    """fmpy's ``FMU3Slave`` that also answers to the FMI 2.0 names of the calls the master makes.

    ``setupExperiment`` keeps the start and stop time for ``enterInitializationMode`` (FMI 3.0
    passes them there); ``setReal``/``getReal`` are Float64, ``setInteger``/``getInteger`` Int32;
    the FMU-state calls keep their FMI 2.0 spelling (``getFMUstate``).

    Parameters
    ----------
    **kwargs
        Passed to ``fmpy.fmi3.FMU3Slave`` (``guid``, ``unzipDirectory``, ``modelIdentifier``,
        ``instanceName``).
    """

    start_time: float = 0.0
    stop_time: float | None = None

    def setupExperiment(self, tolerance: float | None = None, startTime: float = 0.0,
                        stopTime: float | None = None) -> None:
        """Keep the experiment for :meth:`enterInitializationMode` (no FMI call).

        Parameters
        ----------
        tolerance : float, optional
            Not used (the components take none).
        startTime : float
            [s]
        stopTime : float, optional
            [s]
        """
        self.start_time, self.stop_time = startTime, stopTime

    def enterInitializationMode(self, tolerance: float | None = None, startTime: float | None = None,
                                stopTime: float | None = None) -> None:
        """fmi3EnterInitializationMode with the experiment of :meth:`setupExperiment`.

        Parameters
        ----------
        tolerance : float, optional
        startTime, stopTime : float, optional
            [s] (default: those of :meth:`setupExperiment`).
        """
        super().enterInitializationMode(tolerance, self.start_time if startTime is None else startTime,
                                        self.stop_time if stopTime is None else stopTime)

    def setReal(self, vr: Sequence[int], values: Sequence[float]) -> None:
        """fmi3SetFloat64 (FMI 2.0's setReal).

        Parameters
        ----------
        vr : sequence of int
            Value references.
        values : sequence of float
        """
        self.setFloat64(vr, values)

    def getReal(self, vr: Sequence[int]) -> list[float]:
        """fmi3GetFloat64 (FMI 2.0's getReal).

        Parameters
        ----------
        vr : sequence of int
            Value references.

        Returns
        -------
        list of float
        """
        return self.getFloat64(vr)

    def setInteger(self, vr: Sequence[int], values: Sequence[int]) -> None:
        """fmi3SetInt32 (FMI 2.0's setInteger).

        Parameters
        ----------
        vr : sequence of int
            Value references.
        values : sequence of int
        """
        self.setInt32(vr, values)

    def getInteger(self, vr: Sequence[int]) -> list[int]:
        """fmi3GetInt32 (FMI 2.0's getInteger).

        Parameters
        ----------
        vr : sequence of int
            Value references.

        Returns
        -------
        list of int
        """
        return self.getInt32(vr)

    def getFMUstate(self) -> object:
        """fmi3GetFMUState.

        Returns
        -------
        object
            The state handle.
        """
        return self.getFMUState()

    def setFMUstate(self, state: object) -> None:
        """fmi3SetFMUState.

        Parameters
        ----------
        state : object
            From :meth:`getFMUstate` or :meth:`deSerializeFMUstate`.
        """
        self.setFMUState(state)

    def freeFMUstate(self, state: object) -> None:
        """fmi3FreeFMUState.

        Parameters
        ----------
        state : object
            From :meth:`getFMUstate`.
        """
        self.freeFMUState(state)

    def serializeFMUstate(self, state: object) -> bytes:
        """fmi3SerializeFMUState.

        Parameters
        ----------
        state : object
            From :meth:`getFMUstate`.

        Returns
        -------
        bytes
        """
        return self.serializeFMUState(state)

    def deSerializeFMUstate(self, blob: bytes) -> object:
        """fmi3DeserializeFMUState.

        Parameters
        ----------
        blob : bytes
            From :meth:`serializeFMUstate`.

        Returns
        -------
        object
            A state for :meth:`setFMUstate`.
        """
        return self.deserializeFMUState(blob)


class RunningFMU3(RunningFMU):
    """One instance of an FMI 3.0 :class:`~weldcosim.system.Instance`, extracted and loaded.

    Parameters
    ----------
    inst : Instance
        The instance to load (``inst.fmi_version == 3``).
    log : callable
        The logger ``(env, instance, status, category, message)`` of :class:`RunningFMU`
        (FMI 3.0's callback has no instance name: this class adds it).
    """

    def __init__(self, inst: Instance, log: Callable) -> None:      # noqa: D107 (the class says it)
        self.inst = inst
        self.name = inst.name
        self.unzip = extract(str(inst.path), unzipdir=temp_dir("fmu"))   # named: removed after a SIGKILL
        md = inst.md
        self.fmu = Slave3(guid=md.guid, unzipDirectory=self.unzip,
                          modelIdentifier=md.coSimulation.modelIdentifier, instanceName=inst.name)
        name = inst.name.encode()
        self._log = lambda env, status, category, message: log(env, name, status, category, message)
        self.failed = False
        self.fatal = False
        self.instantiated = False
        self.initialized = False
        outs = [v for v in md.modelVariables if v.causality == "output"]
        self.real_out = [v.name for v in outs if v.type == "Real"]
        self.other_out = [v for v in outs if v.type != "Real"]
        n = len(self.real_out)
        self.out_vr = (ctypes.c_uint * n)(*[inst.variables[v].valueReference for v in self.real_out])
        self.out_n = n
        self.out_vals = (ctypes.c_double * n)()
        self.out_np = np.ctypeslib.as_array(self.out_vals) if n else np.zeros(0)
        self.prev_np = np.zeros(n)
        self.prev_vals = self.prev_np
        self.index = {v: i for i, v in enumerate(self.real_out)}
        self.read_previously = False
        self.modifiers = None                       # manipulators' (input index, f), as RunningFMU's
        self.in_n = 0
        self.in_vals = (ctypes.c_double * 0)()
        self.in_conns = []
        self.in_src = []
        self.other_in = []
        self.other_prev = []
        self.has_previous_other = False

    # --- set-up -------------------------------------------------------------------
    def instantiate(self) -> None:
        """fmi3InstantiateCoSimulation, with logging on, and bind the hot-loop functions."""
        logs_shown_here()
        self.fmu.instantiate(loggingOn=True, logMessage=self._log)
        self.instantiated = True
        self._raw = ctypes.CDLL(self.fmu.dll._name)
        self.c = ctypes.c_void_p(self.fmu.component)
        self._in_size, self._out_size = ctypes.c_size_t(self.in_n), ctypes.c_size_t(self.out_n)
        self._set_real, self._get_real, self._do_step = (self._raw.fmi3SetFloat64, self._raw.fmi3GetFloat64,
                                                         self._raw.fmi3DoStep)
        self._step_flags = [fmi3Boolean() for _ in range(3)]
        self._last_time = fmi3Float64()
        self._step_refs = [ctypes.byref(f) for f in self._step_flags] + [ctypes.byref(self._last_time)]
        self._no_set_prior = fmi3Boolean(True)

    def _fmi(self, function: str, fn: Callable[..., Any], *args: Any, **kwargs: Any) -> Any:
        """As :meth:`RunningFMU._fmi`; a failure is named by its FMI 3.0 function (fmi2X -> fmi3X)."""
        return super()._fmi(function.replace("fmi2", "fmi3", 1), fn, *args, **kwargs)

    def set_parameters(self) -> None:
        """Set the instance's parameter values (fmpy's typed calls; once per run)."""
        for name, value in self.inst.parameters.items():
            v = self.inst.variables[name]
            suffix = _FMI3[v.type][0]
            self._fmi(f"fmi3Set{suffix}", getattr(self.fmu, f"set{suffix}"), [v.valueReference], [value])

    # --- the hot loop ---------------------------------------------------------------
    def push(self) -> None:
        """Set the inputs (fmi3SetFloat64 from the buffer, typed calls for the others).

        Raises
        ------
        UnitCallError
            When a set call returns discard or worse.
        """
        if self.in_n:
            st = self._set_real(self.c, self.in_vr, self._in_size, self.in_vals, self._in_size)
            if st > 1:
                raise UnitCallError(self, "fmi3SetFloat64", st)
        for j, (src, s_vr, d_vr, kind, prev) in enumerate(self.other_in):
            value = self.other_prev[j] if prev else None
            if value is None:
                value = src._get(kind, s_vr)
            try:
                getattr(self.fmu, f"set{_FMI3[kind][0]}")([d_vr], value)
            except FMICallException as exc:
                raise UnitCallError(self, f"fmi3Set{_FMI3[kind][0]}", exc.status) from None

    def step(self, t: float, h: float) -> None:
        """fmi3DoStep from t over h.

        Parameters
        ----------
        t : float
            Current communication point [s].
        h : float
            Communication step size [s].

        Raises
        ------
        UnitCallError
            When the FMU returns discard or worse.
        """
        st = self._do_step(self.c, ctypes.c_double(t), ctypes.c_double(h), self._no_set_prior, *self._step_refs)
        if st > 1:
            raise UnitCallError(self, "fmi3DoStep", st)

    def pull(self) -> None:
        """Read the Real outputs into the output buffer (fmi3GetFloat64).

        Raises
        ------
        UnitCallError
            When the call returns discard or worse.
        """
        if self.out_n:
            st = self._get_real(self.c, self.out_vr, self._out_size, self.out_vals, self._out_size)
            if st > 1:
                raise UnitCallError(self, "fmi3GetFloat64", st)

    def _get(self, kind: str, vr: int) -> list:
        try:
            return getattr(self.fmu, f"get{_FMI3[kind][0]}")([vr])
        except FMICallException as exc:
            raise UnitCallError(self, f"fmi3Get{_FMI3[kind][0]}", exc.status) from None

    def get_number(self, v: ScalarVariable) -> float:
        """A Boolean or Integer output as a float (for recording).

        Parameters
        ----------
        v : fmpy.model_description.ScalarVariable
            The output.

        Returns
        -------
        float

        Raises
        ------
        UnitCallError
            When the get call returns discard or worse.
        """
        return float(self._get(v.type, v.valueReference)[0])

    # --- recording ------------------------------------------------------------------
    def samplers(self, wanted: set[str] | None) -> tuple[list[str], Callable, list[str], Callable]:
        """What a recorder reads from this unit (as :meth:`RunningFMU.samplers`, through FMI 3.0).

        Parameters
        ----------
        wanted : set of str or None
            ``'inst.var'`` outputs to read (None: every Real, Boolean and Integer output).

        Returns
        -------
        (real_names, fill_real, other_names, fill_other) : tuple
            As :meth:`RunningFMU.samplers`; Boolean and Integer outputs are read with one raw
            fmi3GetBoolean / fmi3GetInt32 each.
        """
        real_names, fill_real, _, _ = super().samplers(wanted)
        others = [v for v in self.other_out if v.type in ("Boolean", "Integer")
                  and (wanted is None or f"{self.name}.{v.name}" in wanted)]
        groups = []
        for kind in ("Boolean", "Integer"):
            vs = [v for v in others if v.type == kind]
            if vs:
                suffix, ctype = _FMI3[kind]
                assert ctype is not None          # Boolean and Integer have one
                groups.append((f"fmi3Get{suffix}", ctypes.c_size_t(len(vs)),
                               (ctypes.c_uint * len(vs))(*[v.valueReference for v in vs]), len(vs),
                               (ctype * len(vs))()))
        order = [v.name for kind in ("Boolean", "Integer") for v in others if v.type == kind]

        def fill_other(row: np.ndarray, c: int) -> int:
            for function, size, vrs, k, buf in groups:
                st = getattr(self._raw, function)(self.c, vrs, size, buf, size)
                if st > 1:
                    raise UnitCallError(self, function, st)
                row[c:c + k] = buf
                c += k
            return c
        return real_names, fill_real, order, fill_other

    # --- tear-down ------------------------------------------------------------------
    def close(self) -> None:
        """Terminate (if allowed) and free the instance, release pythonfmu3's interpreter state, unload.

        pythonfmu3's binary has the exit-time double release of pythonfmu's
        (:meth:`RunningFMU.close`): released here too, while the library is loaded.
        """
        try:
            if self.instantiated and not self.fatal:
                if self.initialized and not self.failed:
                    try:
                        self.fmu.terminate()
                    except Exception:
                        pass
                self.fmu.fmi3FreeInstance(self.fmu.component)
                self.instantiated = False
            release = getattr(self.fmu.dll, "finalizePythonInterpreter", None) if self.fmu.dll else None
            if release is not None:
                release.restype = None
                release()
            if not self.instantiated:
                self.fmu.freeLibrary()
        finally:
            shutil.rmtree(self.unzip, ignore_errors=True)
