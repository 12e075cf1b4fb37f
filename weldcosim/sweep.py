"""Sweeps: many runs of one scenario with overrides, each in its own process.

A sweep file (TOML, ``docs/scenarios.md`` "Sweeps") names a base scenario,
fixed overrides and what varies::

    base = "../paper_case1.toml"     # relative to the sweep file, or a shipped scenario's name
    [set]                            # applied to every run (dotted keys, as --set)
    "run.stop" = 20.0
    [grid]                           # every combination of these values
    "run.step" = [0.001, 0.002, 0.005]
    [[runs]]                         # and/or explicit runs (each combined with the grid)
    "components.platform_controller.parameters.k_phi" = 0.4
    [random]                         # and/or seeded random samples
    samples = 8
    seed = 1
    uniform = { "components.manipulator_controller.parameters.k_1" = [2.0, 8.0] }

Any key a scenario holds can vary, ``base`` too (to sweep several
scenarios).  Every run goes through :meth:`Scenario.with_overrides
<weldcosim.scenario.Scenario.with_overrides>` in a fresh Python process that
loads its own FMUs; ``DIR/runs/<id>/`` gets its ``results.csv``,
``summary.json`` and ``run.json`` (the row of the table), written only once
the run is over — so a sweep started again skips the runs already done, and
a run that failed (its scenario is wrong, it stopped early, its process
died) is a row of ``DIR/sweep.csv`` that says why, not the end of the sweep.

Engines: ``local`` (a pool of ``workers`` processes, default every core) and
``dask`` (a ``distributed`` cluster at ``scheduler``, or a LocalCluster on
127.0.0.1 over TLS with temporary credentials, :func:`local_cluster`):
each task starts the same worker process on a Dask worker, which needs
weldcosim installed and builds the built-in FMUs itself; the files of a run
are written into ``DIR`` by the worker, so on a cluster of several machines
``DIR`` (and the scenario files) must be on a filesystem they share.

A ``[compare]`` table adds each run's torch-path difference from the finest
run of its group (the step-size study, ``scenarios/sweeps/step_study.toml``).
"""
from __future__ import annotations

import argparse
import itertools
import json
import math
import os
import random
import signal
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence, TextIO

__all__ = ["Sweep", "SweepRun", "load_sweep", "run_sweep", "execute", "stop_runs", "compare_paths", "add_parser",
           "cmd_sweep", "ENGINES", "dask_security", "local_cluster"]

ENGINES = ("local", "dask")
"""Where the runs of a sweep execute."""

CONNECT_TIMEOUT_S = 30
"""How long ``--scheduler`` may take to answer [s]."""
_DONE = ("completed", "stopped", "error")      # a run in one of these states is not redone
_TOP_KEYS = {"name", "description", "base", "set", "grid", "runs", "random", "compare", "expect_stop"}


@dataclass
class SweepRun:
    """One run of a sweep.

    Attributes
    ----------
    id : str
        Its directory under ``DIR/runs/`` (``"007"``).
    base : Path
        The scenario file.
    overrides : dict
        Dotted keys and values, the fixed ones included.
    varied : dict
        The keys that vary across the sweep, with this run's values (``base`` among them if it varies).
    """
    id: str
    base: Path
    overrides: dict
    varied: dict


@dataclass
class Sweep:
    """A sweep file, read and expanded into runs.

    Attributes
    ----------
    name : str
    path : Path
        The sweep file.
    runs : list of SweepRun
    compare : dict or None
        The ``[compare]`` table (``by``: the key whose smallest value is the reference run).
    """
    name: str
    path: Path
    runs: list[SweepRun] = field(default_factory=list)
    compare: dict | None = None
    expect_stop: dict | None = None

    def stop_expected(self, row: dict) -> bool:
        """Whether a run that did not complete was declared to stop (``[expect_stop]``).

        Parameters
        ----------
        row : dict
            The run's row (its varied keys).

        Returns
        -------
        bool
            True when ``[expect_stop]`` says a run with this row's ``key`` above ``above`` may stop.
        """
        e = self.expect_stop
        if e is None:
            return False
        v = row.get(e["key"])
        return isinstance(v, (int, float)) and not isinstance(v, bool) and v > e["above"]


