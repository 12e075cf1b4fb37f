"""``weldcosim compare RUN_DIR RUN_DIR ...``: runs side by side, to see what a swap changed.

One table of the runs' summaries (``summary.json``), a column per run, and
one overlay figure, ``compare.png``: the tracking distance |R-E| (log
scale), the true lateral error e_2 (from R and E, not what the sensor gave),
theta_2 and both wheel speeds, a line per run, one legend per panel.
"""
from __future__ import annotations

import json
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .safeio import output_dir

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["load_run", "summary_table", "compare_figure"]


def load_run(run_dir: str | Path) -> tuple[dict, "pd.DataFrame"]:
    """A run's ``summary.json`` and ``results.csv``.

    Parameters
    ----------
    run_dir : str or Path
        An output directory of ``weldcosim run``.

    Returns
    -------
    (summary, data) : tuple of (dict, pandas.DataFrame)

    Raises
    ------
    ValueError
        Naming the directory and the missing file.
    """
    from .writers import read_results  # pandas: 0.6 s CPU (benchmarks/bench_imports.py), not for --help
    run_dir = Path(run_dir)
    missing = [f for f in ("summary.json", "results.csv") if not (run_dir / f).is_file()]
    if missing:
        raise ValueError(f"{run_dir}: no {' and no '.join(missing)} (expected an output directory of weldcosim run)")
    return json.loads((run_dir / "summary.json").read_text()), read_results(run_dir / "results.csv")


def _flat(d, prefix=""):
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            yield from _flat(v, key + ".")
        elif isinstance(v, (int, float, bool, str)) and key not in ("file", "scenario"):   # the header names the run
            yield key, v


def _cell(v):
    if isinstance(v, bool) or isinstance(v, str):
        return str(v)
    if isinstance(v, float):
        return f"{v:.4g}" if math.isfinite(v) else str(v)
    return str(v)


def summary_table(summaries: dict[str, dict]) -> str:
    """The summaries side by side: a row per value, a column per run.

    Parameters
    ----------
    summaries : dict of str to dict
        Run label -> its ``summary.json``.

    Returns
    -------
    str
        A plain-text table; keys end in their unit (``distance_R_E_m``), as in the summaries.
    """
    rows: dict[str, dict[str, object]] = {}
    for label, s in summaries.items():
        for k, v in _flat(s):
            rows.setdefault(k, {})[label] = v
    width = max([len(k) for k in rows] + [3])
    cols = [max([12, len(label)] + [len(_cell(v[label])) for v in rows.values() if label in v])
            for label in summaries]
    lines = [" " * width + "  " + "  ".join(f"{label:>{w}s}" for label, w in zip(summaries, cols))]
    for k, vals in rows.items():
        lines.append(f"{k:{width}s}  " + "  ".join(f"{_cell(vals[label]) if label in vals else '-':>{w}s}"
                                                  for label, w in zip(summaries, cols)))
    return "\n".join(lines)


def compare_figure(runs: dict[str, "pd.DataFrame"], path: str | Path) -> Path:
    """Overlay |R-E|, e_2, theta_2 and the wheel speeds of several runs.

    Parameters
    ----------
    runs : dict of str to pandas.DataFrame
        Run label -> its results (columns ``time`` [s], ``instance.variable`` in SI units).
    path : str or Path
        The PNG to write.

    Returns
    -------
    Path
    """
    # matplotlib, numpy: 0.7 s CPU (benchmarks/bench_imports.py), not for `weldcosim compare --help`
    import numpy as np

    from .plots import figure, save_png
    from .results import tracking_distance
    fig = figure(figsize=(9, 12))
    axes = fig.subplots(5, 1, sharex=True)
    panels = [("|R-E| [mm]", lambda df: 1e3 * tracking_distance(df), "log"),
              ("true e_2 [mm]\n(from R and E)", lambda df: 1e3 * _true_e_2(df), "symlog"),
              ("theta_2 [deg]", lambda df: np.degrees(df["plant.theta_2"].to_numpy()), None),
              ("omega_rW [rad/s]", lambda df: df["platform_controller.omega_rW"].to_numpy(), None),
              ("omega_lW [rad/s]", lambda df: df["platform_controller.omega_lW"].to_numpy(), None)]
    styles: list[dict[str, Any]] = [{"lw": 2.2, "alpha": 0.5}, {"lw": 1.1, "ls": "--"}, {"lw": 1.1, "ls": ":"}, {"lw": 1.0, "ls": "-."}]
    for ax, (label, values, scale) in zip(axes, panels):
        for k, (run, df) in enumerate(runs.items()):
            try:
                y = values(df)
            except KeyError:        # not recorded in this run
                continue
            ax.plot(df["time"], np.maximum(y, 1e-7) if scale == "log" else y, label=run,
                    **styles[k % len(styles)])      # the first run wide and faint: the others stay visible on it
        ax.set_ylabel(label)
        if scale == "log":
            ax.set_yscale("log")
        elif scale == "symlog":
            ax.set_yscale("symlog", linthresh=1e-3)
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle("weldcosim compare: " + ", ".join(runs))
    fig.tight_layout()
    path = Path(path)
    output_dir(path.parent)
    return save_png(fig, path)


def _true_e_2(df):
    """e_2 of eq. (8) from the reference point and the torch pose: what a sensor should have measured."""
    import numpy as np  # 0.2 s CPU, not for --help
    dx = df["sensor.x_R"].to_numpy() - df["plant.x_E"].to_numpy()
    dy = df["sensor.y_R"].to_numpy() - df["plant.y_E"].to_numpy()
    phi = df["plant.phi_E"].to_numpy()
    return -np.sin(phi) * dx + np.cos(phi) * dy
