"""Observers, manipulators and stop requests: what takes part in a run besides its FMUs.

As in libcosim, the roles are apart:

- an :class:`Observer` watches, read-only.  The master calls it at four points
  of a run — :meth:`Observer.prepare` (before any FMU is instantiated: check
  and allocate), :meth:`Observer.started` (after initialization, at the start
  time, or where a resumed run starts), :meth:`Observer.stepped` (after every
  macro step) and :meth:`Observer.finished` (once, with the
  :class:`~weldcosim.master.RunResult`, also when the run stopped early).  The
  in-memory :class:`Recorder` is one; a streaming file writer, a progress bar
  or a sweep collector is another, attached with
  ``Master.run(..., observers=[...])`` and without touching the loop.
- An observer that wants the run to end returns a :class:`StopRequest` from
  ``started`` or ``stepped`` (Ctrl-C, a signal): the master ends the run
  there, between macro steps, and reports why.  It does not raise.
- A :class:`Manipulator` changes what the FMUs receive: before every macro
  step (:meth:`Manipulator.step_commencing`) it may give a unit input
  modifiers (:meth:`weldcosim.unit.Unit.set_input_modifiers`), attached with
  ``Master.run(..., manipulators=[...])``; :class:`weldcosim.events.Events` is one.
- FMU state is the :class:`~weldcosim.master.Execution`'s: ``save_state()``
  between steps (the checkpoints read it) and ``Master.run(...,
  initial_state=...)`` to start from one (a resumed run).
"""
from __future__ import annotations

import math
import struct
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Callable, Sequence

import numpy as np
import pandas as pd

from .system import MasterError

if TYPE_CHECKING:
    from .master import Execution, RunResult

__all__ = ["Observer", "Manipulator", "StopRequest", "Recorder", "interval_steps", "MAX_RECORD_BYTES"]

MAX_RECORD_BYTES = 8 * 2**30       # recorded results are kept in memory


def interval_steps(interval: float, step: float) -> int:
    """The number of macro steps in a recording interval — the one rule for it.

    Parameters
    ----------
    interval : float
        Recording (output) interval [s].
    step : float
        Communication step H [s].

    Returns
    -------
    int
        ``interval / step``, at least 1.

    Raises
    ------
    ValueError
        ``"expected a multiple of the step H s, found ... s"`` when the
        interval is not a whole number (at least 1) of steps.
    """
    ratio = interval / step
    if not math.isfinite(ratio) or ratio < 1 - 1e-9 or abs(ratio - round(ratio)) > 1e-6:
        raise ValueError(f"expected a multiple of the step {step:g} s, found {interval:g} s")
    return max(1, int(round(ratio)))


@dataclass(frozen=True)
class StopRequest:
    """An observer's request to end the run between macro steps.

    Attributes
    ----------
    by : str
        Who or what asks (``"SIGINT"``): the reason reads ``"<status> by <by> at t = ... s"``.
    status : str
        The run's status then (``"interrupted"``, as for Ctrl-C).
    """
    by: str
    status: str = "interrupted"


class Observer:
    """Base class of observers; every hook does nothing unless overridden.

    Observers read the run (:class:`~weldcosim.master.Execution`: times, units, sampler); they do
    not change inputs (a :class:`Manipulator` does) nor FMU state, and they end a run by returning
    a :class:`StopRequest` from :meth:`started` or :meth:`stepped`.

    ``stepped_every`` (a positive int, read after :meth:`started`): the master calls
    :meth:`stepped` after every step whose number is a multiple of it, and after the last
    step; 1 (the default) is after every step.  An observer that acts every few steps says
    so here, and the steps between cost it no call.
    """

    stepped_every: int = 1

    def prepare(self, execution: "Execution") -> None:
        """Before the FMUs are instantiated: check settings, allocate (may raise MasterError).

        Parameters
        ----------
        execution : Execution
            The run: times, step, units, :meth:`~weldcosim.master.Execution.sampler`.
        """

    def started(self, execution: "Execution") -> StopRequest | None:
        """After initialization: the outputs hold their values at the start time
        (a resumed run: at its checkpoint, ``execution.resumed_rows`` the rows before it).

        Parameters
        ----------
        execution : Execution
            The run.

        Returns
        -------
        StopRequest or None
            A request to end the run before its first step.
        """
        return None

    def stepped(self, execution: "Execution", step: int, time: float) -> StopRequest | None:
        """After macro step number ``step`` (1 .. n_steps), which ended at ``time`` [s].

        Parameters
        ----------
        execution : Execution
            The run.
        step : int
            Macro steps completed.
        time : float
            Simulated time reached [s].

        Returns
        -------
        StopRequest or None
            A request to end the run here.
        """
        return None

    def finished(self, execution: "Execution", result: "RunResult") -> None:
        """Once at the end, completed or not.

        Parameters
        ----------
        execution : Execution
            The run.
        result : RunResult
            Its ``data`` is not filled yet when observers are called.
        """


class Manipulator:
    """Base class of manipulators: they change the units' inputs between macro steps.

    The master calls :meth:`prepare` before any FMU is instantiated (check the settings against
    the system, may raise MasterError), :meth:`step_commencing` before every macro step (the
    manipulator sets the units' input modifiers for it, :meth:`weldcosim.unit.Unit.set_input_modifiers`)
    and :meth:`finished` once at the end.
    """

    def prepare(self, execution: "Execution") -> None:
        """Before the FMUs are instantiated: check the settings (may raise MasterError).

        Parameters
        ----------
        execution : Execution
            The run.
        """

    def step_commencing(self, execution: "Execution", step: int, time: float) -> None:
        """Before macro step ``step`` (0-based), which starts at ``time`` [s].

        Parameters
        ----------
        execution : Execution
            The run; ``execution.units`` are the units to modify.
        step : int
            The step about to be taken.
        time : float
            Its start [s].
        """

    def finished(self, execution: "Execution", result: "RunResult") -> None:
        """Once at the end, completed or not: remove the modifiers.

        Parameters
        ----------
        execution : Execution
            The run.
        result : RunResult
            Not filled yet.
        """