def _error(path: Path, key: str, expected: str, found: Any) -> Exception:
    from .scenario import ScenarioError
    return ScenarioError(f"{path}: {key}: expected {expected}, found {found!r}")


def _flatten(table: dict, prefix: str = "") -> dict:
    """Nested TOML tables to dotted keys (``run.step = 1`` and ``"run.step" = 1`` are the same)."""
    out = {}
    for k, v in table.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict) and v and key != "base":
            out.update(_flatten(v, key + "."))
        else:
            out[key] = v
    return out


def _base_path(value: Any, path: Path, key: str) -> Path:
    from .scenario import shipped_or_path
    if not isinstance(value, str) or not value:
        raise _error(path, key, "a scenario file (relative to the sweep file) or a shipped scenario's name", value)
    p = (path.parent / value).resolve()
    if p.is_file():
        return p
    shipped = shipped_or_path(value)
    if shipped != Path(value):            # a shipped scenario's name (not a path relative to the cwd)
        return shipped.resolve()
    raise _error(path, key, "an existing scenario file (relative to the sweep file) or a shipped scenario's name",
                 value)


def load_sweep(path: str | Path) -> Sweep:
    """Read a sweep file and expand it into its runs (the scenarios are checked when they run).

    Parameters
    ----------
    path : str or Path
        The sweep TOML file.

    Returns
    -------
    Sweep

    Raises
    ------
    ScenarioError
        Naming the file and key: not TOML, an unknown table, no base, a grid
        value that is not a non-empty list, random samples without ranges.
    """
    from .scenario import ScenarioError
    from .scenario.errors import parse_toml
    path = Path(path)
    try:
        data = parse_toml(path.read_text(encoding="utf-8-sig"), path)
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read the sweep file ({exc.strerror or exc})") from None
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"{path}: not a UTF-8 text file ({exc.reason} at byte {exc.start}); "
                            f"expected a TOML sweep") from None
    unknown = sorted(set(data) - _TOP_KEYS)
    if unknown:
        raise _error(path, unknown[0], f"one of {', '.join(sorted(_TOP_KEYS))}", unknown[0])
    name = data.get("name", path.stem)
    fixed = _flatten(_subtable(data, "set", path))
    lists: list[list[dict]] = []
    grid = _flatten(_subtable(data, "grid", path))
    for key, values in grid.items():
        if not isinstance(values, list) or not values:
            raise _error(path, f"grid.{key}", "a non-empty list of values", values)
    if grid:
        lists.append([dict(zip(grid, combo)) for combo in itertools.product(*grid.values())])
    if "runs" in data:
        runs = data["runs"]
        if not isinstance(runs, list) or not runs or not all(isinstance(r, dict) for r in runs):
            raise _error(path, "runs", "a list of tables ([[runs]])", runs)
        lists.append([_flatten(r) for r in runs])
    if "random" in data:
        lists.append(_samples(_subtable(data, "random", path), path))
    combos = [{}] if not lists else [
        {k: v for part in parts for k, v in part.items()} for parts in itertools.product(*lists)]
    varying = list(dict.fromkeys(k for c in combos for k in c))
    if "base" not in data and not all("base" in c for c in combos):
        raise _error(path, "base", "the scenario the runs start from (at the top, or in every run)", None)
    sweep = Sweep(str(name), path)
    compare = data.get("compare")
    if compare is not None:
        if not isinstance(compare, dict) or not isinstance(compare.get("by"), str) or compare["by"] not in varying:
            raise _error(path, "compare.by", f"one of the keys that vary ({', '.join(varying) or 'none'})",
                         None if not isinstance(compare, dict) else compare.get("by"))
        group = compare.get("group", [k for k in varying if k != compare["by"]])
        if not isinstance(group, list) or not all(isinstance(k, str) and k in varying and k != compare["by"]
                                                  for k in group):
            raise _error(path, "compare.group", "a list of the other keys that vary", group)
        extra = sorted(set(compare) - {"by", "group"})
        if extra:
            raise _error(path, f"compare.{extra[0]}", "by or group", extra[0])
        sweep.compare = {"by": compare["by"], "group": group}
    expect = data.get("expect_stop")
    if expect is not None:
        if not isinstance(expect, dict) or set(expect) != {"key", "above"}:
            raise _error(path, "expect_stop", "a table with key (a key that varies) and above (a number)", expect)
        if expect["key"] not in varying:
            raise _error(path, "expect_stop.key", f"one of the keys that vary ({', '.join(varying) or 'none'})",
                         expect["key"])
        if not isinstance(expect["above"], (int, float)) or isinstance(expect["above"], bool):
            raise _error(path, "expect_stop.above", "a number", expect["above"])
        sweep.expect_stop = {"key": expect["key"], "above": float(expect["above"])}
    width = max(3, len(str(len(combos) - 1)))
    for i, combo in enumerate(combos):
        over = {**fixed, **combo}
        base = _base_path(over.pop("base", data.get("base")), path, "base")
        sweep.runs.append(SweepRun(f"{i:0{width}d}", base, over, {k: combo.get(k) for k in varying}))
    return sweep


