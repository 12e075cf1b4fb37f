"""Figures of one co-simulation run, laid out like the paper's Figs. 8-20.

``make_figures(df, out_dir)`` takes the DataFrame returned by
``Master.run`` (column ``time`` [s] plus ``<instance>.<variable>`` columns in
SI units) and writes one PNG per figure.  A figure, or one line or layer of
it, whose columns are absent is left out, so a run that recorded only a
subset of the outputs still gives whatever can be drawn.

The figures are drawn without pyplot (:func:`figure`: a matplotlib ``Figure`` on its own
Agg canvas), so the caller's backend and open figures are left alone and nothing needs
closing. Each is laid out once from its measured labels and legends (:func:`_arrange`)
rather than by the constrained layout, which drew every figure twice, and a long series
is drawn through its min/max envelope (:func:`envelope`), taken chunk by chunk of rows.
:func:`make_figures` draws its figures in one pass (:func:`one_pass`: one renderer, the garbage
collector kept off the older objects, text unhinted). The ticks, grid lines and tick labels of
an axes are one artist (:class:`Ticks`: matplotlib's own locators and formatters, drawn as two
paths and plain texts) on axes that make no matplotlib tick (:class:`_Axes`); the renderer draws
a text it has drawn before from the image it made then (:class:`_Renderer`), and the PNG rows go
to zlib unfiltered (:func:`png_encode`).
"""
from __future__ import annotations

import contextlib
import gc
import io
import math
import pathlib
import struct
import zlib
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable, Iterator, Sequence, cast

import matplotlib as mpl
import numpy as np
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.axis import XAxis, YAxis
from matplotlib.backends.backend_agg import FigureCanvasAgg, RendererAgg, get_hinting_flag
from matplotlib.figure import Figure
from matplotlib.font_manager import FontProperties, fontManager, get_font
from matplotlib.lines import Line2D
from matplotlib.path import Path as MplPath
from matplotlib.ticker import NullLocator
from matplotlib.transforms import Bbox, IdentityTransform
from PIL import Image

from .contract import L_1, L_2, L_3, B
from .laws import arm
from .results import CHUNK_ROWS, ReportContext, tracking_distance, wheel_clearances, wheel_contacts
from .safeio import write_bytes
from .verdict import QUALITY_DEFAULTS

if TYPE_CHECKING:
    import pandas as pd

    from .laws.seam import Seam

__all__ = ["make_figures", "stacked", "path_figure", "Line", "Panel", "col", "envelope", "DPI", "SIZE", "ZOOM",
           "FIGURE_FILES", "ERRORS_ZOOM", "SAFE_THETA_2", "ENVELOPE_BINS", "figure", "png_bytes", "save_png",
           "series", "PNG_COMPRESS_LEVEL", "png_encode", "one_pass", "TEXT_HINTING", "Ticks", "Tick", "log_label", "vlines"]

DPI = 110
FIGURE_FILES = ("path.png", "errors.png", "velocities.png", "platform_twist.png", "wheel_speeds.png",
                "joint_rates.png", "joint_angles.png")
