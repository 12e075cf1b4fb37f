"""Results that survive every stop: a streaming file writer and atomic file writes.

:class:`CSVWriter` is an :class:`~weldcosim.observers.Observer` that writes
the run's rows to a CSV file as the run goes, in chunks of ``chunk_rows``
rows (and at least every ``flush_s`` seconds of wall time), so a run killed
by SIGTERM, SIGINT, SIGKILL or a crash leaves a readable file up to the last
chunk (a SIGKILL in the middle of a chunk's write can leave that chunk cut, its last
row torn).  A write error (a full disk, a directory in the way) does not stop
the run: the writer stops writing, keeps the error in :attr:`CSVWriter.error`
and the caller reports it.  Usage::

    writer = CSVWriter("runs/x/results.csv", interval=0.01)
    result = Master(system, 0.001).run(10.0, observers=[writer])
    if writer.error: ...

Atomic whole-file writes are :mod:`weldcosim.safeio`'s (:func:`write_atomic` is
re-exported here for the callers that import it from this module).
"""
from __future__ import annotations

import os
import threading
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Sequence

import numpy as np
import pandas as pd

from .observers import Observer, interval_steps
from .safeio import open_nofollow, write_atomic
from .system import MasterError

if TYPE_CHECKING:
    import pandas as pd

    from .master import Execution, RunResult

__all__ = ["CSVWriter", "write_atomic", "read_results", "FLOAT_FORMAT"]

FLOAT_FORMAT = "%.17g"
"""How floats are written to CSV: 17 significant digits, enough for every float64, so the file is
lossless: ``float(text)`` gives the recorded value back bit for bit, and so does :func:`read_results`
(pandas before 3 needs its round-trip parser for that)."""


def read_results(path: str | Path, **kwargs: object) -> "pd.DataFrame":
    """Read a ``results.csv`` back exactly as it was recorded (every float bit for bit).

    Parameters
    ----------
    path : str or Path
        The file :class:`CSVWriter` wrote.
    **kwargs
        Passed to :func:`pandas.read_csv` (``usecols``, ``nrows``).

    Returns
    -------
    pandas.DataFrame
        Columns ``time`` and ``<instance>.<variable>``, every value bit-identical to the run's.
    """
    if int(pd.__version__.split(".")[0]) < 3:       # pandas 3 parses exactly by default (and deprecates this)
        kwargs.setdefault("float_precision", "round_trip")
    return pd.read_csv(path, **kwargs)


