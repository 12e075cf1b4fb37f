"""Where a sweep's runs execute: worker processes on this machine, or on a Dask cluster.

Every run goes through a weldcosim worker process (:mod:`weldcosim.sweep.worker`) that loads
its own FMUs, so a run that crashes natively takes down only that process. A worker process
is kept for the next run of the same engine thread (the imports, about 1 s of a run, are paid
once per worker, not per run) and replaced after :data:`RUNS_PER_WORKER` runs, after a run that
ended it, or when it dies. The run's files are written once the run is over (``run.json``
last), so a sweep started again skips the runs already done.

Engines: ``local`` (``workers`` threads, each with its worker process) and ``dask`` (a
``distributed`` cluster at ``scheduler``, or a LocalCluster on 127.0.0.1 over TLS with
temporary credentials, :func:`local_cluster`): each task runs :func:`execute` on a Dask
worker, which keeps its own worker process across tasks, needs weldcosim installed and builds
the built-in FMUs itself; the files of a run are written into the sweep's directory by the
worker, so on a cluster of several machines that directory (and the scenario files) must be on
a filesystem they share.
"""
from __future__ import annotations

import collections
import json
import os
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from pathlib import Path
from typing import Any, Iterator

from ..choices import ENGINES
from ..safeio import output_dir, write_json
from ..scenario import ScenarioError
from .format import flatten

__all__ = ["execute", "stop_runs", "close_workers", "run_local", "run_dask", "dask_security", "local_cluster",
           "make_row", "write_row", "start", "ENGINES", "CONNECT_TIMEOUT_S", "RUNS_PER_WORKER", "WorkerProcess"]

CONNECT_TIMEOUT_S = 30
"""How long ``--scheduler`` may take to answer [s]."""
RUNS_PER_WORKER = 50
"""Runs one worker process does before a fresh one takes over (bounds what a leak can grow to)."""
RUN_END = "\x00weldcosim-sweep: run done"
"""The line a worker process writes to stderr after each run (its earlier lines were that run's)."""

# the worker processes of this sweep, ended when the sweep is stopped
_LIVE: set = set()
_LIVE_LOCK = threading.Lock()
_STOPPING = threading.Event()
_MINE = threading.local()          # this thread's worker process


def make_row(spec: dict, status: str, reason: str | None, wall: float, summary: dict | None = None) -> dict:
    """A run's row of the sweep's table.

    Parameters
    ----------
    spec : dict
        The run's spec (``id``, ``varied``).
    status, reason : str
        As in ``summary.json`` (``completed``, ``stopped``, ``error``, ``interrupted``) and why.
    wall : float
        Wall time of the run [s].
    summary : dict, optional
        The run's summary: its scalar figures become columns (dotted names).

    Returns
    -------
    dict
    """
    row = {"run": spec["id"], **{k: _cell(v) for k, v in spec["varied"].items()}, "status": status,
           "reason": reason, "wall_s": round(wall, 3)}
    for k, v in flatten(summary or {}).items():
        if k in ("scenario", "file", "completed", "stopped.reason", "stopped.instance", "stopped.status") \
                or k.startswith("fmu_messages") or k.startswith("seam_fit"):
            continue
        if isinstance(v, (int, float, bool, str)) or v is None:
            row[k] = v
    return row


def _cell(value: Any) -> Any:
    return value if isinstance(value, (int, float, str, bool)) or value is None else json.dumps(value)


def write_row(path: Path, data: dict) -> None:
    """Write a run's ``run.json`` (or ``spec.json``) through :mod:`weldcosim.safeio`.

    Parameters
    ----------
    path : Path
        The file.
    data : dict
        The row.
    """
    write_json(path, data, indent=1, default=str)


