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


def test_the_envelope_keeps_every_stretchs_extremes_and_a_one_sample_peak():
    import numpy as np
    from weldcosim.plots import envelope
    assert envelope(4000, np.zeros(4000), bins=1000) == slice(None)         # short: drawn whole
    rng = np.random.default_rng(1)
    n, bins = 100_003, 1000
    y = np.cumsum(rng.normal(size=n))
    y[54_321] += 500.0                                                       # one sample's peak
    x = np.cos(np.arange(n) / 1e4)
    keep = envelope(n, y, x, bins=bins)
    assert np.all(np.diff(keep) > 0) and keep[0] == 0 and keep[-1] == n - 1
    assert 54_321 in keep and len(keep) <= 6 * bins + n // bins
    k = -(-n // bins)
    for lo in range(0, n, k):                    # every stretch: the same min and max of each coordinate
        mine = keep[(keep >= lo) & (keep < lo + k)]
        for v in (y, x):
            assert v[mine].min() == v[lo:lo + k].min() and v[mine].max() == v[lo:lo + k].max()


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
    assert len(zoom) == 5001                                              # 5 s of 1 ms: drawn whole
    monkeypatch.setattr(plots, "envelope", lambda n, *v, **kw: slice(None))
    plots.stacked(frame, tmp_path / "full.png", "c", "t", panels, zoom=5.0)
    a, b = mpimg.imread(tmp_path / "env.png"), mpimg.imread(tmp_path / "full.png")
    assert a.shape == b.shape
    differ = np.abs(a - b).max(axis=-1) > 0.3                             # beyond anti-aliasing
    assert differ.mean() < 1e-3, differ.sum()
