"""Ctrl-C and SIGTERM stop a run between macro steps, never inside an FMU call.

:class:`StopOnSignal` replaces the SIGINT and SIGTERM handlers while it is
active (``with StopOnSignal() as stop: ... observers=[stop]``): the first
signal only sets a flag, which the observer checks after each macro step and
turns into a stop there (the master reports ``"interrupted at t = …"`` and
keeps the results).  Nothing is raised while an FMU runs, so no FMU sees a
``KeyboardInterrupt`` mid-call.  A second signal, or any signal once the
run is over and its figures are being drawn, exits at once (status 128 + the
signal number, no traceback): results.csv and summary.json are written by
then.
"""
from __future__ import annotations

import os
import signal
import sys
from types import FrameType
from typing import TYPE_CHECKING, Any

from .observers import Observer

if TYPE_CHECKING:
    from .master import Execution

__all__ = ["StopOnSignal", "SIGNALS"]

SIGNALS = (signal.SIGINT, signal.SIGTERM)
"""The signals that stop a run."""


class StopOnSignal(Observer):
    """Turns SIGINT and SIGTERM into a stop after the current macro step.

    Parameters
    ----------
    message : str
        Printed on stderr when the first signal arrives.

    Attributes
    ----------
    signum : int or None
        The signal received (None: none yet).
    """

    def __init__(self, message: str = "stopping after this step (again to quit at once)") -> None:
        self.message = message
        self.signum: int | None = None
        self.run_over = False            # after the run (figures): any signal quits at once
        self._old: dict[int, Any] = {}

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        if self.signum is not None or self.run_over:   # a second signal, or the figures: quit now
            try:
                sys.stderr.write(f"\n{signal.Signals(signum).name}: quitting at once\n")
                sys.stderr.flush()
            finally:
                os._exit(128 + signum)
        self.signum = signum
        sys.stderr.write(f"\n{signal.Signals(signum).name}: {self.message}\n")
        sys.stderr.flush()

    def __enter__(self) -> "StopOnSignal":
        """Install the handlers (only in the main thread; elsewhere this does nothing).

        Returns
        -------
        StopOnSignal
            ``self``.
        """
        import threading
        if threading.current_thread() is threading.main_thread():
            for s in SIGNALS:
                self._old[s] = signal.signal(s, self._handle)
        return self

    def __exit__(self, *exc: object) -> None:
        """Restore the previous handlers.

        Parameters
        ----------
        *exc : object
            The exception, if any (not suppressed).
        """
        for s, h in self._old.items():
            signal.signal(s, h)
        self._old = {}

    def _check(self) -> None:
        if self.signum is not None:
            raise KeyboardInterrupt(signal.Signals(self.signum).name)

    def finished(self, execution: "Execution", result: object) -> None:
        """The run is over (its results are written next): a signal from now on quits at once.

        Parameters
        ----------
        execution : Execution
            The run.
        result : RunResult
            Not used.
        """
        self.run_over = True

    def started(self, execution: "Execution") -> None:
        """Stop before the first step if a signal came during setup.

        Parameters
        ----------
        execution : Execution
            The run.

        Raises
        ------
        KeyboardInterrupt
            When a signal has arrived (the master reports the run as interrupted).
        """
        self._check()

    def stepped(self, execution: "Execution", step: int, time: float) -> None:
        """Stop here, between macro steps, if a signal has arrived.

        Parameters
        ----------
        execution : Execution
            The run.
        step : int
            Macro steps completed.
        time : float
            Simulated time reached [s].

        Raises
        ------
        KeyboardInterrupt
            When a signal has arrived (the master reports the run as interrupted).
        """
        self._check()