class WorkerProcess:
    """A weldcosim worker process that does one run after another (``python -m weldcosim.sweep.worker``).

    It reads a spec file's path per line on its stdin and answers on its stdout (its own prints
    go to stderr); its stderr is kept, the last lines of the current run only, to say why a
    run's process died.

    Parameters
    ----------
    sweep_dir : str or Path
        The directory of the sweep it is started for (on its command line).
    """

    def __init__(self, sweep_dir: str | Path) -> None:
        # the sweep's directory on its command line: the process is found by it (ps, a test)
        self.proc = subprocess.Popen([sys.executable, "-m", "weldcosim.sweep.worker", "--for", str(sweep_dir)],
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                     text=True, bufsize=1)
        self.runs = 0
        self.tail: collections.deque = collections.deque(maxlen=20)
        self._reader = threading.Thread(target=self._read_stderr, daemon=True)
        self._reader.start()
        with _LIVE_LOCK:
            _LIVE.add(self)

    def _read_stderr(self) -> None:
        assert self.proc.stderr is not None           # the three streams are pipes (__init__)
        for line in self.proc.stderr:
            if line.rstrip("\n") == RUN_END:
                self.tail.clear()
            elif line.strip():
                self.tail.append(line.rstrip("\n"))

    def run(self, spec_path: Path) -> bool:
        """Do one run; False when the process ended instead of answering (it is gone then).

        Parameters
        ----------
        spec_path : Path
            The run's ``spec.json``.

        Returns
        -------
        bool
        """
        self.runs += 1
        assert self.proc.stdin is not None and self.proc.stdout is not None
        try:
            self.proc.stdin.write(f"{spec_path}\n")
            self.proc.stdin.flush()
            answer = self.proc.stdout.readline()
        except (OSError, ValueError):     # a broken pipe: the process is gone
            answer = ""
        if answer.strip() == "done":
            return True
        self.proc.wait()
        self._reader.join(timeout=5)      # its last words
        self.close()
        return False

    @property
    def returncode(self) -> int | None:
        """The process's exit status once it ended.

        Returns
        -------
        int or None
            None while it runs; negative: ended by that signal.
        """
        return self.proc.returncode

    def end(self, grace: float = 10.0) -> None:
        """SIGTERM the process, SIGKILL it if it is still there after ``grace`` seconds.

        Parameters
        ----------
        grace : float
            [s]
        """
        try:
            self.proc.terminate()
            self.proc.wait(timeout=grace)
        except subprocess.TimeoutExpired:
            self.proc.kill()
        except OSError:
            pass

    def close(self) -> None:
        """Let the process end by itself (its stdin closed), or end it (:meth:`end`)."""
        with _LIVE_LOCK:
            _LIVE.discard(self)
        assert self.proc.stdin is not None and self.proc.stdout is not None
        if self.proc.poll() is None:
            try:
                self.proc.stdin.close()
                self.proc.wait(timeout=10)
            except (OSError, subprocess.TimeoutExpired):
                self.end()
        for f in (self.proc.stdin, self.proc.stdout):
            try:
                f.close()
            except OSError:
                pass


def _worker_process(sweep_dir: Path) -> WorkerProcess:
    """This thread's worker process: the one of its last run, or a new one."""
    w = getattr(_MINE, "worker", None)
    if w is None or w.proc.poll() is not None or w.runs >= RUNS_PER_WORKER:
        if w is not None:
            w.close()
        w = _MINE.worker = WorkerProcess(sweep_dir)
    return w


def execute(spec: dict) -> dict:
    """Do one sweep run in a worker process and return its row (what the engines call).

    Parameters
    ----------
    spec : dict
        ``base`` (scenario file), ``overrides``, ``varied``, ``id``, ``out``
        (the run's directory), ``fmu_dir`` (or None) and ``fmi_c``.

    Returns
    -------
    dict
        The row: ``run``, the varied keys, ``status``, ``reason``,
        ``wall_s`` and the summary's figures (flattened, dotted names).
    """
    out = Path(spec["out"])
    t0 = time.perf_counter()
    try:
        output_dir(out, "sweep run directory")
        write_row(out / "spec.json", spec)
    except (ScenarioError, OSError) as exc:      # a link planted after the sweep's check
        return make_row(spec, "error", str(exc), time.perf_counter() - t0)
    try:
        worker = _worker_process(out.parent.parent)       # DIR/runs/<id>
    except OSError as exc:
        return make_row(spec, "error", f"cannot start the run's process: {exc}", time.perf_counter() - t0)
    if _STOPPING.is_set():          # the sweep stopped while this run's process started
        worker.end()
    answered = worker.run(out / "spec.json")
    done = out / "run.json"
    if answered and done.is_file():
        return json.loads(done.read_text())
    worker.close()
    _MINE.worker = None
    if _STOPPING.is_set():          # ended by the sweep's stop: not a failure, redone on resume
        return make_row(spec, "interrupted", "the sweep was stopped", time.perf_counter() - t0)
    tail = list(worker.tail)
    code = worker.returncode
    why = tail[-1] if tail else f"the run's process ended with status {code} and wrote no result"
    row = make_row(spec, "error" if code not in (-2, 130) else "interrupted", why, time.perf_counter() - t0)
    if row["status"] == "error":
        write_row(done, row)
    return row


def stop_runs() -> None:
    """End every worker process this sweep started (a sweep stopped by a signal leaves no orphan)."""
    _STOPPING.set()
    with _LIVE_LOCK:
        workers = list(_LIVE)
    for w in workers:
        w.end()


def close_workers() -> None:
    """Let the worker processes of this process end (the sweep is over)."""
    with _LIVE_LOCK:
        workers = list(_LIVE)
    for w in workers:
        w.close()
    _MINE.worker = None


def start() -> None:
    """A new sweep begins: no longer stopping (:func:`stop_runs` stops one)."""
    _STOPPING.clear()


