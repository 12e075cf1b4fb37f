"""A fixed-step FMI 2.0 co-simulation master on fmpy.

Domain-agnostic: it knows FMUs, variables and connections, nothing of
welding.  Usage::

    system = System()
    system.add("plant", "fmus/Plant.fmu", {"b": 0.105})
    system.connect("controller.u", "plant.u")
    system.connect("plant.y", "controller.y", delayed=False)
    result = Master(system, step=0.01).run(stop_time=10.0)
    result.data            # a DataFrame: time and every output
    result.raise_for_status()

A run is four named phases — instantiate, initialize, step loop, finish —
in :class:`Execution`; the coupling is a :class:`~weldcosim.schemes.Scheme`
(Gauss–Seidel or Jacobi, see :mod:`weldcosim.schemes`); recording and
anything else that watches the run are :mod:`~weldcosim.observers`.  A run
that stops early (an FMU refuses a step, a call fails, Ctrl-C) returns a
:class:`RunResult` saying why, with everything recorded until then.
"""
from __future__ import annotations

import gc
import math
import time as _time
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np
import pandas as pd

from .observers import Observer, Recorder, interval_steps
from .inprocess import InProcessFMU, hostable
from .running import FMI_STATUS, NonFiniteOutput, OutputBlock, RunningFMU, UnitCallError
from .schemes import SCHEMES, GaussSeidel, Jacobi, Scheme, scheme as make_scheme
from .system import Connection, Instance, MasterError, System, split_ref, unit_of

__all__ = ["Master", "Execution", "RunResult", "Timings", "SimulationError", "MAX_STEPS", "LogFunction",
           # the system and the schemes, for one import
           "System", "Instance", "Connection", "MasterError", "unit_of", "Scheme", "GaussSeidel", "Jacobi",
           "SCHEMES", "Observer", "Recorder"]

MAX_STEPS = 10**9                  # beyond this a run is a typo in step or stop time

LogFunction = Callable[[str, str, str, str], None]
"""Receives every FMU log message: ``log(instance, status, category, message)``."""


class SimulationError(MasterError):
    """A run stopped early (raised by :meth:`RunResult.raise_for_status`).

    ``result`` is the :class:`RunResult`, ``results`` its data, ``time`` and
    ``instance`` where it stopped.

    Parameters
    ----------
    message : str
        Why the run stopped.
    result : RunResult, optional
        The run's result.
    """

    def __init__(self, message: str, result: "RunResult | None" = None) -> None:
        super().__init__(message)
        self.result = result
        self.results = result.data if result is not None else None
        self.time = result.time if result is not None else None
        self.instance = result.instance if result is not None else None


@dataclass
class Timings:
    """Wall time of a run's phases [s] (each field: see its comment)."""
    instantiate: float = 0.0       # extract, load and instantiate the FMUs, set parameters
    initialize: float = 0.0        # initialization mode
    loop: float = 0.0              # the macro steps
    finish: float = 0.0            # terminate, free, clean up
    total: float = 0.0


@dataclass
class RunResult:
    """What a run produced.

    Attributes
    ----------
    status : str
        ``"completed"``, ``"stopped"`` (an FMU refused a step or a call
        failed) or ``"interrupted"`` (KeyboardInterrupt).
    data : pandas.DataFrame or None
        Columns ``time`` [s] and ``<instance>.<variable>``: what the
        recorder kept (None without a recorder, or if the run failed before
        recording started).
    time : float
        Simulated time reached [s] (for a stopped run, the end of the step that failed).
    steps : int
        Macro steps completed.
    reason : str or None
        Why the run stopped early, naming the FMU and its message.
    instance : str or None
        The instance that stopped it.
    timings : Timings
    messages : list of tuple
        Every FMU log message: (instance, status, category, message).
    """
    status: str
    data: pd.DataFrame | None
    time: float
    steps: int
    reason: str | None = None
    instance: str | None = None
    timings: Timings = field(default_factory=Timings)
    messages: list = field(default_factory=list)

    @property
    def completed(self) -> bool:
        """True if the run reached its stop time.

        Returns
        -------
        bool
        """
        return self.status == "completed"

    def raise_for_status(self) -> "RunResult":
        """Raise :class:`SimulationError` if the run did not complete; else return self.

        Returns
        -------
        RunResult
            ``self``, when it completed.

        Raises
        ------
        SimulationError
            With the reason and this result, when the run stopped early.
        """
        if not self.completed:
            raise SimulationError(self.reason or self.status, self)
        return self


def _print_log(instance: str, status: str, category: str, message: str) -> None:
    if status != "ok":
        print(f"[{status}] {instance}: {message}")


