"""Ctrl-C, SIGTERM and SIGHUP stop a run between macro steps; a hung step ends it anyway.

:class:`StopOnSignal` replaces the SIGINT, SIGTERM and SIGHUP handlers while it
is active (``with StopOnSignal(step_timeout=60) as stop: ... observers=[stop]``).
The signals reach a watchdog thread through :func:`signal.set_wakeup_fd`, so
they are seen even while the main thread is stuck in an FMU (in Python code or
in native code that released the GIL):

- the first signal only sets a flag, which the observer checks after each
  macro step and returns a :class:`~weldcosim.observers.StopRequest` then (the master reports ``"interrupted
  by SIGTERM at t = …"`` and keeps the results); nothing is raised while an
  FMU runs, so no FMU sees a ``KeyboardInterrupt`` mid-call;
- a second signal, or a macro step that has not finished after
  ``step_timeout`` seconds of wall time, ends the run from the watchdog
  thread: it calls :attr:`StopOnSignal.last_words` (the runner's: write the
  rows simulated so far and a ``summary.json`` that says why), prints one
  ``error:`` line and exits (status 1 for a hung step, 128 + the signal number
  for a second signal);
- any signal once the run is over and its figures are being drawn exits at
  once (128 + the signal number) after :attr:`StopOnSignal.after_run` (the
  runner's: write the finished run's summary.json; results.csv is written by then).
"""
from __future__ import annotations

import os
import select
import shutil
import signal
import socket
import sys
import threading
import time
from types import FrameType
from typing import TYPE_CHECKING, Any, Callable

from .limits import DEFAULT_STEP_TIMEOUT
from .observers import Observer, StopRequest

if TYPE_CHECKING:
    from .master import Execution

__all__ = ["StopOnSignal", "SIGNALS", "DEFAULT_STEP_TIMEOUT", "check_step_timeout"]

SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
"""The signals that stop a run (SIGHUP: a closed terminal or session)."""


def check_step_timeout(value: float | None, option: str = "--step-timeout") -> float | None:
    """A step timeout as given: a finite number of seconds >= 0 (0: no timeout).

    Parameters
    ----------
    value : float or None
        Seconds of wall time; None or 0: none.
    option : str
        Named in the message.

    Returns
    -------
    float or None
        None for no timeout.

    Raises
    ------
    ValueError
        For NaN, infinity or a negative value, naming ``option``.
    """
    if value is None:
        return None
    if not (value == value and value != float("inf")) or value < 0:
        raise ValueError(f"{option}: expected seconds of wall time >= 0 (0: no timeout), found {value!r}")
    return float(value) or None