def _subtable(data: dict, key: str, path: Path) -> dict:
    value = data.get(key, {})
    if not isinstance(value, dict):
        raise _error(path, key, "a table", value)
    return value


def _samples(table: dict, path: Path) -> list[dict]:
    """``samples`` seeded draws: ``uniform`` keys from [lo, hi], ``choice`` keys from a list."""
    n, seed = table.get("samples"), table.get("seed", 0)
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise _error(path, "random.samples", "a positive whole number of samples", n)
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise _error(path, "random.seed", "a whole number", seed)
    uniform, choice = _flatten(table.get("uniform", {})), _flatten(table.get("choice", {}))
    extra = sorted(set(table) - {"samples", "seed", "uniform", "choice"})
    if extra:
        raise _error(path, f"random.{extra[0]}", "samples, seed, uniform or choice", extra[0])
    if not uniform and not choice:
        raise _error(path, "random", "a uniform or choice table of keys to draw", table)
    for key, r in uniform.items():
        if not (isinstance(r, list) and len(r) == 2 and all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                                             for x in r) and r[0] <= r[1]):
            raise _error(path, f"random.uniform.{key}", "[low, high] numbers", r)
    for key, r in choice.items():
        if not isinstance(r, list) or not r:
            raise _error(path, f"random.choice.{key}", "a non-empty list", r)
    rng = random.Random(seed)
    out = []
    for _ in range(n):
        draw = {k: rng.uniform(*r) for k, r in uniform.items()}
        draw.update({k: rng.choice(r) for k, r in choice.items()})
        out.append(draw)
    return out


# --- one run, in its own process ------------------------------------------------------------
def execute(spec: dict) -> dict:
    """Run one sweep run in a new Python process and return its row (what the engines call).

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
    from .safeio import output_dir, write_json
    from .scenario import ScenarioError
    out = Path(spec["out"])
    t0 = time.perf_counter()
    try:
        output_dir(out, "sweep run directory")
        write_json(out / "spec.json", spec, indent=1, default=str)
    except (ScenarioError, OSError) as exc:      # a link planted after the sweep's check
        return _row(spec, "error", str(exc), time.perf_counter() - t0)
    try:
        proc = subprocess.Popen([sys.executable, "-m", "weldcosim.sweep", str(out / "spec.json")],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    except OSError as exc:
        return _row(spec, "error", f"cannot start the run's process: {exc}", time.perf_counter() - t0)
    with _LIVE_LOCK:
        _LIVE.add(proc)
    if _STOPPING.is_set():          # the sweep stopped while this run's process started
        _end(proc)
    try:
        err = proc.communicate()[1]
    finally:
        with _LIVE_LOCK:
            _LIVE.discard(proc)
    done = out / "run.json"
    if done.is_file():
        return json.loads(done.read_text())
    if _STOPPING.is_set():          # ended by the sweep's stop: not a failure, redone on resume
        return _row(spec, "interrupted", "the sweep was stopped", time.perf_counter() - t0)
    tail = [line for line in (err or "").strip().splitlines() if line.strip()]
    why = tail[-1] if tail else f"the run's process ended with status {proc.returncode} and wrote no result"
    row = _row(spec, "error" if proc.returncode not in (-2, 130) else "interrupted", why,
               time.perf_counter() - t0)
    if row["status"] == "error":
        _write_json(done, row)
    return row


# the runs' processes of this sweep (local engine), ended when the sweep is stopped
_LIVE: set = set()
_LIVE_LOCK = threading.Lock()
_STOPPING = threading.Event()


def _end(proc: subprocess.Popen, grace: float = 10.0) -> None:
    """SIGTERM a run's process, SIGKILL it if it is still there after ``grace`` seconds."""
    try:
        proc.terminate()
        proc.wait(timeout=grace)
    except subprocess.TimeoutExpired:
        proc.kill()
    except OSError:
        pass