"""The files :func:`make_figures` may write (a new run removes them first)."""
SIZE = (8.0, 6.0)
ENVELOPE_BINS = 1000
"""A series of more than twice this many points is drawn through its envelope in this many
stretches (:func:`envelope`), each narrower than a pixel of the figure's 880 px width: at most
``2 * ENVELOPE_BINS + 2`` points per coordinate, whatever the run's length."""
PNG_COMPRESS_LEVEL = 3
"""zlib level of the PNGs (:func:`png_encode`): 3 deflates in about half the time of the default 6, files ~8 % larger."""
TEXT_HINTING = "none"
"""``text.hinting`` of the figures drawn in :func:`one_pass`: FreeType's default hinting costs about
a tenth of a default run's figures; unhinted glyphs are a little softer, the same text."""
_PAD = 4.0                      # pt between the figure's edge, or between two columns, and what they hold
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
    stretches of equal count (the last one shorter); of each stretch the point of the minimum
    and of the maximum of every array in ``values`` are kept, in their order, and so are the
    first and the last point of the curve. A peak of a single sample is kept, and a stretch
    narrower than a pixel is drawn as the vertical line its pixels show anyway. A NaN is kept
    too (it breaks the line, as before).

    Parameters
    ----------
    n : int
        Points of the curve.
    *values : numpy.ndarray
        The drawn coordinates, each of length ``n`` (y of a time series; x and y of a path).
    bins : int
        Stretches; a curve of at most ``2 * bins`` points is drawn whole.

    Returns
    -------
    numpy.ndarray or slice
        Indices into the curve, increasing (``slice(None)``: every point).
    """
    if n <= 2 * bins:
        return slice(None)
    return _extremes(values, 0, n, -(-n // bins), n)


def _extremes(values: Sequence[np.ndarray], start: int, stop: int, k: int, n: int) -> np.ndarray:
    """Indices (from ``start``) of each ``k``-point stretch's extremes of ``values`` over rows [start, stop).

    ``start`` is a multiple of ``k``, so chunks of rows give the stretches of the whole curve;
    the first and last of its ``n`` points are added where they fall in.
    """
    m = (stop - start) // k * k                     # the points in whole stretches; the rest is one more
    starts = np.arange(start, start + m, k)
    keep = [np.array([i for i in (0, n - 1) if start <= i < stop], dtype=np.intp)]
    for v in values:
        a = np.asarray(v)
        whole = a[:m].reshape(-1, k)
        keep += [starts + np.argmin(whole, axis=1), starts + np.argmax(whole, axis=1)]
        if m < len(a):
            keep.append(start + m + np.array([np.argmin(a[m:]), np.argmax(a[m:])]))
    return np.unique(np.concatenate(keep))


def series(df: pd.DataFrame, fn: Callable[[pd.DataFrame], Any], stop: int | None = None,
           bins: int = ENVELOPE_BINS, chunk: int = CHUNK_ROWS) -> tuple[np.ndarray, list[np.ndarray]]:
    """Rows [0, stop) of ``fn``'s coordinates through their :func:`envelope`, taken chunk by chunk.

    ``fn(frame)`` gives one array per coordinate for a frame's rows (or one array). It is called
    on slices of at most about ``chunk`` rows, so only the kept points of a long run are ever
    held in full: no full-length copy besides the recorded columns.

    Parameters
    ----------
    df : pandas.DataFrame
        The run.
    fn : callable(pandas.DataFrame) -> numpy.ndarray or tuple of them
        The coordinates per row (the same for every slice of rows as for the whole).
    stop : int, optional
        Rows to take (default: all).
    bins, chunk : int
        Stretches of the envelope; rows per call of ``fn``.

    Returns
    -------
    (numpy.ndarray, list of numpy.ndarray)
        The kept rows' indices, increasing, and each coordinate at them.
    """
    n = len(df) if stop is None else stop
    k = 1 if n <= 2 * bins else -(-n // bins)
    step = max(k, chunk // k * k)                   # whole stretches per chunk
    rows, coords = [], []
    for a in range(0, n, step):
        b = min(n, a + step)
        v = fn(df.iloc[a:b])
        v = (v,) if isinstance(v, np.ndarray) else tuple(v)
        keep = np.arange(a, b) if k == 1 else _extremes(v, a, b, k, n)
        rows.append(keep)
        coords.append([np.asarray(c)[keep - a] for c in v])
    if not rows:
        return np.empty(0, np.intp), []
    return np.concatenate(rows), [np.concatenate(c) for c in zip(*coords)]


def _distance(df):
    """|R - E| [mm]."""
    return tracking_distance(df) * MM


def _suptitle(fig, caption, title):
    fig.suptitle(f"{title} — {caption}" if title else caption)


class _Renderer(RendererAgg):
    """An Agg renderer that lays out and renders a plain text once, when it is first measured.

    matplotlib (3.10 on) shapes a text to measure it, shapes it again to draw it, and renders
    it glyph by glyph through FreeType, in Python, at every draw; the figures of a run measure
    and write the same tick labels, axis labels and legend entries many times. Here one layout
    (``FT2Font.set_text``) gives a text's extents and, drawn into one bitmap, its image, kept for
    the renderer's life; the image is placed on whole pixels and turned by Agg, as matplotlib drew
    text up to 3.9. Mathtext, font features and text drawn without antialiasing are drawn as
    matplotlib draws them.
    """

    def __init__(self, width: float, height: float, dpi: float) -> None:
        super().__init__(width, height, dpi)
        self._texts: dict[tuple, tuple[tuple[float, float, float], np.ndarray, float, float]] = {}

    def _text(self, s: str, prop: Any) -> tuple[tuple[float, float, float], np.ndarray, float, float] | None:
        """A plain text's (width, height, descent) [px], image (uint8) and the image's offset [px]; None:
        this matplotlib's fonts cannot draw into one bitmap."""
        key = (s, hash(prop), get_hinting_flag())
        hit = self._texts.get(key)
        if hit is None:
            font = self._prepare_font(prop)
            if not hasattr(font, "draw_glyphs_to_bitmap"):
                return None
            font.set_text(s, 0.0, flags=get_hinting_flag())
            w, h = font.get_width_height()
            d = font.get_descent() / 64.0
            font.draw_glyphs_to_bitmap(antialiased=True)
            xo, yo = font.get_bitmap_offset()
            image = np.array(font.get_image(), np.uint8)
            hit = self._texts[key] = ((w / 64.0, h / 64.0, d), image, xo / 64.0, yo / 64.0)
        return hit

    def get_text_width_height_descent(self, s: str, prop: Any, ismath: Any) -> tuple[float, float, float]:
        hit = None if ismath else self._text(s, prop)
        return super().get_text_width_height_descent(s, prop, ismath) if hit is None else hit[0]

    def draw_text(self, gc: Any, x: float, y: float, s: str, prop: Any, angle: float,
                  ismath: Any = False, mtext: Any = None) -> None:
        plain = not ismath and (mtext is None or (mtext.get_fontfeatures() is None and mtext.get_language() is None))
        hit = self._text(s, prop) if plain and gc.get_antialiased() else None
        if hit is None:
            return super().draw_text(gc, x, y, s, prop, angle, ismath=ismath, mtext=mtext)
        (_, _, d), image, xo, yo = hit
        if image.size:          # as RendererAgg.draw_text up to matplotlib 3.9: y the bitmap's bottom, downwards
            a = math.radians(angle)
            self._renderer.draw_text_image(image, round(x + xo + d * math.sin(a)),
                                           round(y + yo + d * math.cos(a)) + 1, angle, gc)

    def _get_font_height_metrics(self, prop: Any) -> tuple[float | None, float | None, float | None]:
        """The hook through which ``Text`` asks a renderer for a font's ascent, descent and line gap [px]:
        read from the font's tables once (:func:`_font_height`) instead of at every text's layout."""
        return _font_height(prop, self.dpi) or (None, None, None)


