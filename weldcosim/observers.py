"""Observers: what watches a run without being part of its loop.

The master calls every observer at four points of a run —
:meth:`Observer.prepare` (before any FMU is instantiated: check and
allocate), :meth:`Observer.started` (after initialization, at the start
time), :meth:`Observer.stepped` (after every macro step) and
:meth:`Observer.finished` (once, with the :class:`~weldcosim.master.RunResult`,
also when the run stopped early).  The in-memory :class:`Recorder` is one;
a streaming file writer, a progress bar or a sweep collector is another,
attached with ``Master.run(..., observers=[...])`` and without touching the
loop.
"""
from __future__ import annotations

import math
import struct
from typing import TYPE_CHECKING, Sequence

import numpy as np
import pandas as pd

from .system import MasterError

if TYPE_CHECKING:
    from .master import Execution, RunResult

__all__ = ["Observer", "Recorder", "interval_steps", "MAX_RECORD_BYTES"]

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


class Observer:
    """Base class of observers; every hook does nothing unless overridden."""

    def prepare(self, execution: "Execution") -> None:
        """Before the FMUs are instantiated: check settings, allocate (may raise MasterError).

        Parameters
        ----------
        execution : Execution
            The run: times, step, units, :meth:`~weldcosim.master.Execution.sampler`.
        """

    def started(self, execution: "Execution") -> None:
        """After initialization: the outputs hold their values at the start time.

        Parameters
        ----------
        execution : Execution
            The run.
        """

    def stepped(self, execution: "Execution", step: int, time: float) -> None:
        """After macro step number ``step`` (1 .. n_steps), which ended at ``time`` [s].

        Parameters
        ----------
        execution : Execution
            The run.
        step : int
            Macro steps completed.
        time : float
            Simulated time reached [s].
        """

    def finished(self, execution: "Execution", result: "RunResult") -> None:
        """Once at the end, completed or not.

        Parameters
        ----------
        execution : Execution
            The run.
        result : RunResult
            Its ``data`` is not filled yet when observers are called.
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
        self._values = None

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
        # a sampler that gives the row as a list (in-process units): packed into the array in one C call,
        # as numpy would convert each value (C doubles), without numpy's per-assignment overhead
        self._values = getattr(self._fill, "values", None)
        if self._values is not None:
            self._pack = struct.Struct(f"={1 + len(cols)}d").pack_into
            self._bytes = self.records.data.cast("B")
            self._row_bytes = (1 + len(cols)) * 8

    def _record(self, time: float) -> None:
        if self._values is not None:
            self._pack(self._bytes, self.rows * self._row_bytes, time, *self._values())
        else:
            row = self.records[self.rows]
            row[0] = time
            self._fill(row)
        self.rows += 1

    def started(self, execution: "Execution") -> None:
        """Record the first row, at the start time.

        Parameters
        ----------
        execution : Execution
            The run.
        """
        self._record(execution.start_time)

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