def stop_runs() -> None:
    """End every run's process this sweep started (a sweep stopped by a signal leaves no orphan)."""
    _STOPPING.set()
    with _LIVE_LOCK:
        procs = list(_LIVE)
    for p in procs:
        _end(p)


def _row(spec: dict, status: str, reason: str | None, wall: float, summary: dict | None = None) -> dict:
    row = {"run": spec["id"], **{k: _cell(v) for k, v in spec["varied"].items()}, "status": status,
           "reason": reason, "wall_s": round(wall, 3)}
    for k, v in _flatten(summary or {}).items():
        if k in ("scenario", "file", "completed", "stopped.reason", "stopped.instance", "stopped.status") \
                or k.startswith("fmu_messages") or k.startswith("seam_fit"):
            continue
        if isinstance(v, (int, float, bool, str)) or v is None:
            row[k] = v
    return row


def _cell(value: Any) -> Any:
    return value if isinstance(value, (int, float, str, bool)) or value is None else json.dumps(value)


def _write_json(path: Path, data: dict) -> None:
    from .safeio import write_json
    write_json(path, data, indent=1, default=str)


def _worker(spec_path: str) -> int:
    """The body of a run's process: load, override, run, write the files, then ``run.json``."""
    from .runner import run_scenario
    from .scenario import ScenarioError, load
    spec = json.loads(Path(spec_path).read_text())
    out = Path(spec["out"])
    t0 = time.perf_counter()
    try:
        s = load(spec["base"]).with_overrides(spec["overrides"])
        res = run_scenario(s, out, fmu_dir=spec.get("fmu_dir"), figures=False, fmi_c=spec.get("fmi_c", False),
                           log=lambda *a: None)
    except KeyboardInterrupt:
        return 130
    except ScenarioError as exc:
        _write_json(out / "run.json", _row(spec, "error", str(exc), time.perf_counter() - t0))
        return 0
    status = res.run.status
    if status == "interrupted":
        return 130
    _write_json(out / "run.json", _row(spec, status, res.run.reason, time.perf_counter() - t0, res.summary))
    return 0


# --- the sweep ------------------------------------------------------------------------------
def _specs(sweep: Sweep, out: Path, fmu_dir: str | None, fmi_c: bool) -> list[dict]:
    return [{"id": r.id, "base": str(r.base), "overrides": r.overrides, "varied": r.varied,
             "out": str(out.resolve() / "runs" / r.id), "fmu_dir": fmu_dir, "fmi_c": fmi_c} for r in sweep.runs]


def _refuse_links(out: Path, specs: list[dict]) -> None:
    """Every directory and file the sweep writes, checked before any run: no symbolic link among them."""
    from .plots import FIGURE_FILES
    from .runner import LOCK_FILE, RUN_FILES
    from .safeio import output_dir, refuse_symlink
    from .scenario import ScenarioError
    try:
        for name in ("sweep.csv", "sweep.png"):
            refuse_symlink(out / name)
        output_dir(out / "runs", "sweep directory")
        for spec in specs:
            run = Path(spec["out"])
            if run.is_symlink():
                output_dir(run, "sweep run directory")       # raises, naming it
            for name in ("spec.json", "run.json", LOCK_FILE, *RUN_FILES, *FIGURE_FILES):
                refuse_symlink(run / name)
    except OSError as exc:
        raise ScenarioError(f"sweep output {out}: {exc}") from None


def _finished(spec: dict) -> dict | None:
    """The row of a run done before with the same overrides (a resumed sweep skips it)."""
    out = Path(spec["out"])
    try:
        row = json.loads((out / "run.json").read_text())
        old = json.loads((out / "spec.json").read_text())
    except (OSError, ValueError):
        return None
    same = old.get("base") == spec["base"] and old.get("overrides") == json.loads(json.dumps(spec["overrides"]))
    return row if same and row.get("status") in _DONE else None