class _Canvas(FigureCanvasAgg):
    """An Agg canvas that draws with :class:`_Renderer`, on the renderer of :func:`one_pass` while one is open.

    matplotlib caches text metrics per renderer and :class:`_Renderer` a text's image, so the
    figures of one pass, drawn one after the other, measure and render each tick label and legend
    entry once; they also share one pixel buffer.
    """

    shared: dict[tuple, RendererAgg] | None = None      # (width, height, dpi) -> renderer; None: no pass open

    def get_renderer(self) -> RendererAgg:
        w, h = self.get_width_height(physical=True)
        key = (w, h, self.figure.dpi)
        if _Canvas.shared is None:
            if self._lastKey != key:
                self.renderer = _Renderer(w, h, self.figure.dpi)
        else:
            if key not in _Canvas.shared:
                _Canvas.shared[key] = _Renderer(w, h, self.figure.dpi)
            self.renderer = _Canvas.shared[key]
        self._lastKey = key             # type: ignore[assignment]  # what FigureCanvasAgg.get_renderer stores
        return self.renderer


@contextlib.contextmanager
def one_pass() -> Iterator[None]:
    """Figures drawn and saved one after the other, cheaper: one renderer, no garbage collection
    scanning the objects that existed before (``gc.freeze``; matplotlib's artists make many cycles),
    and text without hinting (:data:`TEXT_HINTING`; the caller's rcParams are left as they were).

    Inside it, a figure's pixels are those of the last one drawn: read each (:func:`png_bytes`)
    before the next one is drawn or laid out. Nested passes share the outer one's renderer.

    Yields
    ------
    None
        The figures are drawn and saved inside the ``with`` block.
    """
    if _Canvas.shared is not None:
        yield
        return
    freeze = gc.isenabled() and gc.get_freeze_count() == 0    # leave a caller's frozen objects alone
    if freeze:
        gc.freeze()
    _Canvas.shared = {}
    try:
        with mpl.rc_context({"text.hinting": TEXT_HINTING}):   # measured and drawn alike: the whole pass
            yield
    finally:
        _Canvas.shared = None
        if freeze:
            gc.unfreeze()