class Master:
    """Run a :class:`~weldcosim.system.System` with a fixed communication step.

    Parameters
    ----------
    system : System
        The FMUs and their connections.
    step : float
        Communication step H [s].
    scheme : str or Scheme
        ``"gauss-seidel"`` (default), ``"jacobi"`` or a :class:`~weldcosim.schemes.Scheme`.
    outputs : list of str, optional
        ``'inst.var'`` outputs the built-in recorder keeps (default: every output).
    output_interval : float, optional
        Recording interval [s], a multiple of ``step`` (default: every step).
    log : callable(instance, status, category, message), optional
        Receives the FMUs' log messages (default: print warnings and worse).
    record : bool
        Attach the in-memory :class:`~weldcosim.observers.Recorder` (default True).
    fmi_c : bool
        Drive every FMU through its C interface (default False: pythonfmu FMUs
        this interpreter can run are hosted in-process, :mod:`weldcosim.inprocess`;
        the results are the same bit for bit).

    Raises
    ------
    MasterError
        For a step that is not a positive number, an unknown scheme, an
        output interval that is not a multiple of the step, an unknown
        output, or an algebraic loop.
    """

    def __init__(self, system: System, step: float, scheme: str | Scheme = "gauss-seidel",
                 outputs: Sequence[str] | None = None, output_interval: float | None = None,
                 log: LogFunction | None = None, record: bool = True, fmi_c: bool = False) -> None:
        if isinstance(step, bool) or not (isinstance(step, (int, float)) and math.isfinite(step) and step > 0):
            raise MasterError(f"step: expected a positive number of seconds, found {step!r}")
        self.system, self.step = system, float(step)
        self.scheme = make_scheme(scheme)
        if output_interval is not None:
            try:
                interval_steps(output_interval, self.step)
            except ValueError as exc:
                raise MasterError(f"output_interval: {exc}") from None
        for ref in outputs or []:
            inst, var = split_ref(ref)
            system.instance(inst).variable(var, ("output",))
        self.outputs, self.output_interval, self.record = outputs, output_interval, record
        self.fmi_c = bool(fmi_c)
        self.order = self.scheme.order(system)
        self.log = log or _print_log

    def run(self, stop_time: float, start_time: float = 0.0,
            observers: Sequence[Observer] = ()) -> RunResult:
        """Simulate from ``start_time`` to ``stop_time`` [s].

        Parameters
        ----------
        stop_time, start_time : float
            Stop and start time [s]; the last step is shortened to end exactly at ``stop_time``.
        observers : sequence of Observer
            Attached besides the built-in recorder.

        Returns
        -------
        RunResult
            Also when the run stops early (``status`` says so).

        Raises
        ------
        MasterError
            Before any FMU runs, when the times, the step or an observer's
            settings are wrong.
        """
        recorder = Recorder(self.outputs, self.output_interval) if self.record else None
        execution = Execution(self, start_time, stop_time, [*([recorder] if recorder else []), *observers])
        result = execution.run()
        if recorder is not None:
            result.data = recorder.frame()
        return result