class CSVWriter(Observer):
    """Streams recorded rows to a CSV file: a row at the start, every ``interval``, and after the last step.

    Parameters
    ----------
    path : str or Path
        The CSV file (created or truncated when the run starts).
    outputs : sequence of str, optional
        ``'inst.var'`` outputs to write (default: every Real, Boolean and Integer output).
    interval : float, optional
        Row interval [s], a multiple of the step (default: every step).
    chunk_rows : int
        Rows buffered before they are written.
    flush_s : float
        Wall time [s] after which a partial chunk is written anyway.

    Attributes
    ----------
    rows : int
        Rows written so far.
    error : str or None
        The first write error (the writer stops writing then), naming the file.
    """

    def __init__(self, path: str | Path, outputs: Sequence[str] | None = None, interval: float | None = None,
                 chunk_rows: int = 1000, flush_s: float = 2.0) -> None:
        self.path = Path(path)
        self.outputs = list(outputs) if outputs is not None else None
        self.interval, self.chunk_rows, self.flush_s = interval, max(1, int(chunk_rows)), flush_s
        self.rows = 0
        self.error: str | None = None
        self._fh: Any = None              # the open results.csv (binary, unbuffered) or None
        self._buf = np.empty((0, 0))           # allocated in prepare
        self._line = ""                       # one row's format (prepare)
        self._n = 0
        self._last = 0.0
        self._lock = threading.Lock()      # the watchdog thread may flush while the run is stuck in an FMU

    def prepare(self, execution: "Execution") -> None:
        """Check the interval and open the file with its header.

        Parameters
        ----------
        execution : Execution
            The run: its step, number of steps and sampler.

        Raises
        ------
        MasterError
            When the interval is not a multiple of the step.
        """
        try:
            self.every = interval_steps(self.interval, execution.step) if self.interval is not None else 1
        except ValueError as exc:
            raise MasterError(f"output_interval: {exc}") from None
        self.stepped_every = self.every
        self.n_steps = execution.n_steps
        cols, self._fill = execution.sampler(self.outputs)
        self.columns = ["time", *cols]
        self._buf = np.full((self.chunk_rows, len(self.columns)), np.nan)
        self._line = ",".join([FLOAT_FORMAT] * len(self.columns)) + "\n"
        self._n = self.rows = 0
        self._guard(self._open)

    def _open(self) -> None:
        # a planted link at results.csv is refused, not truncated through
        self._fh = open(open_nofollow(self.path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC), "wb", buffering=0)
        self._fh.write((",".join(self.columns) + "\n").encode())
        self._last = time.monotonic()

    def _guard(self, fn: Callable[[], object]) -> None:
        if self.error is not None:
            return
        try:
            fn()
        except OSError as exc:
            self.error = f"{self.path}: cannot write ({exc.strerror or exc})"
            self._close()

    def _close(self) -> None:
        fh, self._fh = self._fh, None
        if fh is not None:
            try:
                fh.close()
            except OSError as exc:
                if self.error is None:
                    self.error = f"{self.path}: cannot write ({exc.strerror or exc})"

    def _row(self, t: float) -> None:
        if self._fh is None:
            return
        with self._lock:
            row = self._buf[self._n]
            row[0] = t
            self._fill(row)
            self._n += 1
            if self._n == self.chunk_rows or time.monotonic() - self._last > self.flush_s:
                self._guard(self.flush)

    def flush_now(self, timeout: float = 5.0) -> int:
        """Write the rows buffered so far, from any thread (a run that must end now).

        Parameters
        ----------
        timeout : float
            Wall time [s] to wait for the run's thread to finish writing a row.

        Returns
        -------
        int
            The rows on disk.
        """
        if self._lock.acquire(timeout=timeout):
            try:
                self._guard(self.flush)
            finally:
                self._lock.release()
        return self.rows

    def flush(self) -> None:
        """Write the buffered rows and flush them to the operating system.

        Raises
        ------
        OSError
            When the file cannot be written (inside a run, :attr:`error` keeps it instead).
        """
        if self._fh is None or self._n == 0:
            return
        # each row as np.savetxt writes it (``fmt % tuple(row)``), without it: savetxt makes a class per call,
        # whose reference cycle keeps the chunk's StringIO alive until a full collection (134 of them, 18.8 MiB,
        # at the end of 280 s recorded every step). Whole lines in one write: a kill between chunks leaves only
        # complete rows; a SIGKILL during the write can shorten it (Linux stops a write to a file at a page on
        # a fatal signal), cutting its last line, which a reader sees as one torn last row
        line = self._line
        data = "".join([line % tuple(row) for row in self._buf[:self._n]]).encode()
        fd = self._fh.fileno()
        while data:
            data = data[os.write(fd, data):]
        self.rows += self._n
        self._n = 0
        self._last = time.monotonic()

    def started(self, execution: "Execution") -> None:
        """Write the first row, at the start time.

        Parameters
        ----------
        execution : Execution
            The run (a resumed one: its rows before the checkpoint are written instead).
        """
        rows = execution.resumed_rows
        if rows is None:
            self._row(execution.start_time)
            return
        for r in rows:
            if self._fh is None:
                break
            self._buf[self._n] = r
            self._n += 1
            if self._n == self.chunk_rows:
                self._guard(self.flush)

    def stepped(self, execution: "Execution", step: int, time: float) -> None:
        """Buffer a row every ``interval`` and after the last step; write full chunks.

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
            self._row(time)

    def finished(self, execution: "Execution", result: "RunResult") -> None:
        """Write what is buffered and close the file (also when the run stopped early).

        Parameters
        ----------
        execution : Execution
            The run.
        result : RunResult
            Not used.
        """
        with self._lock:
            self._guard(self.flush)
            self._close()