def run_sweep(sweep: Sweep, out_dir: str | Path, workers: int | None = None, engine: str = "local",
              scheduler: str | None = None, fmu_dir: str | Path | None = None, fmi_c: bool = False,
              stream: TextIO | None = None, security: Any = None) -> "Any":
    """Run every run of ``sweep`` not already done in ``out_dir``; write ``sweep.csv`` and ``sweep.png``.

    Parameters
    ----------
    sweep : Sweep
        From :func:`load_sweep`.
    out_dir : str or Path
        ``DIR``: ``runs/<id>/`` per run, ``sweep.csv``, ``sweep.png``.
    workers : int, optional
        Runs at a time (default: every core; with a Dask scheduler, its workers decide).
    engine : str
        ``"local"`` or ``"dask"``.
    scheduler : str, optional
        A Dask scheduler's address (``tls://host:8786``); without it ``dask`` starts a LocalCluster.
    fmu_dir : str or Path, optional
        Where the built-in FMUs are (default :func:`weldcosim.paths.default_fmu_dir`; on a Dask
        cluster each worker's own default).
    fmi_c : bool
        Drive the FMUs through their C interface.
    stream : file, optional
        Progress (default ``sys.stderr``).
    security : distributed.security.Security, optional
        For ``scheduler`` (default :func:`dask_security`: Dask's configuration); a LocalCluster
        always gets TLS with temporary credentials (:func:`local_cluster`).

    Returns
    -------
    pandas.DataFrame
        One row per run, in run order (also written to ``sweep.csv``).

    Raises
    ------
    ValueError
        For an unknown engine or a worker count below 1.
    KeyboardInterrupt
        After writing the table of the runs done so far.
    """
    import pandas as pd
    if engine not in ENGINES:
        raise ValueError(f"engine: expected one of {', '.join(ENGINES)}, found {engine!r}")
    workers = workers or os.cpu_count() or 1
    if workers < 1:
        raise ValueError(f"workers: expected at least 1, found {workers}")
    from .runner import OutputDir
    out = Path(out_dir)
    held = OutputDir(out, "sweep")      # refuses links; a second sweep into the same directory is refused
    try:
        return _sweep(sweep, out, workers, engine, scheduler, fmu_dir, fmi_c, stream, security)
    finally:
        held.release()


def _sweep(sweep: Sweep, out: Path, workers: int, engine: str, scheduler: str | None, fmu_dir: Any,
           fmi_c: bool, stream: TextIO | None, security: Any) -> Any:
    _STOPPING.clear()
    if fmu_dir is None and not (engine == "dask" and scheduler):
        from .build import build_all
        from .paths import default_fmu_dir
        fmu_dir = default_fmu_dir()
        build_all(fmu_dir, log=None)        # once here, not in every process at the same time
    specs = _specs(sweep, out, str(fmu_dir) if fmu_dir else None, fmi_c)
    _refuse_links(out, specs)
    rows: dict[str, dict] = {}
    todo = []
    for spec in specs:
        row = _finished(spec)
        if row is None:
            todo.append(spec)
        else:
            rows[spec["id"]] = row
    bar = _Progress(len(specs), len(rows), stream or sys.stderr, sweep.name)
    try:
        if todo:
            runner = _run_local if engine == "local" else _run_dask
            for row in runner(todo, workers, scheduler, security):
                rows[row["run"]] = row
                bar.update(row)
    except KeyboardInterrupt:
        _table(sweep, specs, rows, out)
        bar.write(f"interrupted: {len(rows)} of {len(specs)} runs done; the same command resumes the sweep")
        raise
    finally:
        bar.close()
    return _table(sweep, specs, rows, out, figure=True)


def _run_local(specs: list[dict], workers: int, scheduler: str | None, security: Any = None):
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
    from distributed.security import Security
    given = [x for x in (ca_file, cert, key) if x]
    if not given:
        return Security()
    if len(given) != 3:
        raise ValueError("--tls-ca-file, --tls-cert, --tls-key: expected all three (the cluster's CA, this "
                         "client's certificate and key) or none")
    for opt, f in (("--tls-ca-file", ca_file), ("--tls-cert", cert), ("--tls-key", key)):
        assert f is not None                # all three are given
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
    from distributed import LocalCluster
    from distributed.security import Security
    try:
        security = Security.temporary()
    except ImportError:
        raise ValueError("engine dask: TLS for the LocalCluster needs the 'cryptography' package "
                         "(pip install 'weldcosim[dask]')") from None
    return LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, protocol="tls",
                        host="127.0.0.1", dashboard_address="127.0.0.1:0",   # any free port, loopback only
                        security=security)