def figure(figsize: tuple[float, float] = SIZE, dpi: float = DPI) -> Figure:
    """A matplotlib ``Figure`` on its own Agg canvas: no pyplot, nothing to close.

    Parameters
    ----------
    figsize : (float, float)
        Width and height [in].
    dpi : float
        Pixels per inch of the PNG.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = Figure(figsize=figsize, dpi=dpi)
    _Canvas(fig)
    return fig


def png_bytes(fig: Figure) -> bytes:
    """The figure drawn once, as PNG bytes (RGB: its white background is opaque; :func:`png_encode`).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        Made by :func:`figure`.

    Returns
    -------
    bytes
    """
    fig.canvas.draw()
    w, h = fig.canvas.get_width_height(physical=True)
    # Pillow drops the alpha channel in C, several times faster than a strided numpy copy
    rgb = Image.frombuffer("RGBA", (w, h), fig.canvas.buffer_rgba(), "raw", "RGBA", 0, 1).convert("RGB")  # type: ignore[attr-defined]
    return png_encode(np.frombuffer(rgb.tobytes(), np.uint8).reshape(h, w, 3), fig.dpi)


def png_encode(rgb: np.ndarray, dpi: float, level: int = PNG_COMPRESS_LEVEL) -> bytes:
    """An RGB image as PNG bytes: its rows unfiltered (PNG filter type 0), deflated at zlib ``level``.

    Pillow chooses one of PNG's five filters for every row, trying each, which is most of its time
    on a figure; a figure is mostly flat colour, and unfiltered rows deflate as small (~1 %).

    Parameters
    ----------
    rgb : numpy.ndarray
        Shape (height, width, 3), uint8.
    dpi : float
        Written as the PNG's pixel density (pHYs).
    level : int
        zlib level.

    Returns
    -------
    bytes
    """
    h, w, _ = rgb.shape
    rows = np.empty((h, 1 + 3 * w), np.uint8)
    rows[:, 0] = 0                                  # each row's filter type: none
    rows[:, 1:] = rgb.reshape(h, 3 * w)
    ppm = int(dpi / 0.0254 + 0.5)                   # pixels per metre

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
    return b"".join((b"\x89PNG\r\n\x1a\n", chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)),
                     chunk(b"pHYs", struct.pack(">IIB", ppm, ppm, 1)), chunk(b"IDAT", zlib.compress(rows.data, level)),
                     chunk(b"IEND", b"")))


def save_png(fig: Figure, path: str | pathlib.Path) -> pathlib.Path:
    """Write the figure as a PNG: a temporary name, then renamed, so a stopped run leaves no half figure.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        Made by :func:`figure`.
    path : str or pathlib.Path

    Returns
    -------
    pathlib.Path
    """
    return write_bytes(path, png_bytes(fig))


def _save(fig: Figure, path: pathlib.Path) -> pathlib.Path:
    return save_png(fig, path)


_SUPERSCRIPT = str.maketrans("-−0123456789", "⁻⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


def log_label(v: float) -> str:
    """A log axis' tick label without mathtext: ``10⁻³`` for a power of ten, else the number (``0.2``).

    Parameters
    ----------
    v : float
        The tick's value (> 0).

    Returns
    -------
    str
    """
    e = math.log10(v) if v > 0 else math.nan
    if math.isfinite(e) and abs(e - round(e)) < 1e-9:
        return "10" + str(int(round(e))).translate(_SUPERSCRIPT)
    return f"{v:g}".replace("-", "\N{MINUS SIGN}")


@dataclass(frozen=True)
class Tick:
    """One tick of :class:`Ticks`: where, major or minor, and its label ("" for none)."""
    value: float
    px: float
    major: bool
    label: str


class Ticks(Artist):
    """The ticks, grid lines and tick labels of one axes, drawn as two paths and plain texts.

    matplotlib makes five artists for every tick (two marks, a grid line, two labels), lays each
    out on every draw and again to measure it: more than half of a default run's figures' CPU. Here
    the axis' own locators and formatters give the same ticks and labels (a log axis' labels as
    :func:`log_label`, not mathtext); the axis itself draws only its label.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Its axes' locators and formatters are kept here; :meth:`take` gives the axes none and adds this.
    xlabels, ylabels : bool
        Label the x (y) ticks (False: marks only, as the upper panels of a shared time axis).
    grid : bool
        Grid lines at the major ticks, and at the minor ticks of a log axis.
    """
    zorder = 1.5            # the grid under the data, as matplotlib's (axes.axisbelow = "line")

    def __init__(self, ax: Any, xlabels: bool = True, ylabels: bool = True, grid: bool = True) -> None:
        super().__init__()
        self.ax, self.grid, self.labelled = ax, grid, {"x": xlabels, "y": ylabels}
        self.locators = {name: (axis.get_major_locator(), axis.get_minor_locator(), axis.get_major_formatter(),
                                axis.get_scale() == "log") for name, axis in (("x", ax.xaxis), ("y", ax.yaxis))}
        self.set_figure(ax.figure)
        self.set_clip_on(False)

    @classmethod
    def take(cls, axes: np.ndarray) -> dict[Any, Ticks]:
        """The ticks of a grid of axes taken over, x labels on the bottom row only (a column shares its x).

        All are made before any axis loses its locators: axes sharing an axis share its locators.

        Parameters
        ----------
        axes : numpy.ndarray
            The figure's axes, a 2-D grid (rows of columns).

        Returns
        -------
        dict
            The ``Ticks`` artist of each axes, by axes.
        """
        ticks = {ax: cls(ax, xlabels=i == len(axes) - 1) for i, row in enumerate(axes) for ax in row}
        for ax, t in ticks.items():
            for axis in (ax.xaxis, ax.yaxis):
                axis.set_major_locator(NullLocator())
                axis.set_minor_locator(NullLocator())
            ax.grid(False)
            ax.add_artist(t)
        return ticks

    def ticks(self, name: str) -> list[Tick]:
        """The ticks of axis ``name`` in view, as matplotlib would draw them, minor ones too.

        Parameters
        ----------
        name : str
            ``"x"`` or ``"y"``.

        Returns
        -------
        list of Tick
            Major ticks first, each with its value, pixel position and label ("" where unlabelled).
        """
        major, minor, fmt, log = self.locators[name]
        axis = self.ax.xaxis if name == "x" else self.ax.yaxis
        lo, hi = sorted(axis.get_view_interval())
        tr = self.ax.get_xaxis_transform() if name == "x" else self.ax.get_yaxis_transform()
        i = 0 if name == "x" else 1
        edge = sorted(self.ax.bbox.intervalx if name == "x" else self.ax.bbox.intervaly)
        tol = 1e-10 * (edge[1] - edge[0]) + 1e-6

        def inview(locs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            locs = np.asarray(locs, float)
            slack = 1e-10 * (hi - lo)
            locs = locs[locs > 0] if log else locs[(locs >= lo - slack) & (locs <= hi + slack)]
            if not len(locs):
                return locs, locs
            xy = np.zeros((len(locs), 2))
            xy[:, i] = locs
            with np.errstate(invalid="ignore", divide="ignore"):
                px = tr.transform(xy)[:, i]
            ok = (px >= edge[0] - tol) & (px <= edge[1] + tol)
            return locs[ok], px[ok]
        big, big_px = inview(major())
        small, small_px = (np.empty(0), np.empty(0)) if isinstance(minor, NullLocator) else inview(minor())
        if len(big) and len(small):                 # a minor tick where a major one is: matplotlib drops it
            keep = np.min(np.abs(small[:, None] - big[None, :]), axis=1) > 1e-9 * np.abs(small)
            small, small_px = small[keep], small_px[keep]
        labelled = self.labelled[name]
        if log:
            texts = [log_label(v) for v in big]
            # under a decade (fewer than two powers of ten) matplotlib labels the minor ticks too
            small_texts = [log_label(v) for v in small] if len(big) < 2 else [""] * len(small)
        else:
            texts = list(fmt.format_ticks(big)) if len(big) else []
            small_texts = [""] * len(small)
        out = [Tick(float(v), float(p), True, s if labelled else "") for v, p, s in zip(big, big_px, texts)]
        out += [Tick(float(v), float(p), False, s if labelled else "") for v, p, s in zip(small, small_px, small_texts)]
        return out

    def offset(self, name: str) -> str:
        """The axis' offset or scale text, as matplotlib writes above (x: right of) the labels.

        Parameters
        ----------
        name : str
            ``"x"`` or ``"y"``.

        Returns
        -------
        str
            For example ``"1e−5"``; ``""`` where there is none (log axes, unlabelled axes).
        """
        _, _, fmt, log = self.locators[name]
        return "" if log or not self.labelled[name] or not hasattr(fmt, "get_offset") else fmt.get_offset()

    def _labels(self, r: Any, name: str, ticks: Sequence[Tick]) -> list[tuple[str, float, float, float, float]]:
        """(text, x, y of the baseline's left end [px, y up], width, ascent/descent box) of each label and offset."""
        prop = _tick_font()
        ascent, descent = _ascent_descent(r, prop)
        scale = self.ax.figure.dpi / 72
        bb = self.ax.bbox
        out = []
        for t in ticks:
            if not t.label:
                continue
            w = _metrics(r, t.label, prop)[0]
            gap = (_rc_tick(name, t.major, "size") + _rc_tick(name, t.major, "pad")) * scale
            if name == "x":                        # centred under the tick, its top at the gap
                out.append((t.label, t.px - w / 2, bb.y0 - gap - ascent, w, ascent + descent))
            else:                                  # right-aligned, its baseline's middle at the tick
                out.append((t.label, bb.x0 - gap - w, t.px - ascent / 2, w, ascent + descent))
        off = self.offset(name)
        if off:
            w = _metrics(r, off, prop)[0]
            if name == "y":                        # above the axes, left: where the layout leaves room
                out.append((off, bb.x0, bb.y1 + 3 * scale, w, ascent + descent))
            else:
                low = min((y for _, _, y, _, _ in out), default=bb.y0 - ascent)
                out.append((off, bb.x1 - w, low - descent - 3 * scale - ascent, w, ascent + descent))
        return out

    def label_boxes(self, r: Any) -> list[Any]:
        """The window extents of the tick labels and offset texts drawn now.

        Parameters
        ----------
        r : RendererBase
            The renderer that measures the texts.

        Returns
        -------
        list of matplotlib.transforms.Bbox
            One box [px] per label and offset text.
        """
        descent = _ascent_descent(r, _tick_font())[1]
        return [Bbox.from_bounds(x, y - descent, w, h) for name in ("x", "y")
                for _, x, y, w, h in self._labels(r, name, self.ticks(name))]

    def reach(self, r: Any, name: str) -> float:
        """How far the labels reach out from the axes' bottom (x) or left (y) edge.

        Parameters
        ----------
        r : RendererBase
            The renderer that measures the texts.
        name : str
            ``"x"`` or ``"y"``.

        Returns
        -------
        float
            The reach [px]; 0 when the axis has no label.
        """
        boxes = self._labels(r, name, self.ticks(name))
        if name == "x":
            descent = _ascent_descent(r, _tick_font())[1]
            return max((self.ax.bbox.y0 - (y - descent) for _, _, y, _, _ in boxes), default=0.0)
        return max((self.ax.bbox.x0 - x for _, x, _, _, _ in boxes), default=0.0)

    def get_window_extent(self, renderer: Any = None) -> Any:
        """The axes' box and its tick labels' boxes [px], for the layout (matplotlib's Artist API).

        Parameters
        ----------
        renderer : RendererBase, optional
            The renderer that measures the texts; the figure canvas' by default.

        Returns
        -------
        matplotlib.transforms.Bbox
            The union of the boxes.
        """
        r = renderer or self.ax.figure.canvas.get_renderer()
        return Bbox.union([self.ax.bbox, *self.label_boxes(r)])

    def draw(self, renderer: Any) -> None:
        """Draw the tick marks, the grid and the tick labels (matplotlib's Artist API).

        Parameters
        ----------
        renderer : RendererBase
            The renderer to draw with.
        """
        if not self.get_visible():
            return
        scale, bb, h = self.ax.figure.dpi / 72, self.ax.bbox, renderer.height
        marks: dict[bool, list] = {True: [], False: []}
        grid: list = []
        for name in ("x", "y"):
            ticks = self.ticks(name)
            log = self.locators[name][3]
            for t in ticks:
                n = _rc_tick(name, t.major, "size") * scale
                if name == "x":
                    marks[t.major].append(((t.px, bb.y0), (t.px, bb.y0 - n)))
                    if self.grid and (t.major or log):
                        grid.append(((t.px, bb.y0), (t.px, bb.y1)))
                else:
                    marks[t.major].append(((bb.x0, t.px), (bb.x0 - n, t.px)))
                    if self.grid and (t.major or log):
                        grid.append(((bb.x0, t.px), (bb.x1, t.px)))
            labels = self._labels(renderer, name, ticks)
            if labels:
                gc = renderer.new_gc()
                gc.set_foreground(_rc(f"{name}tick.color"))
                prop = _tick_font()
                for s, x, y, _, _ in labels:
                    renderer.draw_text(gc, x, h - y, s, prop, 0.0)
                gc.restore()
        if grid:
            _segments(renderer, grid, mpl.rcParams["grid.color"], mpl.rcParams["grid.linewidth"], 0.3, bb)
        for major, segs in marks.items():
            if segs:
                w = _rc(f"xtick.{'major' if major else 'minor'}.width")
                _segments(renderer, segs, mpl.rcParams["xtick.color"], w, None, None)
        self.stale = False


class _EmptyTicks:
    """A tick list that starts empty: matplotlib's (``_LazyTickList``) makes a first tick on first use."""

    def __init__(self, name: str) -> None:
        self.name = name

    def __get__(self, instance: Any, owner: Any) -> Any:
        if instance is None:
            return self
        setattr(instance, self.name, [])        # the instance's own list from now on (reset_ticks deletes it)
        return getattr(instance, self.name)


class _LazyTicks:
    """An axis that makes a tick only when one is drawn.

    matplotlib makes a major and a minor tick (five artists each) for every axis of a new axes, to
    carry their style and clip path to the ticks made later; the axes of :class:`Ticks` never draw
    one. A tick made here gets the axis' clip path itself.
    """
    majorTicks = _EmptyTicks("majorTicks")
    minorTicks = _EmptyTicks("minorTicks")

    def _get_tick(self, major: bool) -> Any:
        tick = super()._get_tick(major)     # type: ignore[misc]
        clip = self.get_clip_path()         # type: ignore[attr-defined]
        if clip is not None:
            tick.set_clip_path(clip)
        return tick


class _XAxis(_LazyTicks, XAxis):
    pass


class _YAxis(_LazyTicks, YAxis):
    pass


class _Axes(Axes):
    """Axes whose axes make no tick until one is drawn (:class:`_LazyTicks`); the figures' axes,
    whose ticks :class:`Ticks` draws."""

    def _init_axis(self) -> None:               # as Axes._init_axis, with the lazy axes
        self.xaxis = _XAxis(self, clear=False)
        self.spines.bottom.register_axis(self.xaxis)
        self.spines.top.register_axis(self.xaxis)
        self.yaxis = _YAxis(self, clear=False)
        self.spines.left.register_axis(self.yaxis)
        self.spines.right.register_axis(self.yaxis)

    def clear(self) -> None:
        super().clear()
        for spine in self.spines.values():      # placed now: matplotlib places them when it makes the first tick
            spine.set_position(("outward", 0.0))


AXES = {"axes_class": _Axes}
"""``subplot_kw`` of the figures' axes."""


def _segments(r: Any, segs: Sequence, color: Any, lw: float, alpha: float | None, clip: Any) -> None:
    """Straight segments [px] drawn as one path, snapped to the pixels as matplotlib's ticks."""
    v = np.asarray(segs, float).reshape(-1, 2)
    codes = np.tile(np.array([MplPath.MOVETO, MplPath.LINETO], dtype=MplPath.code_type), len(segs))
    gc = r.new_gc()
    gc.set_foreground(color)
    gc.set_linewidth(lw)
    gc.set_snap(True)
    gc.set_capstyle("butt")
    if alpha is not None:
        gc.set_alpha(alpha)
    if clip is not None:
        gc.set_clip_rectangle(clip)
    r.draw_path(gc, MplPath(v, codes), IdentityTransform())
    gc.restore()


def _rc_tick(name: str, major: bool, what: str) -> float:
    return float(_rc(f"{name}tick.{'major' if major else 'minor'}.{what}"))


def _rc(key: str) -> Any:
    """An rcParam named at run time."""
    return cast(Any, mpl.rcParams)[key]


def _tick_font() -> FontProperties:
    return FontProperties(size=mpl.rcParams["xtick.labelsize"])


def _metrics(r: Any, s: str, prop: FontProperties) -> tuple[float, float, float]:
    """Width, height and descent [px] of a plain text (a :class:`_Renderer` measures each text once)."""
    return r.get_text_width_height_descent(s, prop, False)


_HEIGHTS: dict[tuple, tuple[float, float, float] | None] = {}


def _font_height(prop: FontProperties, dpi: float) -> tuple[float, float, float] | None:
    """The font's ascent, descent and line gap [px], from which a matplotlib Text lays out its lines.

    As ``Text._get_layout`` reads them from the font's tables (None when it has neither), once per font.
    """
    key = (hash(prop), dpi)
    if key not in _HEIGHTS:
        font: Any = get_font(fontManager._find_fonts_by_props(prop))
        scale = prop.get_size_in_points() * dpi / 72 / font.get_sfnt_table("head")["unitsPerEm"]
        _HEIGHTS[key] = None
        for table, gap, a, d in (("OS/2", "sTypoLineGap", "sTypoAscender", "sTypoDescender"),
                                 ("hhea", "lineGap", "ascent", "descent")):
            t = font.get_sfnt_table(table)
            if t is not None:
                _HEIGHTS[key] = (t[a] * scale, -t[d] * scale, t[gap] * scale)
                break
    return _HEIGHTS[key]


def _ascent_descent(r: Any, prop: FontProperties) -> tuple[float, float]:
    """The least ascent and descent [px] of a line of text in ``prop``, as a matplotlib Text lays it out."""
    h = _font_height(prop, r.dpi)
    if h is not None:
        return h[0], h[1]
    _, height, descent = _metrics(r, "lp", prop)     # matplotlib's fallback
    return height - descent, descent


def _label_reach(axis: Any, r: Any, ticks: float) -> float:
    """Where the axis label ends, from the spine [px], with the labels' ``ticks`` px in front of it.

    Sets the label's pad so that matplotlib, which now sees no tick labels, puts it there.
    """
    if not (axis.label.get_visible() and axis.label.get_text()):
        return ticks
    dpi = axis.axes.figure.dpi
    pad = mpl.rcParams["axes.labelpad"]
    axis.labelpad = pad + ticks * 72 / dpi
    bb = axis.label.get_window_extent(r)
    return ticks + pad * dpi / 72 + (bb.height if axis.axis_name == "x" else bb.width)


def _arrange(fig: Figure, axes: np.ndarray, legends: Sequence[Any], titled: bool) -> None:
    """Place a grid of axes so that its labels, titles and legends (right of the last column) fit.

    Done once, from the measured extents, instead of a layout engine that draws the figure an
    extra time: first the rows (the suptitle, column titles and the bottom row's x axis have
    heights independent of the layout), then the columns (each y axis' labels depend on its
    height only) and the legends' width. The ticks are taken over by :class:`Ticks`, x labels on
    the bottom row only (the columns share their time axis).
    """
    nrows, ncols = axes.shape
    ticks = Ticks.take(axes)
    r = fig.canvas.get_renderer()       # type: ignore[attr-defined]
    w, h = fig.bbox.width, fig.bbox.height
    pad = _PAD * fig.dpi / 72
    sup = fig._suptitle.get_window_extent(r).height if fig._suptitle is not None else 0.0   # type: ignore[attr-defined]
    title = max((ax.title.get_window_extent(r).height for ax in axes[0]), default=0.0) + 1.5 * pad if titled else 0.0
    # 0.02 h: where the suptitle's top sits (its default y = 0.98)
    top = h - 0.02 * h - sup - pad - title
    below = max(_label_reach(ax.xaxis, r, ticks[ax].reach(r, "x")) for ax in axes[-1])
    bottom = below + pad
    gap_h = 1.2 * pad + 12 * fig.dpi / 72           # room for a y offset text ("1e-3") above each lower panel
    ah = max(0.05 * h, (top - bottom - (nrows - 1) * gap_h) / nrows)
    fig.subplots_adjust(top=top / h, bottom=bottom / h, hspace=gap_h / ah)
    need = [max(_label_reach(ax.yaxis, r, ticks[ax].reach(r, "y")) for ax in axes[:, j]) for j in range(ncols)]
    left = need[0] + pad
    gap_w = max(need[1:], default=0.0) + 2 * pad
    leg = max((lg.get_window_extent(r).width for lg in legends), default=0.0)
    # the legends sit at 1.02 of the last column's width: right + 0.02 aw + leg + pad = w
    right = (w - leg - pad + 0.02 * (left + (ncols - 1) * gap_w) / ncols) / (1 + 0.02 / ncols)
    aw = (right - left - (ncols - 1) * gap_w) / ncols
    if aw < 0.1 * w:                                # legends too wide to fit: the axes keep a tenth of the width
        aw = 0.1 * w
        right = left + ncols * aw + (ncols - 1) * gap_w
    fig.subplots_adjust(left=left / w, right=right / w, wspace=gap_w / aw)


def vlines(ax: Any, xs: Sequence[float], label: str, **style: Any) -> Line2D | None:
    """Vertical lines across ``ax`` at each of ``xs``, as one line (NaN between them): one legend entry.

    What ``Axes.axvline`` draws, with one artist for all the marks instead of one each.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    xs : sequence of float
        Data x of the lines.
    label : str
        The legend entry.
    **style
        Keyword arguments of ``Line2D``.

    Returns
    -------
    matplotlib.lines.Line2D or None
        None when ``xs`` is empty (nothing drawn).
    """
    if not len(xs):
        return None
    x = np.repeat(np.asarray(xs, float), 3)
    x[2::3] = np.nan
    y = np.tile([0.0, 1.0, np.nan], len(xs))
    line = Line2D(x[:-1], y[:-1], transform=ax.get_xaxis_transform(), label=label, **style)
    ax.add_line(line)           # the x data limits, as axvline's (the y axis' are the data's)
    return line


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
    stops = [len(t)] + ([int(np.searchsorted(t, zoom, side="right"))] if zoom else [])   # rows t <= zoom
    fig = figure()
    axes = fig.subplots(len(rows), len(stops), sharex="col", squeeze=False, subplot_kw=AXES)
    legends = []
    for i, (panel, lines) in enumerate(rows):
        for j, stop in enumerate(stops):
            ax = axes[i, j]
            if panel.band:
                ax.axhspan(panel.band[0], panel.band[1], color="tab:green", alpha=0.12,
                           lw=0, label=panel.band[2])
            t0, t1 = t[0], t[stop - 1]
            for ln in lines:
                keep, (y,) = series(df, ln.fn, stop)
                ax.plot(t[keep], y, label=ln.label, **{"lw": 1.2, **ln.style})
                for ta in panel.at:
                    if t0 <= ta <= t1:
                        k = int(np.argmin(np.abs(t - ta)))
                        yk = float(np.asarray(ln.fn(df.iloc[k:k + 1]))[0])
                        ax.plot(t[k], yk, "o", ms=4, color="k")
                        ax.annotate(f"{yk:.2f} at {t[k]:g} s", (t[k], yk), xytext=(6, 4),
                                    textcoords="offset points", fontsize=8)
            vlines(ax, [m for m in marks if t0 <= m <= t1], "seam segment joint", color="0.6", ls=":", lw=0.8)
            vlines(ax, [e[0] for e in events if t0 <= e[0] <= t1], "event", color="tab:red", ls="--", lw=0.9)
            if panel.log:
                ax.set_yscale("log")
            ax.grid(True, alpha=0.3, which="both" if panel.log else "major")
            ax.set_ylabel(panel.ylabel if j == 0 else "")
        # one legend per panel, right of its last column: never over the data, never read as another panel's
        handles, labels = axes[i, 0].get_legend_handles_labels()
        if handles:
            legends.append(axes[i, -1].legend(handles, labels, fontsize=8, loc="upper left",
                                              bbox_to_anchor=(1.02, 1.0), borderaxespad=0))
    if zoom:
        axes[0, 0].set_title("whole run", fontsize=9)
        axes[0, 1].set_title(f"first {zoom:g} s", fontsize=9)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    _suptitle(fig, caption, title)
    _arrange(fig, axes, legends, titled=bool(zoom))
    return _save(fig, path)


def _junction_times(df, seam):
    """Times [s] at which the reference point R passes the seam's internal joints."""
    if seam is None or "time" not in df or S + "s_R" not in df:
        return ()
    s, t = df[S + "s_R"].to_numpy(), df["time"].to_numpy()
    idx = [int(np.searchsorted(s, sj)) for sj in seam.junctions[1:-1]]
    return tuple(t[k] for k in idx if 0 < k < len(t))


def _columns(*names: str) -> Callable[[pd.DataFrame], tuple[np.ndarray, ...]]:
    """A :func:`series` coordinate function: the named columns."""
    return lambda f: tuple(f[n].to_numpy() for n in names)


def _nearest(t: np.ndarray, times: np.ndarray) -> np.ndarray:
    """Index of the row nearest to each of ``times`` in the increasing ``t`` (the earlier one on a tie)."""
    k = np.clip(np.searchsorted(t, times), 1, max(1, len(t) - 1))
    return np.where(np.abs(t[k - 1] - times) <= np.abs(t[np.minimum(k, len(t) - 1)] - times), k - 1, k)


def _broken(pieces: Sequence[np.ndarray]) -> np.ndarray:
    """Polylines (each (m, 2)) as one, NaN between them: one line to draw instead of one per piece."""
    gap = np.full((1, 2), np.nan)
    return np.concatenate([q for piece in pieces for q in (piece, gap)][:-1])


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
    fig = figure()
    ax = fig.subplots(subplot_kw=AXES)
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
    elif have(S + "x_R", S + "y_R"):
        ax.plot(*series(df, _columns(S + "x_R", S + "y_R"))[1], color="0.5", lw=4, alpha=0.45,
                label="seam (reference R)")
        drawn = True
    if have(P + "x_E", P + "y_E"):
        ax.plot(*series(df, _columns(P + "x_E", P + "y_E"))[1], color="tab:red", lw=1.2, label="torch E")
        drawn = True
    if not drawn:
        return None
    if have(P + "x_P", P + "y_P"):
        ax.plot(*series(df, _columns(P + "x_P", P + "y_P"))[1], color="tab:blue", lw=1.2, label="platform centre P")
        if have(P + "phi_P"):
            ax.plot(*series(df, lambda f: tuple(wheel_contacts(f, b)[1].T))[1], color="tab:green", ls="--", lw=1,
                    label="left wheel")
            ax.plot(*series(df, lambda f: tuple(wheel_contacts(f, b)[0].T))[1], color="tab:purple", ls=":", lw=1.3,
                    label="right wheel")
            across = _across(df, context)
            if across is not None and len(across):     # where a wheel is across the seam, on the platform's side (§6.4)
                ax.plot(*across.T, "x", color="tab:red", ms=4, mew=1.2, label="wheel across the seam")
    arm_cols = ("time", P + "x_P", P + "y_P", P + "phi_P", P + "theta_1", P + "theta_2", P + "theta_3")
    if arm_every and arm_every > 0 and have(*arm_cols) and not df.empty:
        t = df["time"].to_numpy()
        rows = sorted(set(_nearest(t, np.arange(t[0], t[-1] + 1e-9, arm_every)).tolist()))
        labelled: list[np.ndarray] = []
        arms, axles, heads = [], [], []
        snap = {c: df[c].to_numpy()[rows].tolist() for c in arm_cols[1:]}     # the snapshots' rows, read at once
        for j, k in enumerate(rows):
            th1, th2, th3 = (snap[P + f"theta_{i}"][j] for i in (1, 2, 3))
            local = np.array([(0.0, 0.0), (l[0] * math.cos(th1), l[0] * math.sin(th1)),
                              arm.wrist(th1, th2, l[0], l[1]),
                              arm.forward(th1, th2, th3, *l)[:2]])
            c, s = math.cos(snap[P + "phi_P"][j]), math.sin(snap[P + "phi_P"][j])
            world = local @ np.array([[c, s], [-s, c]]) + (snap[P + "x_P"][j], snap[P + "y_P"][j])
            arms.append(world)
            axles.append(world[0] + b * np.outer((1, -1), (-s, c)))       # left wheel, right wheel
            heads.append(world[0] + np.outer((0, 0.6), (c, s)) * b)
            if all(math.dist(world[0], q) > 1.5 * b for q in labelled):   # labels apart, also when parked
                labelled.append(world[0])
                ax.annotate(f"{t[k]:g} s", world[0], xytext=(-4, -9), textcoords="offset points",
                            fontsize=6.5, color="0.3", ha="right")
        # one line per layer, however many snapshots: the cost of a long run's figure stays that of a short one's
        ax.plot(*_broken(arms).T, "-o", color="k", lw=0.9, ms=2.5, alpha=0.75,
                label=f"arm P–J2–J3–E every {arm_every:g} s")
        ax.plot(*_broken(axles).T, color="tab:blue", lw=2.5, alpha=0.45, solid_capstyle="butt",
                label="platform axle and heading")
        ax.plot(*_broken(heads).T, color="tab:blue", lw=1.5, alpha=0.6)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, alpha=0.3)
    legend = ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0)
    _suptitle(fig, caption, title)
    _arrange(fig, np.array([[ax]]), [legend], titled=False)
    return _save(fig, path)


