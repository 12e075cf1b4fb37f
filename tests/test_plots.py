"""weldcosim.plots: the figures of a short run are written, valid, and degrade
gracefully when columns are missing."""
import matplotlib.image as mpimg
import matplotlib.pyplot as plt
import pandas as pd
import pytest

from weldcosim.contract import DEFAULT_CONNECTIONS, ROLES
from weldcosim.laws.seam import PAPER_SEAM, Seam
from weldcosim.master import Master, System
from weldcosim.results import ReportContext
from weldcosim.plots import make_figures

ALL = ["path.png", "errors.png", "velocities.png", "platform_twist.png",
       "wheel_speeds.png", "joint_rates.png", "joint_angles.png"]
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def df(fmus):
    s = System()
    for role in ROLES:
        s.add(role, fmus[role], {"mode": "singularity_avoidance"} if role == "platform_controller" else {})
    for a, av, b, bv, d in DEFAULT_CONNECTIONS:
        s.connect(f"{a}.{av}", f"{b}.{bv}", delayed=d)
    return Master(s, 0.01).run(12.0).raise_for_status().data


def assert_valid_png(path):
    assert path.stat().st_size > 5000
    assert path.read_bytes()[:8] == PNG_SIGNATURE
    height, width = mpimg.imread(path).shape[:2]
    assert 500 <= width <= 1500 and 400 <= height <= 1200


def test_all_seven_figures_are_written_as_valid_pngs(df, tmp_path):
    out = tmp_path / "nested" / "figs"
    paths = make_figures(df, out, ReportContext(seam=Seam(PAPER_SEAM), b=0.105), title="test run", arm_every=4.0)
    assert [p.name for p in paths] == ALL
    assert sorted(p.name for p in out.iterdir()) == sorted(ALL)
    for p in paths:
        assert_valid_png(p)
    assert plt.get_fignums() == []          # every figure closed


def test_missing_columns_skip_only_the_figures_that_need_them(df, tmp_path):
    dropped = [c for c in df.columns
               if c in ("plant.phi_P", "platform_controller.omega_rW", "platform_controller.omega_lW")
               or c.startswith("manipulator_controller.dtheta_")]
    paths = make_figures(df.drop(columns=dropped), tmp_path)     # no seam: drawn from sensor.x_R/y_R
    expected = [n for n in ALL if n not in ("wheel_speeds.png", "joint_rates.png")]
    assert [p.name for p in paths] == expected
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(expected)
    for p in paths:
        assert_valid_png(p)
    assert plt.get_fignums() == []


def test_nothing_drawable_writes_nothing(tmp_path):
    assert make_figures(pd.DataFrame({"time": [0.0, 1.0]}), tmp_path) == []
    assert list(tmp_path.iterdir()) == []


