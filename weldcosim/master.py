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
(Gauss–Seidel or Jacobi, see :mod:`weldcosim.schemes`); the FMUs are
:class:`~weldcosim.unit.Unit` objects (the in-process fast path or the C
interface, alike to the master); recording and anything else that watches
the run are read-only observers, what changes inputs (events) manipulators,
and a run ends early on an observer's stop request
(:mod:`~weldcosim.observers`).  :meth:`Execution.save_state` and
``Master.run(..., initial_state=...)`` save and restore a run between macro
steps (checkpoints).  A run that stops early (an FMU refuses a step, a call
fails, Ctrl-C) returns a :class:`RunResult` saying why, with everything
recorded until then.
"""
from __future__ import annotations

import gc
import math
import time as _time
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np
import pandas as pd
from fmpy.fmi1 import FMICallException

from .observers import Manipulator, Observer, Recorder, StopRequest, interval_steps
from .inprocess import InProcessFMU, gatherer, hostable
from .running import FMI_STATUS, NonFiniteOutput, OutputBlock, RunningFMU, UnitCallError
from .running3 import RunningFMU3
from .schemes import SCHEMES, GaussSeidel, Jacobi, Scheme, scheme as make_scheme
from .system import Connection, Instance, MasterError, System, split_ref, unit_of
from .unit import Unit, UnitSnapshot, restore, snapshot

__all__ = ["Master", "Execution", "ExecutionState", "RunResult", "Timings", "SimulationError", "MAX_STEPS",
           "LogFunction", "Manipulator", "StopRequest", "Unit",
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
class ExecutionState:
    """A run between macro steps: every unit's state and the rows recorded so far.

    Attributes
    ----------
    step : int
        Macro steps completed.
    time : float
        Simulated time reached [s].
    n_steps : int
        The run's number of macro steps.
    units : dict of str to UnitSnapshot
        Instance name -> its serialized FMU state and output buffers (:func:`weldcosim.unit.snapshot`).
    rows : numpy.ndarray or None
        The recorder's rows until then (None: none).
    source : str
        Where it comes from, for messages (a checkpoint file).
    """
    step: int
    time: float
    n_steps: int
    units: dict[str, UnitSnapshot]
    rows: np.ndarray | None = None
    source: str = "saved state"


class _Stop(Exception):
    """An observer's :class:`StopRequest`, carried out of the loop."""

    def __init__(self, request: StopRequest) -> None:
        super().__init__(request.by)
        self.request = request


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
    messages: list[tuple[str, str, str, str]] = field(default_factory=list)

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


def _every(o: Observer) -> int:
    """An observer's ``stepped_every``, checked."""
    every = o.stepped_every
    if isinstance(every, bool) or not isinstance(every, int) or every < 1:
        raise MasterError(f"{type(o).__name__}.stepped_every: expected a positive integer, found {every!r}")
    return every