class Execution:
    """One run of a :class:`Master`: its phases, its units and what observers can read.

    Parameters
    ----------
    master : Master
        The master: system, step, scheme, order.
    start_time, stop_time : float
        Start and stop time [s].
    observers : sequence of Observer
        Everything that watches the run (the recorder included).

    Raises
    ------
    MasterError
        For non-finite times, no step or more than :data:`MAX_STEPS` steps
        between them, or a shortened last step an FMU cannot take.
    """

    def __init__(self, master: Master, start_time: float, stop_time: float,
                 observers: Sequence[Observer]) -> None:
        if not (math.isfinite(stop_time) and math.isfinite(start_time)):
            raise MasterError(f"stop time {stop_time} s, start time {start_time} s: expected finite times")
        self.master, self.system, self.step = master, master.system, master.step
        self.scheme, self.order = master.scheme, master.order
        self.start_time, self.stop_time = float(start_time), float(stop_time)
        # enough steps to reach stop_time (a step more rather than stopping short of it), but
        # a stop within 1e-4 of a step of a step boundary is that boundary
        n = int(math.ceil((stop_time - start_time) / self.step - 1e-4))
        if n < 1:
            raise MasterError(f"stop time {stop_time} s: expected at least one step after the start {start_time} s")
        if n > MAX_STEPS:
            raise MasterError(f"{n:.3g} macro steps of {self.step:g} s to reach {stop_time:g} s: expected at "
                              f"most {MAX_STEPS:.0e}; check the step and the stop time")
        short = stop_time - start_time - (n - 1) * self.step < self.step * (1 - 1e-4)
        rigid = [name for name, i in self.system.instances.items()
                 if short and not i.md.coSimulation.canHandleVariableCommunicationStepSize]
        if rigid:
            raise MasterError(f"stop time {stop_time:g} s is not a multiple of the step {self.step:g} s, and "
                              f"{', '.join(rigid)} cannot take a shorter last step")
        self.n_steps = n
        self.observers = list(observers)
        self.units: list[RunningFMU | InProcessFMU] = []    # in the scheme's order
        self.messages: list[tuple[str, str, str, str]] = []
        self.time = self.start_time                 # simulated time reached
        self.steps = 0                              # macro steps completed
        self.first_step = 0                         # where the loop starts (a resumed run: later)
        self.resumed_rows: np.ndarray | None = None  # a resumed run's rows before its first step
        self.timings = Timings()
        self._by_name: dict[str, RunningFMU | InProcessFMU] = {}

    # --- what observers read ------------------------------------------------------------
    def sampler(self, outputs: Sequence[str] | None = None) -> tuple[list[str], Callable[[np.ndarray], None]]:
        """Columns and a function that writes their current values into ``row[1:]``.

        Parameters
        ----------
        outputs : sequence of str, optional
            ``'inst.var'`` outputs (default: every Real, Boolean and Integer output).
            Strings are not sampled.

        Returns
        -------
        (columns, fill) : tuple
            The column names (list of str) and ``fill(row)``, which writes the
            current values into ``row[1:]`` (a float array of ``1 + len(columns)``).
        """
        wanted = set(outputs) if outputs is not None else None
        real, other, cols, other_cols = [], [], [], []
        for u in self.units:
            names, fill_real, other_names, fill_other = u.samplers(wanted)
            cols += [f"{u.name}.{v}" for v in names]
            other_cols += [f"{u.name}.{v}" for v in other_names]
            real.append(fill_real)
            if other_names:
                other.append(fill_other)
        fills = real + other
        if real and all(hasattr(f, "values") for f in fills):
            # in-process units: one copy of their joined output lists (a conversion per row, not per unit)
            lists, end = [f.values for f in fills], 1 + len(cols) + len(other_cols)

            def values() -> list:
                vals: list = []
                for get in lists:
                    vals += get()
                return vals

            def fill(row: np.ndarray) -> None:
                row[1:end] = values()
            fill.values = values      # type: ignore[attr-defined]  # the row as a list (the recorder packs it)
            return cols + other_cols, fill

        def fill(row: np.ndarray) -> None:
            c = 1
            for f in fills:
                c = f(row, c)
        return cols + other_cols, fill

    # --- the run --------------------------------------------------------------------
    def run(self) -> RunResult:
        """instantiate → initialize → step loop → finish.

        Returns
        -------
        RunResult
            Its ``data`` is filled by :meth:`Master.run`.

        Raises
        ------
        MasterError
            When an observer refuses the run in its ``prepare``.
        """
        from fmpy.fmi1 import FMICallException
        clock = _time.perf_counter
        t0 = mark = clock()
        status, reason, instance = "completed", None, None
        phase = "instantiate"

        def lap(name: str) -> None:
            nonlocal mark
            now = clock()
            setattr(self.timings, name, now - mark)
            mark = now
        try:
            self.load()
            for o in self.observers:
                o.prepare(self)
            self.instantiate()
            lap(phase)
            phase = "initialize"
            self.initialize()
            lap(phase)
            for o in self.observers:
                o.started(self)
            phase = "loop"
            self.loop()
        except FMICallException as exc:           # a typed fmpy call outside the hot loop
            unit = self._by_name.get(self._current)
            status, instance = "stopped", self._current
            reason = self._failure(UnitCallError(unit, str(exc), exc.status)) if unit else str(exc)
        except UnitCallError as exc:
            exc = self._non_finite_origin(exc)
            status, instance = "stopped", exc.unit.name
            reason = self._failure(exc)
        except KeyboardInterrupt as exc:      # Ctrl-C, or a signal turned into a stop between steps
            by = f" by {exc}" if str(exc) else ""
            status, reason = "interrupted", f"interrupted{by} at t = {self.time:.6g} s"
        except MasterError:
            self.finish()
            raise
        except Exception as exc:     # an FMU that cannot be loaded or instantiated
            status, instance = "stopped", self._current
            reason = f"{self._current}: {type(exc).__name__}: {exc}"
        lap(phase)
        self.finish()
        lap("finish")
        self.timings.total = clock() - t0
        result = RunResult(status, None, self.time, self.steps, reason, instance, self.timings, self.messages)
        for o in self.observers:
            o.finished(self, result)
        # the units' FMI logger callbacks point back here: break the cycle so that the run's
        # memory (extracted FMUs, observers' buffers) goes when the caller drops the result
        self.units.clear()
        self._by_name.clear()
        self.observers = []
        return result

    _current: str | None = None          # the instance being set up (for error messages)

    def load(self) -> None:
        """Extract each FMU, load its binary and wire its inputs (no FMI call yet)."""
        running = self._by_name
        for name in self.order:
            self._current = name
            running[name] = self._unit(self.system.instances[name])
            self.units.append(running[name])
        self._current = None
        self.outputs_block = OutputBlock(self.units)       # before the wiring: consumers read its slices
        by_dst: dict[str, list[Connection]] = {n: [] for n in running}
        for c in self.system.connections:
            by_dst[c.dst].append(c)
        for name, u in running.items():
            u.wire_inputs(by_dst[name], running, self.scheme.reads_previous)

    def instantiate(self) -> None:
        """fmi2Instantiate, fmi2SetupExperiment and the parameters, for every FMU."""
        for u in self.units:
            self._current = u.name
            u.instantiate()
            self._call(u, lambda: u.fmu.setupExperiment(startTime=self.start_time, stopTime=self.stop_time),
                       "fmi2SetupExperiment")
            u.set_parameters()
        self._current = None

    def initialize(self) -> None:
        """Initialization mode: the scheme gives the inputs their initial values
        (:meth:`Scheme.initialize <weldcosim.schemes.Scheme.initialize>`), then every FMU leaves it."""
        for u in self.units:
            self._current = u.name
            self._call(u, u.fmu.enterInitializationMode, "fmi2EnterInitializationMode")
        self._current = None
        self.scheme.initialize(self.units)
        for u in self.units:
            self._current = u.name
            self._call(u, u.fmu.exitInitializationMode, "fmi2ExitInitializationMode")
            u.initialized = True
            u.pull()
        self._current = None
        self.outputs_block.check()

    def loop(self) -> None:
        """The macro steps: the scheme advances every FMU, then the observers see the step."""
        step = self.scheme.stepper(self.units)
        observers = self.observers
        check = self.outputs_block.check if self.outputs_block.units else None   # NaN/inf in a C unit's outputs
        t0, h, stop, n = self.start_time, self.step, self.stop_time, self.n_steps
        # the loop's garbage is young: the collector need not walk what exists before it (modules,
        # FMUs, the recorder) at every full collection (gc.freeze; unfrozen after the loop)
        gc.freeze()
        try:
            for k in range(self.first_step, n):
                t = t0 + k * h
                # the last step ends exactly at stop_time (the FMUs take a variable step)
                hk = h if k + 1 < n else max(stop - t, 1e-4 * h)
                self.time = t + hk          # where a failure in this step is reported
                step(t, hk)
                if check is not None:
                    check()
                self.steps = k + 1
                for o in observers:
                    o.stepped(self, k + 1, t + hk)
        finally:
            gc.unfreeze()

    def finish(self) -> None:
        """Terminate and free every FMU that allows it, and remove the extracted files."""
        for u in self.units:
            try:
                u.close()
            except Exception:
                pass

    def _unit(self, inst: Instance) -> RunningFMU | InProcessFMU:
        """The fast path for a pythonfmu FMU whose Python imports here, else the C interface."""
        if not self.master.fmi_c and hostable(inst):
            try:
                return InProcessFMU(inst, self._message)
            except ImportError:
                pass              # the C interface reports it as pythonfmu does
        return RunningFMU(inst, self._logger)

    # --- helpers --------------------------------------------------------------------
    @staticmethod
    def _call(unit: RunningFMU, fn: Callable[[], object], name: str) -> None:
        from fmpy.fmi1 import FMICallException
        try:
            fn()
        except FMICallException as exc:
            raise UnitCallError(unit, name, exc.status) from None

    def _non_finite_origin(self, exc: UnitCallError) -> UnitCallError:
        """A NaN an FMU output in this step, which a later FMU refused as its input: name the origin."""
        block = getattr(self, "outputs_block", None)
        if block is None or isinstance(exc, NonFiniteOutput):
            return exc
        try:
            block.check()
        except NonFiniteOutput as origin:
            return origin
        return exc

    def _failure(self, exc: UnitCallError) -> str:
        unit = exc.unit
        unit.failed = True
        unit.fatal = exc.status >= 4
        why = [m for (i, s, _, m) in self.messages if i == unit.name and s in ("discard", "error", "fatal")]
        # pythonfmu's own "Fatal py exception" line says less than the FMU's message before it
        why = [m for m in why if not m.startswith("Fatal py exception")] or why
        detail = f": {why[-1]}" if why else ""
        return f"{unit.name} failed at t = {self.time:.6g} s ({exc}){detail}"

    def _logger(self, env, instance_name, status, category, message) -> None:
        self._message(instance_name.decode(errors="replace") if instance_name else "?",
                      FMI_STATUS[status] if 0 <= status < len(FMI_STATUS) else str(status),
                      category.decode(errors="replace") if category else "",
                      message.decode(errors="replace") if message else "")

    def _message(self, instance: str, status: str, category: str, message: str) -> None:
        self.messages.append((instance, status, category, message))
        self.master.log(instance, status, category, message)
