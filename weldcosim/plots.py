"""Figures of one co-simulation run, laid out like the paper's Figs. 8-20.

``make_figures(df, out_dir)`` takes the DataFrame returned by
``Master.run`` (column ``time`` [s] plus ``<instance>.<variable>`` columns in
SI units) and writes one PNG per figure.  A figure, or one line or layer of
it, whose columns are absent is left out, so a run that recorded only a
subset of the outputs still gives whatever can be drawn.

The module selects matplotlib's Agg backend when it is the first to import
pyplot. If pyplot is already loaded, the backend is not changed, because
switching it would close the caller's open figures.  Every figure is closed
right after it is saved.
"""
from __future__ import annotations

import math
import pathlib
import sys
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable, Sequence

import matplotlib

if "matplotlib.pyplot" not in sys.modules:
    matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .laws import arm  # noqa: E402
from .results import ReportContext, tracking_distance, wheel_clearances, wheel_contacts  # noqa: E402

if TYPE_CHECKING:
    import pandas as pd

    from .laws.seam import Seam

__all__ = ["make_figures", "stacked", "path_figure", "Line", "Panel", "col", "envelope", "DPI", "SIZE", "ZOOM",
           "FIGURE_FILES", "ERRORS_ZOOM", "SAFE_THETA_2", "ENVELOPE_BINS"]

from .verdict import QUALITY_DEFAULTS   # noqa: E402

DPI = 110
FIGURE_FILES = ("path.png", "errors.png", "velocities.png", "platform_twist.png", "wheel_speeds.png",
                "joint_rates.png", "joint_angles.png")
"""The files :func:`make_figures` may write (a new run removes them first)."""
SIZE = (8.0, 6.0)
ENVELOPE_BINS = 1500
"""A curve of more than 4 times this many points is drawn through its envelope in this many
stretches (:func:`envelope`): each narrower than a pixel of the figure's 880 px width."""
ZOOM = 5.0                      # s, the window of the paper's Fig. 10
ERRORS_ZOOM = 10.0              # s, the paper: "the errors go to nearly zero after about 8 s"
SAFE_THETA_2 = tuple(QUALITY_DEFAULTS["theta_2_band_deg"])    # deg, the band drawn on the joint-angle figure
MM, DEG = 1e3, 180.0 / math.pi

P, S, C = "plant.", "sensor.", "platform_controller."
M = "manipulator_controller."


@dataclass(frozen=True)
class Line:
    """One curve of a panel: ``fn(df)`` drawn when every column of ``needs`` exists.

    Attributes
    ----------
    label : str
        Legend entry.
    needs : tuple of str
        The columns ``fn`` reads.
    fn : callable(pandas.DataFrame) -> numpy.ndarray
        The values per row.
    style : dict
        Keyword arguments of ``Axes.plot``.
    """
    label: str
    needs: tuple
    fn: Callable
    style: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Panel:
    """One axes of a stacked time-series figure.

    Attributes
    ----------
    ylabel : str
        The y axis label, with its unit.
    lines : tuple of Line
    log : bool
        A log y axis.
    band : (low, high, label), optional
        A band of y to shade.
    at : tuple of float
        Times [s] whose values are marked and written on the plot.
    """
    ylabel: str
    lines: tuple
    log: bool = False
    band: tuple | None = None
    at: tuple = ()


def col(name: str, label: str, scale: float = 1.0, **style: Any) -> Line:
    """A Line plotting column ``name`` times ``scale``.

    Parameters
    ----------
    name : str
        Column ``<instance>.<variable>``.
    label : str
        Legend entry.
    scale : float
        Factor from SI to the plotted unit (``MM``: m to mm).
    **style
        Keyword arguments of ``Axes.plot``.

    Returns
    -------
    Line
    """
    return Line(label, (name,), lambda df: df[name].to_numpy() * scale, style)