class Recorder(Observer):
    """Keeps outputs in memory: a row at the start, every ``interval``, and after the last step.

    Parameters
    ----------
    outputs : sequence of str, optional
        ``'inst.var'`` outputs to record (default: every Real, Boolean and Integer output).
    interval : float, optional
        Recording interval [s], a multiple of the step (default: every step).
    """

    def __init__(self, outputs: Sequence[str] | None = None, interval: float | None = None) -> None:
        self.outputs = list(outputs) if outputs is not None else None
        self.interval = interval
        self.records: np.ndarray | None = None
        self.columns: list[str] = []
        self.rows = 0
        self.every = 1
        self.n_steps = 0
        self._fill: Callable[[np.ndarray], None] = lambda row: None
        self._row: Callable[[Any, int, float], None] | None = None

    def prepare(self, execution: "Execution") -> None:
        """Check the interval and allocate every row the run will record.

        Parameters
        ----------
        execution : Execution
            The run: its step, number of steps and sampler.

        Raises
        ------
        MasterError
            When the interval is not a multiple of the step, or the rows would
            take more than :data:`MAX_RECORD_BYTES`.
        """
        try:
            self.every = interval_steps(self.interval, execution.step) if self.interval is not None else 1
        except ValueError as exc:
            raise MasterError(f"output_interval: {exc}") from None
        self.stepped_every = self.every
        self.n_steps = execution.n_steps
        cols, self._fill = execution.sampler(self.outputs)
        n_rec = -(-execution.n_steps // self.every) + 1
        size = n_rec * (1 + len(cols)) * 8
        if size > MAX_RECORD_BYTES:
            raise MasterError(f"recording {n_rec} rows of {1 + len(cols)} columns would take "
                              f"{size / 2**30:.1f} GiB: raise the output interval, record fewer outputs or "
                              f"shorten the run")
        self.records = np.full((n_rec, 1 + len(cols)), np.nan)
        self.columns = ["time", *cols]
        self.rows = 0
        # a sampler that passes the row's values on (in-process units): packed into the array in one C call,
        # as numpy would convert each value (C doubles), without numpy's per-assignment overhead
        into = getattr(self._fill, "into", None)
        self.__dict__.pop("stepped", None)        # a recorder used again: the last run's
        self._row = None
        if into is not None:
            # native doubles, as numpy keeps them (its fastest path in struct: no padding between doubles)
            self._row = into(struct.Struct(f"{1 + len(cols)}d").pack_into)   # row(buffer, offset, time)
            self._bytes = self.records.data.cast("B")
            self._row_bytes = (1 + len(cols)) * 8
            if self.every == 1:        # every step a row: one call, what stepped and _record do bound
                self.stepped = self._every_step()       # type: ignore[method-assign, assignment]

    def _every_step(self) -> Callable[["Execution", int, float], None]:
        row, buf, size = self._row, self._bytes, self._row_bytes
        assert row is not None

        def stepped(execution: "Execution", step: int, time: float) -> None:
            row(buf, self.rows * size, time)
            self.rows += 1
        return stepped

    def _record(self, time: float) -> None:
        assert self.records is not None          # allocated in prepare
        if self._row is not None:
            self._row(self._bytes, self.rows * self._row_bytes, time)
        else:
            row = self.records[self.rows]
            row[0] = time
            self._fill(row)
        self.rows += 1

    def started(self, execution: "Execution") -> None:
        """Record the first row, at the start time (a resumed run: take its rows before the checkpoint).

        Parameters
        ----------
        execution : Execution
            The run.

        Raises
        ------
        MasterError
            When a resumed run's rows do not fit (another column count, more rows than the run has).
        """
        rows = execution.resumed_rows
        if rows is None:
            self._record(execution.start_time)
            return
        assert self.records is not None
        if rows.shape[1] != self.records.shape[1] or len(rows) > len(self.records):
            raise MasterError(f"{execution.resumed_from}: rows: expected at most {len(self.records)} rows of "
                              f"{self.records.shape[1]} columns, found {rows.shape[0]} of {rows.shape[1]}")
        self.records[:len(rows)] = rows
        self.rows = len(rows)

    def stepped(self, execution: "Execution", step: int, time: float) -> None:
        """Record a row every ``interval`` and after the last step.

        Parameters
        ----------
        execution : Execution
            The run.
        step : int
            Macro steps completed.
        time : float
            Simulated time reached [s].
        """
        if step % self.every == 0 or step == self.n_steps:
            self._record(time)

    def frame(self) -> pd.DataFrame | None:
        """The recorded rows as a DataFrame.

        Returns
        -------
        pandas.DataFrame or None
            Columns ``time`` [s] and ``<instance>.<variable>``; None if the run
            never got as far as allocating the rows.
        """
        if self.records is None:
            return None
        # a view of the rows, not a copy (pandas copies an array by default): one copy of the run in memory
        return pd.DataFrame(self.records[:self.rows], columns=self.columns, copy=False)
