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