class StopOnSignal(Observer):
    """Turns SIGINT, SIGTERM and SIGHUP into a stop after the current macro step; ends a hung run.

    Parameters
    ----------
    message : str
        Printed on stderr when the first signal arrives.
    step_timeout : float, optional
        Wall time [s] a macro step (or the time to the first step after initialization) may
        take; then the run is ended as hung. None or 0: no timeout.

    Attributes
    ----------
    signum : int or None
        The signal received (None: none yet).
    last_words : callable(reason, status, time_s) -> str, or None
        Called from the watchdog thread before the process exits on a second signal or a
        hung step, with the simulated time reached [s]: writes what the run has and returns
        what was kept (printed). The runner sets it (:func:`weldcosim.runner.run_system`).
    after_run : callable(signal_name), or None
        Called from the watchdog thread before the process exits on a signal once the run is
        over (while the figures are drawn): the runner writes the finished run's summary then.
    """

    def __init__(self, message: str = "stopping after this step (again to quit at once)",
                 step_timeout: float | None = None) -> None:
        self.message = message
        self.step_timeout = check_step_timeout(step_timeout, "step_timeout")
        self.signum: int | None = None
        self.run_over = False            # after the run (figures): any signal quits at once
        self.last_words: Callable[[str, str, float], str] | None = None
        self.after_run: Callable[[str], None] | None = None
        self._old: dict[int, Any] = {}
        self._old_wakeup: int | None = None
        self._socks: tuple[socket.socket, socket.socket] | None = None
        self._thread: threading.Thread | None = None
        self._done = threading.Event()
        self._quitting = threading.Lock()
        self._progress: float | None = None   # monotonic time of the last step (None: no step running)
        self._execution: "Execution | None" = None
        self._time = 0.0                      # simulated time reached [s]

    # --- the handlers ---------------------------------------------------------------------
    @staticmethod
    def _noop(signum: int, frame: FrameType | None) -> None:
        # the watchdog thread acts on the signal: it sees it even while this thread is stuck in an FMU
        pass

    def _signal(self, signum: int) -> None:
        name = signal.Signals(signum).name
        if self.run_over:                      # the figures: the results are written
            self._write(f"\n{name}: quitting at once\n")
            if self.after_run is not None:
                self.after_run(name)
            os._exit(128 + signum)
        if self.signum is not None:
            self._quit(f"quit by a second {name} at t = {self._time:.6g} s (the macro step in progress did not "
                       f"finish)", "interrupted", 128 + signum)
        self.signum = signum
        self._write(f"\n{name}: {self.message}\n")

    def _quit(self, reason: str, status: str, code: int) -> None:
        if not self._quitting.acquire(blocking=False):
            return                              # the other trigger is already ending the run
        try:
            self._write(f"\nerror: the run stopped early: {reason}\n")
            if self.last_words is not None:
                self._write(f"results until then: {self.last_words(reason, status, self._time)}\n")
        except BaseException as exc:            # exit whatever happens: the run cannot go on
            self._write(f"(could not save the results: {exc})\n")
        finally:
            self._remove_extracted()
            os._exit(code)

    def _remove_extracted(self) -> None:
        # the FMUs' extracted files (finish() would remove them; it cannot run while a step hangs)
        for u in list(self._execution.units) if self._execution is not None else []:
            unzip = getattr(u, "unzip", None)
            if unzip:
                shutil.rmtree(unzip, ignore_errors=True)

    @staticmethod
    def _write(text: str) -> None:
        try:
            sys.stderr.write(text)
            sys.stderr.flush()
        except (OSError, ValueError):
            pass

    def _watch(self) -> None:
        assert self._socks is not None        # started by __enter__ after the sockets
        r = self._socks[0]
        poll = 0.25 if self.step_timeout is None else min(0.25, self.step_timeout / 10)
        while not self._done.is_set():
            try:
                ready, _, _ = select.select([r], [], [], poll)
                data = r.recv(64) if ready else b""
            except (OSError, ValueError):
                return
            for signum in data:
                if signum in SIGNALS:
                    self._signal(signum)
            since = self._progress
            if self.step_timeout is not None and since is not None and time.monotonic() - since > self.step_timeout:
                self._quit(f"no macro step finished within {self.step_timeout:g} s of wall time after t = "
                           f"{self._time:.6g} s: an FMU hangs (--step-timeout)", "stopped", 1)

    def __enter__(self) -> "StopOnSignal":
        """Install the handlers and start the watchdog (only in the main thread; elsewhere nothing).

        Returns
        -------
        StopOnSignal
            ``self``.
        """
        if threading.current_thread() is not threading.main_thread():
            return self
        r, w = socket.socketpair()
        w.setblocking(False)
        self._socks = (r, w)
        self._old_wakeup = signal.set_wakeup_fd(w.fileno(), warn_on_full_buffer=False)
        for s in SIGNALS:
            self._old[s] = signal.signal(s, self._noop)
        self._thread = threading.Thread(target=self._watch, name="weldcosim-watchdog", daemon=True)
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        """Restore the previous handlers and stop the watchdog.

        Parameters
        ----------
        *exc : object
            The exception, if any (not suppressed).
        """
        for s, h in self._old.items():
            signal.signal(s, h)
        self._old = {}
        if self._socks is not None:
            signal.set_wakeup_fd(self._old_wakeup if self._old_wakeup is not None else -1)
            self._done.set()
            if self._thread is not None:
                self._thread.join(timeout=2)
            for sock in self._socks:
                sock.close()
            self._socks = None

    def _request(self) -> StopRequest | None:
        return StopRequest(signal.Signals(self.signum).name) if self.signum is not None else None

    def prepare(self, execution: "Execution") -> None:
        """Keep the run: a run ended from the watchdog removes its FMUs' extracted files.

        Parameters
        ----------
        execution : Execution
            The run.
        """
        self._execution = execution

    def finished(self, execution: "Execution", result: object) -> None:
        """The run is over (its results are written next): a signal from now on quits at once.

        Parameters
        ----------
        execution : Execution
            The run.
        result : RunResult
            Not used.
        """
        self._progress = None
        self._execution = None
        self.run_over = True

    def started(self, execution: "Execution") -> StopRequest | None:
        """Stop before the first step if a signal came during setup; start timing the steps.

        Parameters
        ----------
        execution : Execution
            The run.

        Returns
        -------
        StopRequest or None
            When a signal has arrived (the master reports the run as interrupted by it).
        """
        self._time = execution.time
        self._progress = time.monotonic()
        return self._request()

    def stepped(self, execution: "Execution", step: int, time: float) -> StopRequest | None:
        """Stop here, between macro steps, if a signal has arrived.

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
            When a signal has arrived (the master reports the run as interrupted by it).
        """
        self._time = time
        self._progress = _monotonic()
        return self._request() if self.signum is not None else None


_monotonic = time.monotonic      # `time` is a parameter name in stepped()