def _run_dask(specs: list[dict], workers: int, scheduler: str | None, security: Any = None):
    try:
        from distributed import Client, as_completed as dask_completed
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


class _Progress:
    def __init__(self, total: int, done: int, stream: TextIO, label: str) -> None:
        self.total, self.done, self.failed, self.stream, self.label = total, done, 0, stream, label
        self.t0 = time.perf_counter()
        self.tty = stream.isatty()
        self.write(f"{label}: {total} runs, {done} already done" if done else f"{label}: {total} runs")

    def update(self, row: dict) -> None:
        self.done += 1
        self.failed += row.get("status") != "completed"
        el = time.perf_counter() - self.t0
        n = int(30 * self.done / max(1, self.total))
        line = (f"{self.label} [{'#' * n}{'.' * (30 - n)}] {self.done}/{self.total} runs"
                f"{f', {self.failed} not completed' if self.failed else ''}, {el:.1f} s")
        if self.tty:
            self.stream.write("\r" + line)
        else:
            self.stream.write(f"{line}  (run {row['run']}: {row.get('status')})\n")
        self.stream.flush()

    def write(self, text: str) -> None:
        if self.tty:
            self.stream.write("\n")
        self.stream.write(text + "\n")
        self.stream.flush()

    def close(self) -> None:
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()


def _table(sweep: Sweep, specs: list[dict], rows: dict, out: Path, figure: bool = False) -> Any:
    import pandas as pd
    df = pd.DataFrame([rows[s["id"]] for s in specs if s["id"] in rows])
    if sweep.compare is not None and len(df):
        df = compare_paths(df, out, sweep.compare["by"], sweep.compare["group"])
    from .safeio import write_text
    write_text(out / "sweep.csv", df.to_csv(index=False))
    if figure and len(df):
        try:
            _figure(df, sweep, out)
        except Exception as exc:      # a figure is not worth losing the table for
            print(f"warning: no sweep figure: {exc}", file=sys.stderr)
    return df


def compare_paths(df: Any, out_dir: str | Path, by: str, keys: Sequence[str]) -> Any:
    """Add each run's torch-path difference from the run with the smallest ``by`` in its group.

    A group is the runs that agree on every key of ``keys``.  The
    difference is the largest distance between the two torch positions
    (x_E, y_E) at the times both recorded.  ``stable`` says whether a run
    completed; ``stability_limit`` is, per group, the largest ``by`` up to
    which every run completed.

    Parameters
    ----------
    df : pandas.DataFrame
        The sweep's table (columns ``run``, ``status``, the varied keys).
    out_dir : str or Path
        The sweep's directory (``runs/<id>/results.csv``).
    by : str
        The varied key (``"run.step"``).
    keys : sequence of str
        The keys that make a group (the sweep's ``[compare] group``; default every other varied key).

    Returns
    -------
    pandas.DataFrame
        ``df`` with columns ``torch_path_diff_m``, ``reference_run``, ``stable``, ``stability_limit``.
    """
    import numpy as np
    import pandas as pd
    df = df.copy()
    varied = [c for c in keys if c != by and c in df.columns]
    df["torch_path_diff_m"] = np.nan
    df["reference_run"] = None
    df["stable"] = df["status"] == "completed"
    df["stability_limit"] = np.nan
    groups = df.groupby(varied, dropna=False, sort=False) if varied else [(None, df)]
    for _, g in groups:
        g = g.sort_values(by)
        ref_row = g.iloc[0]
        ref = _torch(out_dir, ref_row["run"])
        limit = np.nan
        for _, r in g.iterrows():
            if r["status"] != "completed":
                break
            limit = r[by]
        df.loc[g.index, "stability_limit"] = limit
        df.loc[g.index, "reference_run"] = ref_row["run"]
        if ref is None:
            continue
        for i, r in g.iterrows():
            mine = _torch(out_dir, r["run"])
            if mine is None:
                continue
            both = ref.join(mine, how="inner", lsuffix="_ref")
            if len(both):
                d = np.hypot(both["x_E"] - both["x_E_ref"], both["y_E"] - both["y_E_ref"])
                df.loc[i, "torch_path_diff_m"] = float(d.max())
    return df