def _next_due(sparse: list[tuple[Observer, int]], done: int, n: int) -> int:
    """The next step after ``done`` at which one of the ``(observer, every)`` is called (the last, ``n``, at most)."""
    return min([n, *(done - done % every + every for _, every in sparse)]) if sparse else -1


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

    def run(self, stop_time: float, start_time: float = 0.0, observers: Sequence[Observer | Manipulator] = (),
            manipulators: Sequence[Manipulator] = (), initial_state: ExecutionState | None = None) -> RunResult:
        """Simulate from ``start_time`` to ``stop_time`` [s].

        Parameters
        ----------
        stop_time, start_time : float
            Stop and start time [s]; the last step is shortened to end exactly at ``stop_time``.
        observers : sequence of Observer
            Attached besides the built-in recorder (read-only; they may return a StopRequest).
            A Manipulator given here is taken as one (as events were given before).
        manipulators : sequence of Manipulator
            What changes the units' inputs between steps (:class:`weldcosim.events.Events`).
        initial_state : ExecutionState, optional
            Continue from it (a checkpoint): after initialization every unit is set to its
            saved state, and the loop goes on from its step.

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
        watchers = [o for o in observers if isinstance(o, Observer)]
        manipulators = [*manipulators, *(o for o in observers if isinstance(o, Manipulator))]
        execution = Execution(self, start_time, stop_time, [*([recorder] if recorder else []), *watchers],
                              manipulators, initial_state)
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
    manipulators : sequence of Manipulator
        What changes inputs between the steps.
    initial_state : ExecutionState, optional
        Where the run continues from.

    Raises
    ------
    MasterError
        For non-finite times, no step or more than :data:`MAX_STEPS` steps
        between them, or a shortened last step an FMU cannot take.
    """

    def __init__(self, master: Master, start_time: float, stop_time: float,
                 observers: Sequence[Observer], manipulators: Sequence[Manipulator] = (),
                 initial_state: ExecutionState | None = None) -> None:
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
        self.manipulators = list(manipulators)
        self.initial_state = initial_state
        self.units: list[Unit] = []                 # in the scheme's order
        self.messages: list[tuple[str, str, str, str]] = []
        self.time = self.start_time                 # simulated time reached
        self.steps = 0                              # macro steps completed
        self.first_step = 0                         # where the loop starts (a resumed run: later)
        self.resumed_rows: np.ndarray | None = None  # a resumed run's rows before its first step
        self.resumed_from: str | None = None         # and where they come from
        self.timings = Timings()
        self._by_name: dict[str, Unit] = {}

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
        real: list[Any] = []
        other: list[Any] = []
        cols: list[str] = []
        other_cols: list[str] = []
        for u in self.units:
            names, fill_real, other_names, fill_other = u.samplers(wanted)
            cols += [f"{u.name}.{v}" for v in names]
            other_cols += [f"{u.name}.{v}" for v in other_names]
            real.append(fill_real)
            if other_names:
                other.append(fill_other)
        fills = real + other
        if real and all(hasattr(f, "ref") for f in real) and all(hasattr(f, "values") for f in other):
            # in-process units: the row is one expression over their output sequences (a conversion per
            # row, not per unit)
            groups, calls = [(*f.ref, None) for f in real], [f.values for f in other]
            values = gatherer(groups, calls)
            end = 1 + len(cols) + len(other_cols)

            def fill_joined(row: np.ndarray) -> None:
                row[1:end] = values()
            # the row's values passed on to a call (the recorder packs them: gatherer's into)
            fill_joined.into = lambda into: gatherer(groups, calls, into)     # type: ignore[attr-defined]
            return cols + other_cols, fill_joined

        def fill(row: np.ndarray) -> None:
            c = 1
            for f in fills:
                c = f(row, c)
        return cols + other_cols, fill

    # --- state -------------------------------------------------------------------
    def save_state(self) -> ExecutionState:
        """The run as it is now, between macro steps: every unit's FMU state and buffers.

        Returns
        -------
        ExecutionState
            Without rows (the caller takes them from its recorder).
        """
        return ExecutionState(self.steps, self.time, self.n_steps, {u.name: snapshot(u) for u in self.units})

    def _check_state(self, state: ExecutionState) -> None:
        """The saved state is this run's: its steps, its time, its units and their buffers' sizes."""
        path = state.source
        if self.n_steps != state.n_steps:
            raise MasterError(f"{path}: meta.n_steps: the run has {self.n_steps} steps, the checkpoint's had "
                              f"{state.n_steps}")
        t = self.start_time + state.step * self.step
        if abs(state.time - t) > 1e-9 * max(1.0, abs(t)):
            raise MasterError(f"{path}: meta.time: expected {t!r} s (step {state.step} of {self.step:g} s), "
                              f"found {state.time!r}")
        names = sorted(u.name for u in self.units)
        if names != sorted(state.units):
            raise MasterError(f"{path}: meta.units: expected the run's instances {names}, found "
                              f"{sorted(state.units)}")
        for u in self.units:
            saved = state.units[u.name]
            for key, mine, theirs in (("out", u.out_np, saved.out), ("prev", u.prev_np, saved.prev)):
                if theirs.shape != mine.shape:
                    raise MasterError(f"{path}: {key}__{u.name}: expected {mine.shape[0]} values, found "
                                      f"{theirs.shape[0]}")

    def _restore_state(self, state: ExecutionState) -> None:
        """Set every unit to its saved state; the loop continues from the saved step."""
        for u in self.units:
            self._current = u.name
            restore(u, state.units[u.name])
        self._current = None
        self.first_step = self.steps = state.step
        self.time = state.time
        self.resumed_rows = state.rows
        self.resumed_from = state.source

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
            if self.initial_state is not None:
                self._check_state(self.initial_state)
            for o in self.observers:
                o.prepare(self)
            for m in self.manipulators:
                m.prepare(self)
            self.instantiate()
            lap(phase)
            phase = "initialize"
            self.initialize()
            if self.initial_state is not None:
                self._restore_state(self.initial_state)
            lap(phase)
            for o in self.observers:
                request = o.started(self)
                if request is not None:
                    raise _Stop(request)
            phase = "loop"
            self.loop()
        except FMICallException as exc:           # a typed fmpy call outside the hot loop
            unit = self._by_name.get(self._current) if self._current is not None else None
            status, instance = "stopped", self._current
            reason = self._failure(UnitCallError(unit, str(exc), exc.status)) if unit else str(exc)
        except _Stop as stop:                 # an observer's StopRequest, between macro steps
            req = stop.request
            status, reason = req.status, f"{req.status} by {req.by} at t = {self.time:.6g} s"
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
        for m in self.manipulators:
            m.finished(self, result)
        # the units' FMI logger callbacks point back here: break the cycle so that the run's
        # memory (extracted FMUs, observers' buffers) goes when the caller drops the result
        self.units.clear()
        self._by_name.clear()
        self.observers = []
        self.manipulators = []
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
            u.setup_experiment(self.start_time, self.stop_time)
            u.set_parameters()
        self._current = None

    def initialize(self) -> None:
        """Initialization mode: the scheme gives the inputs their initial values
        (:meth:`Scheme.initialize <weldcosim.schemes.Scheme.initialize>`), then every FMU leaves it."""
        for u in self.units:
            self._current = u.name
            u.enter_initialization_mode()
        self._current = None
        self.scheme.initialize(self.units)
        for u in self.units:
            self._current = u.name
            u.exit_initialization_mode()
            u.initialized = True
            u.pull()
        self._current = None
        self.outputs_block.check()

    def loop(self) -> None:
        """The macro steps: the manipulators set the inputs' modifiers, the scheme advances every FMU,
        then the observers see the step (and may ask to stop)."""
        step = self.scheme.stepper(self.units)
        manipulators = self.manipulators
        check = self.outputs_block.check if self.outputs_block.units else None   # NaN/inf in a C unit's outputs
        t0, h, stop, n = self.start_time, self.step, self.stop_time, self.n_steps
        # each observer's stepped after the steps it asks for (Observer.stepped_every) and the last,
        # in their order; one that does not override stepped is not called
        watching = [(o, _every(o)) for o in self.observers
                    if type(o).stepped is not Observer.stepped or "stepped" in vars(o)]
        each = [o for o, every in watching if every == 1]
        sparse = [(o, every) for o, every in watching if every > 1]
        due = _next_due(sparse, self.first_step, n)
        # the loop's garbage is young: the collector need not walk what exists before it (modules,
        # FMUs, the recorder) at every full collection (gc.freeze; unfrozen after the loop)
        gc.freeze()
        try:
            for k in range(self.first_step, n):
                t = t0 + k * h
                # the last step ends exactly at stop_time (the FMUs take a variable step)
                hk = h if k + 1 < n else max(stop - t, 1e-4 * h)
                self.time = t + hk          # where a failure in this step is reported
                for m in manipulators:
                    m.step_commencing(self, k, t)
                step(t, hk)
                if check is not None:
                    check()
                self.steps = done = k + 1
                if done == due:       # in the observers' order, those due now too
                    for o, every in watching:
                        if every == 1 or done % every == 0 or done == n:
                            request = o.stepped(self, done, t + hk)
                            if request is not None:
                                raise _Stop(request)
                    due = _next_due(sparse, done, n)
                    continue
                for o in each:
                    request = o.stepped(self, done, t + hk)
                    if request is not None:
                        raise _Stop(request)
        finally:
            gc.unfreeze()

    def finish(self) -> None:
        """Terminate and free every FMU that allows it, and remove the extracted files."""
        for u in self.units:
            try:
                u.close()
            except Exception:
                pass

    def _unit(self, inst: Instance) -> Unit:
        """The fast path for a pythonfmu FMU whose Python imports here, else the C interface (FMI 3.0: always)."""
        if inst.fmi_version == 3:
            return RunningFMU3(inst, self._logger)
        if not self.master.fmi_c and hostable(inst):
            try:
                return InProcessFMU(inst, self._message)
            except ImportError:
                pass              # the C interface reports it as pythonfmu does
        return RunningFMU(inst, self._logger)

    # --- helpers --------------------------------------------------------------------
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
