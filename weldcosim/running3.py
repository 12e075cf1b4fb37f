"""An instantiated FMI 3.0 co-simulation FMU as the master's step loop sees it.

:class:`RunningFMU3` is :class:`weldcosim.running.RunningFMU` with FMI 3.0's
function names and types (``fmi3SetFloat64`` / ``fmi3DoStep`` / ``fmi3GetFloat64``
in the hot loop, fmpy's ``FMU3Slave`` for the rest), its instantiation and its
logger.  FMI 3.0 takes the experiment's start and stop time when entering
initialization mode: :class:`Slave3` keeps FMI 2.0's ``setupExperiment`` for it.

There is no in-process fast path for FMI 3.0: the same Python classes could
run in-process, but the fast path mirrors pythonfmu's (FMI 2.0) C wrapper call
by call, and FMI 3.0 FMUs take the C interface (docs/hosts.md has both speeds).
"""
from __future__ import annotations

import ctypes
from typing import Any, Callable

from fmpy.fmi3 import FMU3Slave, fmi3Boolean, fmi3Float64

from .running import RunningFMU
from .system import Instance

__all__ = ["RunningFMU3", "Slave3"]


class Slave3(FMU3Slave):
    """fmpy's ``FMU3Slave`` with FMI 2.0's ``setupExperiment``: it keeps the start and stop time
    for ``enterInitializationMode`` (FMI 3.0 passes them there).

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


class RunningFMU3(RunningFMU):
    """One instance of an FMI 3.0 :class:`~weldcosim.system.Instance`, extracted and loaded.

    Parameters
    ----------
    inst : Instance
        The instance to load (``inst.fmi_version == 3``).
    log : callable
        The logger ``(env, instance, status, category, message)`` of :class:`RunningFMU`
        (FMI 3.0's callback has no instance name: this class adds it).

    pythonfmu3's binary has pythonfmu's exit-time double release: :meth:`RunningFMU.close`
    releases its interpreter state too.
    """

    FMI = "fmi3"
    TYPES = {"Real": ("Float64", ctypes.c_double), "Integer": ("Int32", ctypes.c_int32),
             "Boolean": ("Boolean", ctypes.c_bool), "String": ("String", None)}
    STATE = {"get": "fmi3GetFMUState", "set": "fmi3SetFMUState", "free": "fmi3FreeFMUState",
             "serialize": "fmi3SerializeFMUState", "deserialize": "fmi3DeserializeFMUState"}
    SIZED = True

    def _slave(self, inst: Instance, log: Callable[..., None]) -> Slave3:
        """:class:`Slave3`; FMI 3.0's logger has no instance name: it is added here."""
        name = inst.name.encode()
        self._log = lambda env, status, category, message: log(env, name, status, category, message)
        md = inst.md
        return Slave3(guid=md.guid, unzipDirectory=self.unzip,
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName=inst.name)

    def _instantiate(self) -> tuple[Any, ...]:
        """fmi3InstantiateCoSimulation; fmi3DoStep's noSetFMUStatePriorToCurrentPoint and its four outputs."""
        self.fmu.instantiate(loggingOn=True, logMessage=self._log)
        self._step_flags = [fmi3Boolean() for _ in range(3)]   # eventHandlingNeeded, terminate, earlyReturn
        self._last_time = fmi3Float64()
        return (fmi3Boolean(True), *[ctypes.byref(f) for f in self._step_flags], ctypes.byref(self._last_time))