def _torch(out_dir: str | Path, run: str) -> Any:
    import pandas as pd
    path = Path(out_dir) / "runs" / str(run) / "results.csv"
    if not path.is_file():
        return None
    from .writers import read_results
    df = read_results(path, usecols=["time", "plant.x_E", "plant.y_E"])
    df.index = (df.pop("time") * 1e6).round().astype("int64")      # µs: the same instant in both runs
    return df.rename(columns={"plant.x_E": "x_E", "plant.y_E": "y_E"})


def _figure(df: Any, sweep: Sweep, out: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7, 4.5))
    if sweep.compare is not None and "torch_path_diff_m" in df:
        assert sweep.compare is not None       # a stability study has its comparison
        by = sweep.compare["by"]
        others = [c for c in sweep.compare["group"] if c in df and df[c].nunique() > 1]
        for key, g in (df.groupby(others, sort=False) if others else [(sweep.name, df)]):
            label = key if isinstance(key, str) else ", ".join(map(str, key if isinstance(key, tuple) else [key]))
            label = Path(label).stem if label.endswith(".toml") else label
            g = g.sort_values(by)
            ok = g[g["stable"] & (g["torch_path_diff_m"] > 0)]
            line, = ax.loglog(ok[by], ok["torch_path_diff_m"], "o-", label=label)
            bad = g[~g["stable"]]
            if len(bad):
                ax.axvline(bad[by].min(), color=line.get_color(), ls=":", lw=1)
        ax.set_xlabel(f"{by} [s]")
        ax.set_ylabel("torch path: max distance from the finest run [m]")
        ax.set_title(f"{sweep.name}: error against step (dotted: first step that did not complete)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
    else:
        metric = "distance_R_E_after_10s_m.max" if "distance_R_E_after_10s_m.max" in df else None
        x = range(len(df))
        if metric:
            ax.bar(x, df[metric].fillna(0.0), color=["C0" if s == "completed" else "C3" for s in df["status"]])
            ax.set_ylabel("|R-E| after 10 s, max [m]")
        ax.set_xticks(list(x), df["run"], rotation=90)
        ax.set_xlabel("run (red: did not complete)")
        ax.set_title(f"{sweep.name}: {len(df)} runs")
    fig.tight_layout()
    import io
    from .safeio import write_bytes
    buf = io.BytesIO()
    fig.savefig(buf, dpi=120, format="png")
    plt.close(fig)
    write_bytes(out / "sweep.png", buf.getvalue())


# --- the command ------------------------------------------------------------------------------
def add_parser(sub: Any) -> None:
    """Register ``weldcosim sweep`` on the command line's subparsers.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The subparsers of ``weldcosim``.
    """
    p = sub.add_parser("sweep", help="run many variations of a scenario, each in its own process",
                       description="Run a sweep file's runs (docs/scenarios.md, Sweeps); an interrupted sweep "
                                   "resumes where it stopped.")
    p.add_argument("sweep", help="sweep TOML file")
    p.add_argument("--out", metavar="DIR", help="output directory (default: runs/<sweep name>/)")
    p.add_argument("--workers", type=int, metavar="N", help="runs at a time (default: every core)")
    p.add_argument("--engine", choices=ENGINES, default="local", help="local processes or a Dask cluster")
    p.add_argument("--scheduler", metavar="ADDRESS", help="Dask scheduler address (default with --engine dask: "
                                                           "a LocalCluster of --workers processes)")
    p.add_argument("--tls-ca-file", metavar="PEM", help="with --scheduler tls://...: the cluster's CA certificate")
    p.add_argument("--tls-cert", metavar="PEM", help="with --scheduler: this client's certificate")
    p.add_argument("--tls-key", metavar="PEM", help="with --scheduler: this client's private key (default for "
                   "all three: Dask's configuration, distributed.comm.tls.*)")
    p.add_argument("--fmu", action="append", metavar="ROLE=PATH", help="play ROLE with the FMU at PATH in every "
                                                                       "run (as for run; repeatable)")
    p.add_argument("--fmu-dir", metavar="DIR", help="where the built-in FMUs are built and looked up")
    p.add_argument("--fmi-c", action="store_true", help="drive every FMU through its C interface")
    p.set_defaults(func=cmd_sweep)


def cmd_sweep(args: argparse.Namespace) -> int:
    """``weldcosim sweep``: run a sweep and print where its table is.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed ``sweep`` options.

    Returns
    -------
    int
        0 every run completed (or stopped where ``[expect_stop]`` says it may), 1 some did not,
        130 interrupted.

    Raises
    ------
    ScenarioError
        For a wrong sweep file (:func:`weldcosim.cli.main` prints it).
    """
    from .scenario import ScenarioError
    sweep = load_sweep(args.sweep)
    if args.scheduler and args.engine != "dask":
        raise ScenarioError("--scheduler: only with --engine dask")
    tls = (args.tls_ca_file, args.tls_cert, args.tls_key)
    if any(tls) and not args.scheduler:
        raise ScenarioError("--tls-ca-file, --tls-cert, --tls-key: only with --scheduler (a LocalCluster makes "
                            "its own temporary credentials)")
    security = None
    if args.scheduler:
        try:
            security = dask_security(*tls)
        except ImportError:
            raise ScenarioError("--scheduler: needs the 'distributed' package (pip install 'weldcosim[dask]')") from None
        except ValueError as exc:
            raise ScenarioError(str(exc)) from None
    if args.workers is not None and args.workers < 1:
        raise ScenarioError(f"--workers: expected at least 1, found {args.workers}")
    if args.fmu:
        from .options import fmu_changes
        changes = fmu_changes(args.fmu)
        for r in sweep.runs:
            r.overrides = {**r.overrides, **changes}
    out = Path(args.out) if args.out else Path.cwd() / "runs" / sweep.name
    got: list[int] = []

    def stop(signum: int, frame: Any) -> None:
        # SIGTERM and SIGHUP stop the sweep as Ctrl-C does: the runs' processes end, sweep.csv is written
        if not got:
            got.append(signum)
            raise KeyboardInterrupt(signal.Signals(signum).name)
    old = {n: signal.signal(n, stop) for n in (signal.SIGTERM, signal.SIGHUP)}
    try:
        df = run_sweep(sweep, out, args.workers, args.engine, args.scheduler, args.fmu_dir, args.fmi_c,
                       security=security)
    except KeyboardInterrupt:
        return 128 + (got[0] if got else signal.SIGINT)
    except ValueError as exc:
        raise ScenarioError(str(exc)) from None
    finally:
        for n, h in old.items():
            signal.signal(n, h)
    not_done = df[df["status"] != "completed"]
    expected = [sweep.stop_expected(r) and r["status"] == "stopped" for _, r in not_done.iterrows()]
    bad = not_done[[not e for e in expected]]
    for (_, r), e in zip(not_done.iterrows(), expected):
        note = (f" (expected: {sweep.expect_stop['key']} > {sweep.expect_stop['above']:g})"
                if e and sweep.expect_stop is not None else "")
        print(f"run {r['run']}: {r['status']}{note}: {r['reason']}", file=sys.stderr)
    if "stability_limit" in df:
        assert sweep.compare is not None       # a stability study has its comparison
        by = sweep.compare["by"]
        for key, g in df.groupby("reference_run", sort=False):
            limit = g["stability_limit"].iloc[0]
            print(f"runs {', '.join(map(str, g['run']))}: " + (f"every run completed up to {by} = {limit:g}"
                  if limit == limit else f"none completed at the smallest {by}"))
    print(f"{len(df)} runs, {len(not_done)} not completed"
          + (f" ({len(not_done) - len(bad)} of them stopped as [expect_stop] declares)" if len(bad) < len(not_done)
             else "") + f": {out / 'sweep.csv'}")
    return 0 if bad.empty else 1


if __name__ == "__main__":
    code = _worker(sys.argv[1])
    sys.stdout.flush()
    sys.stderr.flush()
    # run.json is written: skip the interpreter's teardown, which can crash natively after
    # pythonfmu FMUs ran in this process (as weldcosim's own entry points do, weldcosim/cli.py)
    os._exit(code)