def run_local(specs: list[dict], workers: int, scheduler: str | None = None, security: Any = None) -> Iterator[dict]:
    """Run ``specs`` on ``workers`` worker processes of this machine; yield the rows as they come.

    Parameters
    ----------
    specs : list of dict
        The runs' specs (:func:`execute`).
    workers : int
        Runs at a time.
    scheduler, security
        Not used (the engines' common signature).

    Yields
    ------
    dict
        A row per run, in the order they finish.
    """
    with ThreadPoolExecutor(max_workers=workers) as pool:
        futures = [pool.submit(execute, s) for s in specs]
        try:
            for f in as_completed(futures):
                yield f.result()
        except BaseException:
            for f in futures:
                f.cancel()
            stop_runs()                 # the running runs' processes too, before the pool waits for them
            raise
        finally:
            close_workers()


def dask_security(ca_file: str | None = None, cert: str | None = None, key: str | None = None) -> Any:
    """The TLS security for an external Dask scheduler (``--scheduler``).

    Parameters
    ----------
    ca_file, cert, key : str, optional
        ``--tls-ca-file``, ``--tls-cert``, ``--tls-key``: the cluster's CA certificate and this
        client's certificate and key (PEM).  Without them, Dask's own configuration applies
        (``distributed.comm.tls.*``, e.g. ``DASK_DISTRIBUTED__COMM__TLS__CA_FILE``).

    Returns
    -------
    distributed.security.Security

    Raises
    ------
    ValueError
        When only some of the three are given, or a file is missing.
    """
    from distributed.security import Security      # optional (the dask extra)
    given = [x for x in (ca_file, cert, key) if x]
    if not given:
        return Security()
    if len(given) != 3:
        raise ValueError("--tls-ca-file, --tls-cert, --tls-key: expected all three (the cluster's CA, this "
                         "client's certificate and key) or none")
    for opt, f in (("--tls-ca-file", ca_file), ("--tls-cert", cert), ("--tls-key", key)):
        assert f is not None                          # all three given (above)
        if not Path(f).is_file():
            raise ValueError(f"{opt} {f}: file not found")
    return Security(tls_ca_file=ca_file, tls_client_cert=cert, tls_client_key=key, require_encryption=True)


def local_cluster(workers: int) -> Any:
    """The LocalCluster of ``sweep --engine dask``: on 127.0.0.1 only, over TLS with temporary credentials.

    Scheduler, workers and dashboard listen on the loopback interface, and only a client holding
    this process's temporary certificate (``Security.temporary()``, never written to disk) can
    connect: another local user or process cannot submit code to the workers.

    Parameters
    ----------
    workers : int
        Worker processes (one thread each).

    Returns
    -------
    distributed.LocalCluster
        Its ``security`` is what a client needs (``Client(cluster, security=cluster.security)``).

    Raises
    ------
    ValueError
        When distributed's TLS needs the ``cryptography`` package and it is missing.
    """
    from distributed import LocalCluster            # optional (the dask extra)
    from distributed.security import Security
    try:
        security = Security.temporary()
    except ImportError:
        raise ValueError("engine dask: TLS for the LocalCluster needs the 'cryptography' package "
                         "(pip install 'weldcosim[dask]')") from None
    return LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, protocol="tls",
                        host="127.0.0.1", dashboard_address="127.0.0.1:0",   # any free port, loopback only
                        security=security)


def run_dask(specs: list[dict], workers: int, scheduler: str | None, security: Any = None) -> Iterator[dict]:
    """Run ``specs`` on a Dask cluster; yield the rows as they come.

    Parameters
    ----------
    specs : list of dict
        The runs' specs (:func:`execute`).
    workers : int
        Worker processes of the LocalCluster (without ``scheduler``).
    scheduler : str, optional
        An external scheduler's address.
    security : distributed.security.Security, optional
        For ``scheduler`` (default :func:`dask_security`).

    Yields
    ------
    dict
        A row per run, in the order they finish.

    Raises
    ------
    ValueError
        Without the ``distributed`` package, or when ``scheduler`` cannot be reached.
    """
    try:
        from distributed import Client, as_completed as dask_completed      # optional (the dask extra)
    except ImportError:
        raise ValueError("engine dask: needs the 'distributed' package (pip install 'weldcosim[dask]')") from None
    cluster = None
    if scheduler:
        if not scheduler.startswith("tls://"):
            print(f"warning: --scheduler {scheduler}: not tls://, so not authenticated: anyone who can reach "
                  f"it can run code on its workers (docs/scenarios.md, Sweeps)", file=sys.stderr)
        try:
            client = Client(scheduler, security=security if security is not None else dask_security(),
                            timeout=CONNECT_TIMEOUT_S)
        except Exception as exc:       # refused, unreachable, a TLS mismatch: one message, not a traceback
            raise ValueError(f"--scheduler {scheduler}: cannot connect ({type(exc).__name__}: {exc}); a tls:// "
                             f"scheduler needs --tls-ca-file, --tls-cert and --tls-key or Dask's TLS "
                             f"configuration (docs/scenarios.md, Sweeps)") from None
    else:
        cluster = local_cluster(workers)
        client = Client(cluster, security=cluster.security)
    try:
        futures = client.map(execute, specs, pure=False)
        for f in dask_completed(futures):
            yield f.result()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