ACROSS_MARKS = 150
"""At most about this many marks of a wheel across the seam in the path figure."""
ACROSS_ROWS = CHUNK_ROWS
"""The path figure looks for the wheels across the seam on at most this many rows (:func:`_across`)."""


def _across(df: pd.DataFrame, context: ReportContext) -> np.ndarray | None:
    """Wheel contact points across the seam (:func:`results.wheel_clearances`; the right wheel's,
    then the left's), every k-th of them so that about :data:`ACROSS_MARKS` are left.

    Measured chunk by chunk of rows, on at most :data:`ACROSS_ROWS` rows evenly spread over the
    run (all of a default run's), so the cost does not grow with the run's length: a crossing of
    a long run shorter than its stride may go unmarked here (the summary lists every crossing).
    What is held for the whole run is one flag per measured row and wheel.
    """
    if context.seam is None or context.b is None:      # what wheel_clearances needs besides the pose
        return None
    stride = -(-len(df) // ACROSS_ROWS)
    rows = np.arange(0, len(df), stride)
    flags: dict[str, list[np.ndarray]] = {"right": [], "left": []}
    for a in range(0, len(rows), CHUNK_ROWS):
        part = rows[a:a + CHUNK_ROWS]
        wheels = wheel_clearances(df.iloc[part[0]:part[-1] + 1:stride], context)
        assert wheels is not None
        for wheel, (c, _) in wheels.items():
            flags[wheel].append(c < 0.0)
    hits = {w: rows[np.concatenate(f)] for w, f in flags.items()}
    total = sum(len(h) for h in hits.values())
    if not total:
        return np.empty((0, 2))
    picked = np.arange(0, total, max(1, total // ACROSS_MARKS))
    right = hits["right"][picked[picked < len(hits["right"])]]
    left = hits["left"][picked[picked >= len(hits["right"])] - len(hits["right"])]
    b = context.b or 0.0
    return np.concatenate([wheel_contacts(df.iloc[right], b)[0], wheel_contacts(df.iloc[left], b)[1]])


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
    with one_pass():
        return _make_figures(df, pathlib.Path(out_dir), context, title, arm_every, events)


def _make_figures(df: pd.DataFrame, out: pathlib.Path, context: ReportContext | None, title: str,
                  arm_every: float | None, events: Sequence[tuple[float, str]]) -> list[pathlib.Path]:
    out.mkdir(parents=True, exist_ok=True)
    if context is None:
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
