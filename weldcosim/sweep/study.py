"""The study: a sweep's runs, their table (``sweep.csv``) and figure (``sweep.png``).

:func:`run_sweep` expands nothing itself (:mod:`weldcosim.sweep.format` did), skips the runs
already done in the sweep's directory, hands the rest to an engine
(:mod:`weldcosim.sweep.engines`), and writes ``DIR/sweep.csv``: a row per run, a run that failed
(its scenario is wrong, it stopped early, its process died) being a row that says why, not the
end of the sweep. ``DIR/runs/<id>/`` gets the run's ``results.csv``, ``summary.json`` and
``run.json`` (the row), written only once the run is over. Stopped (Ctrl-C, SIGTERM), it ends
the runs' processes and writes the table of the runs done so far.

A ``[compare]`` table adds each run's torch-path difference from the finest run of its group
(the step-size study, ``scenarios/sweeps/step_study.toml``).
"""
from __future__ import annotations

import json
import os
import sys
from pathlib import Path
from typing import Any, Sequence, TextIO

import numpy as np
import pandas as pd
from tqdm import tqdm

from ..assembly import build_shipped
from ..paths import default_fmu_dir
from ..plots import FIGURE_FILES, figure, save_png
from ..runner import LOCK_FILE, RUN_FILES, OutputDir
from ..safeio import output_dir, refuse_symlink, write_text
from ..scenario import ScenarioError
from ..writers import read_results
from . import engines
from .engines import ENGINES
from .format import Sweep

__all__ = ["run_sweep", "compare_paths", "finished"]

_DONE = ("completed", "stopped", "error")      # a run in one of these states is not redone


def _specs(sweep: Sweep, out: Path, fmu_dir: str | None, fmi_c: bool) -> list[dict]:
    return [{"id": r.id, "base": str(r.base), "overrides": r.overrides, "varied": r.varied,
             "out": str(out.resolve() / "runs" / r.id), "fmu_dir": fmu_dir, "fmi_c": fmi_c} for r in sweep.runs]


def _refuse_links(out: Path, specs: list[dict]) -> None:
    """Every directory and file the sweep writes, checked before any run: no symbolic link among them."""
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


def finished(spec: dict) -> dict | None:
    """The row of a run done before with the same overrides (a resumed sweep skips it).

    Parameters
    ----------
    spec : dict
        The run's spec (``out``, ``base``, ``overrides``).

    Returns
    -------
    dict or None
        Its ``run.json`` when it completed, stopped or failed with these overrides; None when it
        is to be done (never done, interrupted, or done with other overrides).
    """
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
    if engine not in ENGINES:
        raise ValueError(f"engine: expected one of {', '.join(ENGINES)}, found {engine!r}")
    workers = workers or os.cpu_count() or 1
    if workers < 1:
        raise ValueError(f"workers: expected at least 1, found {workers}")
    out = Path(out_dir)
    held = OutputDir(out, "sweep")      # refuses links; a second sweep into the same directory is refused
    try:
        return _sweep(sweep, out, workers, engine, scheduler, fmu_dir, fmi_c, stream, security)
    finally:
        held.release()


def _sweep(sweep: Sweep, out: Path, workers: int, engine: str, scheduler: str | None, fmu_dir: Any,
           fmi_c: bool, stream: TextIO | None, security: Any) -> Any:
    engines.start()
    if fmu_dir is None and not (engine == "dask" and scheduler):
        fmu_dir = default_fmu_dir()
        build_shipped(fmu_dir)              # once here, not in every process at the same time
    specs = _specs(sweep, out, str(fmu_dir) if fmu_dir else None, fmi_c)
    _refuse_links(out, specs)
    rows: dict[str, dict] = {}
    todo = []
    for spec in specs:
        row = finished(spec)
        if row is None:
            todo.append(spec)
        else:
            rows[spec["id"]] = row
    stream = stream or sys.stderr
    print(f"{sweep.name}: {len(specs)} runs" + (f", {len(rows)} already done" if rows else ""), file=stream)
    bar = tqdm(total=len(specs), initial=len(rows), desc=sweep.name, file=stream, dynamic_ncols=True,
               bar_format="{desc}: {percentage:3.0f}%|{bar}| {n_fmt}/{total_fmt} runs{postfix} "
                          "[{elapsed} elapsed, {remaining} left]")
    failed = 0
    try:
        if todo:
            runner = engines.run_local if engine == "local" else engines.run_dask
            for row in runner(todo, workers, scheduler, security):
                rows[row["run"]] = row
                if row.get("status") != "completed":
                    failed += 1
                    bar.set_postfix_str(f"{failed} not completed", refresh=False)
                    bar.write(f"run {row['run']}: {row.get('status')}", file=stream)
                bar.update(1)
    except KeyboardInterrupt:
        _table(sweep, specs, rows, out)
        bar.write(f"interrupted: {len(rows)} of {len(specs)} runs done; the same command resumes the sweep",
                  file=stream)
        raise
    finally:
        bar.close()
    return _table(sweep, specs, rows, out, figure=True)


def _table(sweep: Sweep, specs: list[dict], rows: dict, out: Path, figure: bool = False) -> Any:
    df = pd.DataFrame([rows[s["id"]] for s in specs if s["id"] in rows])
    if sweep.compare is not None and len(df):
        df = compare_paths(df, out, sweep.compare["by"], sweep.compare["group"])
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
    path = Path(out_dir) / "runs" / str(run) / "results.csv"
    if not path.is_file():
        return None
    df = read_results(path, usecols=["time", "plant.x_E", "plant.y_E"])
    df.index = (df.pop("time") * 1e6).round().astype("int64")      # µs: the same instant in both runs
    return df.rename(columns={"plant.x_E": "x_E", "plant.y_E": "y_E"})


def _figure(df: Any, sweep: Sweep, out: Path) -> None:
    fig = figure(figsize=(7, 4.5), dpi=120)
    ax = fig.subplots()
    if sweep.compare is not None and "torch_path_diff_m" in df:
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
    save_png(fig, out / "sweep.png")