def test_the_envelope_keeps_every_stretchs_extremes_the_first_and_last_samples_and_a_one_sample_peak():
    import numpy as np
    from weldcosim.plots import envelope
    assert envelope(2000, np.zeros(2000), bins=1000) == slice(None)         # short: drawn whole
    rng = np.random.default_rng(1)
    n, bins = 100_003, 1000
    y = np.cumsum(rng.normal(size=n))
    y[54_321] += 500.0                                                       # one sample's peak
    x = np.cos(np.arange(n) / 1e4)
    keep = envelope(n, y, x, bins=bins)
    assert np.all(np.diff(keep) > 0) and keep[0] == 0 and keep[-1] == n - 1
    assert 54_321 in keep and len(keep) <= 4 * bins + 2
    k = -(-n // bins)
    assert n % k                                 # the last stretch is a short one: it is covered too
    for lo in range(0, n, k):                    # every stretch: the same min and max of each coordinate
        mine = keep[(keep >= lo) & (keep < lo + k)]
        for v in (y, x):
            assert v[mine].min() == v[lo:lo + k].min() and v[mine].max() == v[lo:lo + k].max()
    ramp = np.arange(n, dtype=float)             # monotonic: the first and the last sample are kept
    assert {0, n - 1} <= set(envelope(n, ramp, bins=bins).tolist())


@pytest.mark.parametrize("chunk", [37, 1000, 16384, 10**6])
def test_the_envelope_taken_chunk_by_chunk_keeps_the_points_of_the_whole(chunk):
    import numpy as np
    from weldcosim.plots import envelope, series
    rng = np.random.default_rng(2)
    n = 54_321
    frame = pd.DataFrame({"a": np.cumsum(rng.normal(size=n)), "b": rng.normal(size=n)})
    keep, (a, b) = series(frame, lambda f: (f["a"].to_numpy(), 2.0 * f["b"].to_numpy()), chunk=chunk, bins=500)
    whole = envelope(n, frame["a"].to_numpy(), frame["b"].to_numpy(), bins=500)
    assert np.array_equal(keep, whole)
    assert np.array_equal(a, frame["a"].to_numpy()[keep]) and np.array_equal(b, 2.0 * frame["b"].to_numpy()[keep])
    short, (c,) = series(frame.iloc[:900], lambda f: f["a"].to_numpy(), chunk=chunk, bins=500)
    assert np.array_equal(short, np.arange(900)) and np.array_equal(c, frame["a"].to_numpy()[:900])


def _long(df, seconds):
    """The 12 s run's rows repeated to ``seconds`` recorded every 10 ms (a long run's size and shape)."""
    import numpy as np
    n = int(round(seconds / 0.01)) + 1
    out = df.iloc[np.arange(n) % len(df)].reset_index(drop=True)
    out["time"] = np.arange(n) * 0.01
    return out


def _drawn(monkeypatch):
    from weldcosim import plots
    drawn = {}
    real = plots._save

    def keep(fig, path):
        drawn[path.name] = fig
        return real(fig, path)
    monkeypatch.setattr(plots, "_save", keep)
    return drawn


def test_a_1400_s_runs_figures_draw_as_many_lines_and_points_as_a_140_s_runs(df, tmp_path, monkeypatch):
    from weldcosim import plots
    ctx = ReportContext(seam=Seam(PAPER_SEAM), b=0.105)
    counts = {}
    for seconds in (140, 1400):
        drawn = _drawn(monkeypatch)
        make_figures(_long(df, seconds), tmp_path / str(seconds), ctx, title="long", arm_every=10.0)
        assert sorted(drawn) == sorted(ALL)
        lines = {name: [len(ln.get_xdata()) for ax in fig.axes for ln in ax.get_lines()]
                 for name, fig in drawn.items()}
        for name, sizes in lines.items():       # a time series: 2 points a stretch; a path: 4 (x and y)
            limit = 2 * plots.ENVELOPE_BINS + 2 if name != "path.png" else 5 * (seconds // 10 + 1) + 800
            assert max(sizes) <= max(limit, 4 * plots.ENVELOPE_BINS + 2), (name, max(sizes))
        counts[seconds] = {name: len(sizes) for name, sizes in lines.items()}
    assert counts[1400] == counts[140]          # one line per layer: the arm every 10 s is one line too


def test_the_decimated_distance_keeps_the_full_series_max_and_the_papers_values(df, tmp_path, monkeypatch):
    import numpy as np
    from weldcosim.results import tracking_distance
    long = _long(df, 1400)
    long.loc[93_457, "plant.x_E"] += 0.01                   # a one-row spike of 10 mm
    drawn = _drawn(monkeypatch)
    make_figures(long, tmp_path, ReportContext(seam=Seam(PAPER_SEAM), b=0.105), arm_every=None)
    ax = drawn["joint_angles.png"].axes[1]
    line = next(ln for ln in ax.get_lines() if ln.get_label() == "|R − E|")
    full = tracking_distance(long) * 1e3
    assert len(line.get_ydata()) <= 2002 < len(full)
    assert line.get_ydata().max() == full.max() and line.get_ydata().min() == full.min()
    notes = [t.get_text() for t in ax.texts]
    assert notes == [f"{full[200]:.2f} at 2 s", f"{full[400]:.2f} at 4 s"] == ["1.26 at 2 s", "0.40 at 4 s"]


def test_every_label_legend_and_title_lies_inside_its_figure(df, tmp_path, monkeypatch):
    from matplotlib.text import Text
    from weldcosim import plots
    drawn = _drawn(monkeypatch)
    make_figures(df, tmp_path, ReportContext(seam=Seam(PAPER_SEAM), b=0.105), title="a run title",
                 events=[(3.0, "set x")])
    for name, fig in drawn.items():
        r = fig.canvas.get_renderer()
        box = fig.bbox
        texts = [t for t in fig.findobj(Text) if t.get_visible() and t.get_text() and t.axes is not None
                 or t is fig._suptitle]
        parts = [t.get_window_extent(r) for t in texts] + [ax.get_legend().get_window_extent(r)
                                                         for ax in fig.axes if ax.get_legend()]
        ticks = [a for ax in fig.axes for a in ax.artists if isinstance(a, plots.Ticks)]
        assert len(ticks) == len(fig.axes)
        parts += [bb for t in ticks for bb in t.label_boxes(r)]                # the tick labels
        for bb in parts:
            assert box.x0 - 0.5 <= bb.x0 and bb.x1 <= box.x1 + 0.5 and box.y0 - 0.5 <= bb.y0 and bb.y1 <= box.y1 + 0.5, name
        boxes = [ax.get_window_extent(r) for ax in fig.axes]
        for i, a in enumerate(boxes):           # the axes apart, and each legend beside them, not on them
            for b in boxes[i + 1:] + [ax.get_legend().get_window_extent(r) for ax in fig.axes if ax.get_legend()]:
                assert not a.overlaps(b), name


def test_a_long_run_is_drawn_through_its_envelope_and_looks_the_same(tmp_path, monkeypatch):
    import numpy as np
    from weldcosim import plots
    n = 280_001                                                # 280 s recorded every 1 ms
    t = np.arange(n) * 1e-3
    e = 1e-3 * np.exp(-t) * np.cos(7 * t) + 2e-6 * np.sin(40 * t)
    e[200_000] = 4e-4                                          # a one-step spike must stay visible
    frame = pd.DataFrame({"time": t, "sensor.e_1": e})
    panels = [plots.Panel("e1 [mm]", (plots.col("sensor.e_1", "e1", plots.MM),))]
    drawn = {}
    real = plots._save

    def keep_lines(fig, path):
        drawn[path.name] = [ln.get_ydata() for ax in fig.axes for ln in ax.get_lines()]
        return real(fig, path)
    monkeypatch.setattr(plots, "_save", keep_lines)
    plots.stacked(frame, tmp_path / "env.png", "c", "t", panels, zoom=5.0)
    (whole, zoom) = drawn["env.png"]
    assert len(whole) < n // 20 and np.isclose(whole, 0.4, rtol=1e-12).sum() == 1    # decimated, the spike kept
    assert len(zoom) <= 2 * plots.ENVELOPE_BINS + 2                        # 5 s of 1 ms: decimated too
    monkeypatch.setattr(plots, "envelope", lambda n, *v, **kw: slice(None))
    plots.stacked(frame, tmp_path / "full.png", "c", "t", panels, zoom=5.0)
    a, b = mpimg.imread(tmp_path / "env.png"), mpimg.imread(tmp_path / "full.png")
    assert a.shape == b.shape
    differ = np.abs(a - b).max(axis=-1) > 0.3                             # beyond anti-aliasing
    assert differ.mean() < 1e-3, differ.sum()


def test_the_figures_are_drawn_without_pyplot(tmp_path):
    import subprocess
    import sys
    code = ("import sys, numpy as np, pandas as pd\n"
            "from weldcosim.plots import make_figures\n"
            "t = np.linspace(0, 10, 101)\n"
            "df = pd.DataFrame({'time': t, 'sensor.e_1': np.sin(t), 'plant.x_E': t, 'plant.y_E': t})\n"
            f"paths = make_figures(df, {str(tmp_path)!r})\n"
            "assert [p.name for p in paths] == ['path.png', 'errors.png'], paths\n"
            "assert 'matplotlib.pyplot' not in sys.modules\n")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr


def test_figures_drawn_in_one_pass_are_the_pngs_drawn_alone_and_the_pass_leaves_nothing_behind():
    import gc
    import matplotlib as mpl
    import numpy as np
    from weldcosim import plots

    def draw(k):
        fig = plots.figure()
        ax = fig.subplots()
        ax.plot(np.sin(np.linspace(0, k, 200)), label=f"sin {k}")
        ax.set_xlabel("time [s]")
        ax.legend()
        return plots.png_bytes(fig)
    with mpl.rc_context({"text.hinting": plots.TEXT_HINTING}):    # what the pass draws with
        alone = [draw(k) for k in (3, 7, 3)]
    hinting, before = mpl.rcParams["text.hinting"], gc.get_freeze_count()
    with plots.one_pass():
        assert plots._Canvas.shared == {} and (gc.get_freeze_count() > before or before > 0)
        assert mpl.rcParams["text.hinting"] == plots.TEXT_HINTING
        with plots.one_pass():                  # nested: the outer pass's renderer
            inner = [draw(k) for k in (3, 7)]
        assert len(plots._Canvas.shared) == 1
        outer = draw(3)
    assert [*inner, outer] == alone and alone[0] != alone[1]
    assert plots._Canvas.shared is None and gc.get_freeze_count() == before
    assert mpl.rcParams["text.hinting"] == hinting
    with pytest.raises(RuntimeError):           # an error inside still ends the pass
        with plots.one_pass():
            raise RuntimeError
    assert plots._Canvas.shared is None and gc.get_freeze_count() == before


def test_log_labels_are_powers_of_ten_in_superscript_without_mathtext():
    from weldcosim.plots import log_label
    assert [log_label(v) for v in (1e-4, 1e-1, 1.0, 10.0, 1e12)] == ["10⁻⁴", "10⁻¹", "10⁰", "10¹", "10¹²"]
    assert log_label(0.2) == "0.2" and log_label(3e-5) == "3e−05" and "$" not in log_label(1e-3)


def _twin_axes(kind):
    """Two identical figures with one axes each: matplotlib's own ticks, and the same handed to Ticks."""
    import numpy as np
    from weldcosim import plots
    out = []
    for _ in range(2):
        fig = plots.figure()
        ax = fig.subplots()
        t = np.linspace(0.0, 140.0, 500)
        if kind == "log":
            ax.plot(t, 1e-4 + 7.0 * np.exp(-t))
            ax.set_yscale("log")
        elif kind == "offset":                  # tiny values: matplotlib writes a scale "1e−5" above the axis
            ax.plot(t, 1e-5 * np.sin(t / 9.0))
        else:
            ax.plot(t, 0.04 * np.sin(t / 20.0) - 0.1)
        ax.set_xlabel("time [s]")
        ax.set_ylabel("ω [rad/s]")
        fig.subplots_adjust(left=0.2, bottom=0.15)
        out.append((fig, ax))
    return out


@pytest.mark.parametrize("kind", ["linear", "log", "offset"])
def test_the_ticks_artist_draws_matplotlibs_ticks_labels_and_axis_labels_where_matplotlib_does(kind):
    import numpy as np
    from weldcosim import plots
    (fig, ax), (fig2, ax2) = _twin_axes(kind)
    fig.canvas.draw()                                       # matplotlib's ticks
    r = fig.canvas.get_renderer()
    ticks = plots.Ticks.take(np.array([[ax2]]))[ax2]
    r2 = fig2.canvas.get_renderer()
    for name in ("x", "y"):
        axis = getattr(ax, f"{name}axis")
        lo, hi = sorted(axis.get_view_interval())
        theirs = [(t.get_loc(), t.label1.get_text()) for t in axis.get_major_ticks()
                  if lo - 1e-9 * (hi - lo) <= t.get_loc() <= hi + 1e-9 * (hi - lo)]
        mine = [(t.value, t.label) for t in ticks.ticks(name) if t.major]
        if kind == "log" and name == "y":                   # the same powers of ten, written without mathtext
            theirs = [(v, plots.log_label(v)) for v, s in theirs if "10^" in s]
            assert len(theirs) >= 5
        assert [v for v, _ in mine] == pytest.approx([v for v, _ in theirs]) and [s for _, s in mine] == [s for _, s in theirs]
        assert ticks.offset(name) == axis.get_major_formatter().get_offset()
        plots._label_reach(getattr(ax2, f"{name}axis"), r2, ticks.reach(r2, name))
    if kind == "log":                                       # the minor ticks too (marks and grid, unlabelled)
        minor = [t.value for t in ticks.ticks("y") if not t.major]
        theirs = [v for v in ax.yaxis.get_minorticklocs() if sorted(ax.get_ylim())[0] <= v <= sorted(ax.get_ylim())[1]]
        assert minor == pytest.approx(theirs) and len(minor) > 20
    fig2.canvas.draw()
    boxes = ticks.label_boxes(r2)
    theirs = []
    for axis in (ax.xaxis, ax.yaxis):
        lo, hi = sorted(axis.get_view_interval())
        theirs += [t.label1.get_window_extent(r) for t in axis.get_major_ticks()
                   if lo - 1e-9 * (hi - lo) <= t.get_loc() <= hi + 1e-9 * (hi - lo) and t.label1.get_text()]
    offset = [a.offsetText.get_window_extent(r) for a in (ax.xaxis, ax.yaxis) if a.offsetText.get_text()]
    assert len(boxes) == len(theirs) + len(offset) and (kind != "offset" or offset)
    if kind != "log":                                       # the same places, to a pixel
        for a, b in zip(boxes, theirs + offset):
            assert np.allclose(a.extents, b.extents, atol=1.5), (a, b)
    for name in ("x", "y"):                                 # the axis labels where matplotlib puts them
        a = getattr(ax, f"{name}axis").label.get_window_extent(r)
        b = getattr(ax2, f"{name}axis").label.get_window_extent(r2)
        assert np.allclose(a.extents, b.extents, atol=1.5 if kind != "log" or name == "x" else 6.0), (name, a, b)


def test_a_text_drawn_from_the_renderers_one_layout_measures_and_looks_as_matplotlibs():
    import numpy as np
    from matplotlib.backends.backend_agg import RendererAgg
    from matplotlib.font_manager import FontProperties
    from weldcosim import plots
    text, prop = "|R − E| [mm] θ2 ω_rW", FontProperties(size=10)
    pictures = []
    for cls in (RendererAgg, plots._Renderer, plots._Renderer):
        r = cls(300, 220, 110)
        for angle, (x, y) in ((0.0, (12.0, 40.0)), (90.0, (200.0, 210.0))):
            for _ in range(2):                              # the second from the image kept
                gc = r.new_gc()
                gc.set_foreground("k")
                r.draw_text(gc, x, y, text, prop, angle)
                gc.restore()
        pictures.append(np.asarray(r.buffer_rgba())[..., 3].astype(float) / 255)
        assert r.get_text_width_height_descent(text, prop, False) == RendererAgg(10, 10, 110).get_text_width_height_descent(
            text, prop, False)                              # the same extents as matplotlib measures
    theirs, mine, again = pictures
    assert np.array_equal(mine, again)
    for cols in (slice(0, 150), slice(150, 300)):           # each text: the same ink in the same box, to a pixel
        a, b = theirs[:, cols], mine[:, cols]
        assert abs(a.sum() - b.sum()) < 0.03 * a.sum()
        for axis in (0, 1):
            ia, ib = np.nonzero(a.max(axis=axis) > 0.2)[0], np.nonzero(b.max(axis=axis) > 0.2)[0]
            assert abs(ia[0] - ib[0]) <= 1 and abs(ia[-1] - ib[-1]) <= 1


def test_png_encode_writes_the_pixels_and_the_density_pillow_reads_back():
    import io
    import numpy as np
    from PIL import Image
    from weldcosim import plots
    rng = np.random.default_rng(3)
    rgb = rng.integers(0, 256, size=(37, 53, 3), dtype=np.uint8)
    rgb[5:20, 10:40] = (255, 255, 255)                  # flat colour, as most of a figure
    data = plots.png_encode(rgb, 110)
    assert data[:8] == PNG_SIGNATURE
    im = Image.open(io.BytesIO(data))
    im.load()                                           # checks the chunks' CRCs and the deflate stream
    assert im.mode == "RGB" and im.size == (53, 37) and np.array_equal(np.asarray(im), rgb)
    assert im.info["dpi"] == pytest.approx((110, 110), abs=0.01)
    assert len(plots.png_encode(rgb, 110, level=9)) <= len(plots.png_encode(rgb, 110, level=1))


def test_the_renderers_font_heights_lay_texts_out_as_matplotlib_does():
    from matplotlib.backends.backend_agg import RendererAgg
    from weldcosim import plots
    for size, text, rotation in ((10, "time [s]", 0), (8, "seam segment joint", 0), (12, "|R − E| [mm]", 90),
                                 (9, "two\nlines", 0)):
        boxes = []
        for cls in (RendererAgg, plots._Renderer):
            fig = plots.figure()
            t = fig.text(0.3, 0.4, text, fontsize=size, rotation=rotation, va="top")
            boxes.append(t.get_window_extent(cls(880, 660, fig.dpi)).extents)
        assert list(boxes[0]) == list(boxes[1]), text


@pytest.mark.parametrize("take", [False, True])
def test_the_lazy_axes_draw_what_matplotlibs_axes_draw_and_make_no_tick_with_the_ticks_artist(take):
    import io
    import numpy as np
    from weldcosim import plots
    pngs, made = [], []
    for kw in ({}, plots.AXES):
        fig = plots.figure()
        axes = fig.subplots(2, 1, sharex="col", squeeze=False, subplot_kw=kw)
        for k, ax in enumerate(axes.flat):
            ax.plot(np.linspace(0, 140, 300), np.sin(np.linspace(0, 9, 300)) * 10 ** k, label="a")
            ax.grid(True, alpha=0.3)
            ax.set_ylabel("v [mm/s]")
        axes[1, 0].set_yscale("log")
        if take:
            plots._arrange(fig, axes, [], titled=False)
        pngs.append(plots.png_bytes(fig))
        made.append(sum(len(a.__dict__.get(n, ())) for ax in axes.flat for a in (ax.xaxis, ax.yaxis)
                        for n in ("majorTicks", "minorTicks")))
    if take:                                    # the figures' case: the same PNG, no tick made
        assert pngs[0] == pngs[1] and made[0] > 0 and made[1] == 0
    else:                                       # matplotlib's ticks, made when drawn: the grid a level apart where lines cross
        a, b = (mpimg.imread(io.BytesIO(p)) for p in pngs)
        differ = np.abs(a - b).max(axis=-1)
        assert made[1] > 0 and differ.max() <= 4 / 255 + 1e-6 and (differ > 0).mean() < 1e-3