def envelope(n: int, *values: np.ndarray, bins: int = ENVELOPE_BINS) -> np.ndarray | slice:
    """The points of a curve to draw so that it looks the same: its min/max envelope, stretch by stretch.

    The ``n`` points (evenly spaced in time, as a run records them) are cut into ``bins``
    stretches of equal count; of each stretch the first and the last point are kept and, of
    every array in ``values``, the point of its minimum and of its maximum, in their order. A
    peak of a single sample is kept, and a stretch narrower than a pixel is drawn as the
    vertical line its pixels show anyway. A NaN is kept too (it breaks the line, as before).

    Parameters
    ----------
    n : int
        Points of the curve.
    *values : numpy.ndarray
        The drawn coordinates, each of length ``n`` (y of a time series; x and y of a path).
    bins : int
        Stretches; a curve of at most ``4 * bins`` points is drawn whole.

    Returns
    -------
    numpy.ndarray or slice
        Indices into the curve, increasing (``slice(None)``: every point).
    """
    if n <= 4 * bins:
        return slice(None)
    k = -(-n // bins)                       # points per stretch
    m = n // k * k                          # those in whole stretches; the rest are kept as they are
    starts = np.arange(0, m, k)
    keep = [starts, starts + (k - 1), np.arange(m, n)]
    for v in values:
        a = np.asarray(v)[:m].reshape(-1, k)
        keep += [starts + np.argmin(a, axis=1), starts + np.argmax(a, axis=1)]
    return np.unique(np.concatenate(keep))


def _distance(df):
    """|R - E| [mm]."""
    return tracking_distance(df) * MM


def _suptitle(fig, caption, title):
    fig.suptitle(f"{title} — {caption}" if title else caption)


def _save(fig, path):
    import io
    from .safeio import write_bytes
    try:       # a temporary name, then renamed: a stopped run leaves no half-written figure
        buf = io.BytesIO()
        fig.savefig(buf, dpi=DPI, format="png")
        write_bytes(path, buf.getvalue())
    finally:
        plt.close(fig)
    return path


def stacked(df: pd.DataFrame, path: pathlib.Path, caption: str, title: str, panels: Sequence[Panel],
            zoom: float | None = None, marks: Sequence[float] = (),
            events: Sequence[tuple[float, str]] = ()) -> pathlib.Path | None:
    """Write panels of time series stacked over a shared time axis.

    Parameters
    ----------
    df : pandas.DataFrame
        The run; needs ``time``.
    path : pathlib.Path
        PNG to write.
    caption, title : str
        The suptitle is ``"<title> — <caption>"``.
    panels : sequence of Panel
        Lines whose columns are missing are dropped, then panels left with
        no line.
    zoom : float, optional
        If given, a second column repeats every panel over the first
        ``zoom`` seconds.
    marks : sequence of float
        Times [s] drawn as faint vertical lines (the seam's segment joints).
    events : sequence of (float, str)
        Times [s] of the run's events, drawn as red dashed lines (the first is labelled).

    Returns
    -------
    pathlib.Path or None
        ``path``, or None when nothing could be drawn (nothing is written then).
    """
    if "time" not in df or df.empty:
        return None
    rows = [(p, [ln for ln in p.lines if all(c in df for c in ln.needs)]) for p in panels]
    rows = [(p, lines) for p, lines in rows if lines]
    if not rows:
        return None
    t = df["time"].to_numpy()
    windows = [np.ones_like(t, bool)] + ([t <= zoom] if zoom else [])
    fig, axes = plt.subplots(len(rows), len(windows), sharex="col", squeeze=False,
                             figsize=SIZE, layout="constrained")
    for i, (panel, lines) in enumerate(rows):
        for j, w in enumerate(windows):
            ax = axes[i, j]
            if panel.band:
                ax.axhspan(panel.band[0], panel.band[1], color="tab:green", alpha=0.12,
                           lw=0, label=panel.band[2])
            tw = t[w]
            for ln in lines:
                y = ln.fn(df)
                yw = y[w]
                keep = envelope(len(tw), yw)
                ax.plot(tw[keep], yw[keep], label=ln.label, **{"lw": 1.2, **ln.style})
                for ta in panel.at:
                    if t[w][0] <= ta <= t[w][-1]:
                        k = int(np.argmin(np.abs(t - ta)))
                        ax.plot(t[k], y[k], "o", ms=4, color="k")
                        ax.annotate(f"{y[k]:.2f} at {t[k]:g} s", (t[k], y[k]), xytext=(6, 4),
                                    textcoords="offset points", fontsize=8)
            for k, tm in enumerate(m for m in marks if t[w][0] <= m <= t[w][-1]):
                ax.axvline(tm, color="0.6", ls=":", lw=0.8, label="seam segment joint" if k == 0 else None)
            for k, (te, _) in enumerate(e for e in events if t[w][0] <= e[0] <= t[w][-1]):
                ax.axvline(te, color="tab:red", ls="--", lw=0.9, label="event" if k == 0 else None)
            if panel.log:
                ax.set_yscale("log")
            ax.grid(True, alpha=0.3, which="both" if panel.log else "major")
            ax.set_ylabel(panel.ylabel if j == 0 else "")
        # one legend per panel, right of its last column: never over the data, never read as another panel's
        handles, labels = axes[i, 0].get_legend_handles_labels()
        if handles:
            axes[i, -1].legend(handles, labels, fontsize=8, loc="upper left",
                               bbox_to_anchor=(1.02, 1.0), borderaxespad=0)
    if zoom:
        axes[0, 0].set_title("whole run", fontsize=9)
        axes[0, 1].set_title(f"first {zoom:g} s", fontsize=9)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    _suptitle(fig, caption, title)
    return _save(fig, path)


def _junction_times(df, seam):
    """Times [s] at which the reference point R passes the seam's internal joints."""
    if seam is None or "time" not in df or S + "s_R" not in df:
        return ()
    s, t = df[S + "s_R"].to_numpy(), df["time"].to_numpy()
    idx = [int(np.searchsorted(s, sj)) for sj in seam.junctions[1:-1]]
    return tuple(t[k] for k in idx if 0 < k < len(t))


def _curve(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A path's points to draw: the envelope of both coordinates (:func:`envelope`)."""
    keep = envelope(len(x), x, y)
    return x[keep], y[keep]


def path_figure(df: pd.DataFrame, path: pathlib.Path, caption: str, title: str, context: ReportContext,
                arm_every: float | None = 10.0) -> pathlib.Path | None:
    """Write the top view (Figs. 8/16); layers whose columns are missing are left out.

    Parameters
    ----------
    df : pandas.DataFrame
        The run (``plant.*`` and ``sensor.*`` columns, SI units).
    path : pathlib.Path
        PNG to write.
    caption, title : str
        The suptitle is ``"<title> — <caption>"``.
    context : ReportContext
        The seam (drawn with its segment joints; without it the seam is drawn from
        ``sensor.x_R/y_R``), the link lengths, the half track, the platform's side (a wheel on
        the other side is marked as across the seam) and a measured seam's points.
    arm_every : float or None
        Interval [s] between arm snapshots; 0 or None draws none.

    Returns
    -------
    pathlib.Path or None
        ``path``, or None when not even the seam or torch path could be drawn.
    """
    have = lambda *names: all(n in df for n in names)      # noqa: E731
    seam, l, b, points = context.seam, context.links, context.b or 0.0, context.points
    fig, ax = plt.subplots(figsize=SIZE, layout="constrained")
    drawn = False
    if seam is not None:
        xy = np.array([seam.at(s)[:2] for s in np.linspace(0.0, seam.length, 800)])
        ax.plot(*xy.T, color="0.5", lw=4, alpha=0.45, label="seam", solid_capstyle="round")
        jx = np.array([seam.at(s)[:2] for s in seam.junctions])
        ax.plot(*jx.T, "|", color="0.3", ms=9, mew=1.5, label="seam segment joints")
    if points is not None and len(points):
        ax.plot(*np.asarray(points, dtype=float).T, "x", color="tab:red", ms=4, mew=1.0,
                label="measured seam points")
        drawn = True
        drawn = True
    elif have(S + "x_R", S + "y_R"):
        ax.plot(*_curve(df[S + "x_R"].to_numpy(), df[S + "y_R"].to_numpy()), color="0.5", lw=4, alpha=0.45,
                label="seam (reference R)")
        drawn = True
    if have(P + "x_E", P + "y_E"):
        ax.plot(*_curve(df[P + "x_E"].to_numpy(), df[P + "y_E"].to_numpy()), color="tab:red", lw=1.2,
                label="torch E")
        drawn = True
    if not drawn:
        plt.close(fig)
        return None
    if have(P + "x_P", P + "y_P"):
        x, y = df[P + "x_P"].to_numpy(), df[P + "y_P"].to_numpy()
        ax.plot(*_curve(x, y), color="tab:blue", lw=1.2, label="platform centre P")
        if have(P + "phi_P"):
            right, left = wheel_contacts(df, b)
            ax.plot(*_curve(*left.T), color="tab:green", ls="--", lw=1, label="left wheel")
            ax.plot(*_curve(*right.T), color="tab:purple", ls=":", lw=1.3, label="right wheel")
            wheels_c = wheel_clearances(df, context)
            if wheels_c is not None:        # where a wheel is across the seam, on the platform's side (§6.4)
                across = np.concatenate([pts[c < 0.0] for pts, c, _ in wheels_c.values()])
                if len(across):
                    across = across[::max(1, len(across) // 150)]
                    ax.plot(*across.T, "x", color="tab:red", ms=4, mew=1.2, label="wheel across the seam")
    arm_cols = ("time", P + "x_P", P + "y_P", P + "phi_P", P + "theta_1", P + "theta_2", P + "theta_3")
    if arm_every and arm_every > 0 and have(*arm_cols) and not df.empty:
        t = df["time"].to_numpy()
        times = np.arange(t[0], t[-1] + 1e-9, arm_every)
        labelled: list[np.ndarray] = []
        for n, k in enumerate(sorted({int(np.argmin(np.abs(t - tk))) for tk in times})):
            row = df.iloc[k]
            th1, th2, th3 = (row[P + f"theta_{i}"] for i in (1, 2, 3))
            local = np.array([(0.0, 0.0), (l[0] * math.cos(th1), l[0] * math.sin(th1)),
                              arm.wrist(th1, th2, l[0], l[1]),
                              arm.forward(th1, th2, th3, *l)[:2]])
            phi, c, s = row[P + "phi_P"], math.cos(row[P + "phi_P"]), math.sin(row[P + "phi_P"])
            world = local @ np.array([[c, s], [-s, c]]) + (row[P + "x_P"], row[P + "y_P"])
            ax.plot(*world.T, "-o", color="k", lw=0.9, ms=2.5, alpha=0.75,
                    label=f"arm P–J2–J3–E every {arm_every:g} s" if n == 0 else None)
            axle = world[0] + b * np.outer((1, -1), (-s, c))       # left wheel, right wheel
            head = world[0] + np.outer((0, 0.6), (c, s)) * b
            ax.plot(*axle.T, color="tab:blue", lw=2.5, alpha=0.45, solid_capstyle="butt",
                    label="platform axle and heading" if n == 0 else None)
            ax.plot(*head.T, color="tab:blue", lw=1.5, alpha=0.6)
            if all(math.dist(world[0], q) > 1.5 * b for q in labelled):   # labels apart, also when parked
                labelled.append(world[0])
                ax.annotate(f"{t[k]:g} s", world[0], xytext=(-4, -9), textcoords="offset points",
                            fontsize=6.5, color="0.3", ha="right")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0)
    _suptitle(fig, caption, title)
    return _save(fig, path)


def make_figures(df: pd.DataFrame, out_dir: str | pathlib.Path, context: ReportContext | None = None,
                 title: str = "", arm_every: float | None = 10.0,
                 events: Sequence[tuple[float, str]] = ()) -> list[pathlib.Path]:
    """Write the paper's figures (Figs. 8-20) of one run as PNG files.

    Parameters
    ----------
    df : pandas.DataFrame
        The run, as returned by ``Master.run``: column ``time`` [s] and
        ``plant.*``, ``sensor.*``, ``manipulator_controller.*`` and
        ``platform_controller.*`` columns in SI units.  Missing columns are
        tolerated.
    out_dir : str or pathlib.Path
        Directory for the PNGs; created if needed.
    context : ReportContext, optional
        The seam (drawn in the path figure, its segment joints marked on the time axes;
        without it the seam is drawn from ``sensor.x_R/y_R``), link lengths, half track, side
        and measured points (:meth:`ReportContext.from_scenario`; default: the paper's robot,
        no seam).
    title : str
        Run title, put in every figure's suptitle.
    arm_every : float
        Interval [s] between the arm snapshots in the path figure; 0 or None
        draws none.
    events : sequence of (float, str)
        Times [s] and descriptions of the run's events, marked on the time axes.

    Returns
    -------
    list of pathlib.Path
        The files written, in this order when present: ``path.png`` (Figs. 8/16),
        ``errors.png`` (Fig. 9), ``velocities.png`` (Figs. 10-11),
        ``platform_twist.png`` (Figs. 12/17), ``wheel_speeds.png`` (Figs. 13/20),
        ``joint_rates.png`` (Figs. 14/19), ``joint_angles.png`` (Figs. 15/18).

    Notes
    -----
    A figure is skipped when none of its lines can be drawn, and a line or
    layer is dropped when one of its columns is absent.  For example, the path
    figure draws the wheel tracks only with ``plant.phi_P``, and the arm only with
    ``time``, the platform pose and the three joint angles.
    """
    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if context is None:
        from .contract import B, L_1, L_2, L_3
        context = ReportContext(b=B, links=(L_1, L_2, L_3))
    marks = _junction_times(df, context.seam)
    ts = lambda name, caption, panels, **kw: stacked(      # noqa: E731
        df, out / name, caption, title, panels, marks=marks, events=events, **kw)
    dashed: dict[str, Any] = {"ls": "--", "lw": 1.0}
    written = [
        path_figure(df, out / "path.png", "tracking along the welding path", title, context, arm_every),
        ts("errors.png", "tracking errors", [
            Panel("e1 [mm]", (col(S + "e_1", "e1", MM),)),
            Panel("e2 [mm]", (col(S + "e_2", "e2", MM),)),
            Panel("e3 [deg]", (col(S + "e_3", "e3", DEG),))], zoom=ERRORS_ZOOM),
        ts("velocities.png", "velocities of the welding point R and the torch E", [
            Panel("speed [mm/s]", (col(M + "v_E", "torch v_E", MM),
                                   col(S + "v_R", "reference v_R", MM, **dashed))),
            Panel("angular velocity [rad/s]", (col(M + "omega_E", "torch ω_E"),
                                               col(S + "omega_R", "reference ω_R", **dashed)))],
           zoom=ZOOM),
        ts("platform_twist.png", "velocities of the platform centre P", [
            Panel("v_P [mm/s]", (col(P + "v_P", "realised v_P", MM),
                                 col(C + "v_P_cmd", "commanded v_P", MM, **dashed))),
            Panel("ω_P [rad/s]", (col(P + "omega_P", "realised ω_P"),
                                  col(C + "omega_P_cmd", "commanded ω_P", **dashed)))]),
        ts("wheel_speeds.png", "angular velocities of the wheels", [
            Panel("wheel speed [rad/s]", (col(C + "omega_rW", "right wheel ω_rW"),
                                          col(C + "omega_lW", "left wheel ω_lW", **dashed)))]),
        ts("joint_rates.png", "joint rates", [
            Panel(f"dθ{i}/dt [rad/s]", (col(M + f"dtheta_{i}", f"dθ{i}/dt"),)) for i in (1, 2, 3)]),
        ts("joint_angles.png", "joint angles and tracking distance", [
            Panel("joint angle [deg]", tuple(col(P + f"theta_{i}", f"θ{i}", DEG) for i in (1, 2, 3)),
                  band=(*SAFE_THETA_2, "θ2 safe band")),
            Panel("|R − E| [mm]", (Line("|R − E|", (S + "x_R", S + "y_R", P + "x_E", P + "y_E"),
                                        _distance),), log=True, at=(2.0, 4.0))]),
    ]
    return [p for p in written if p is not None]
