"""Checkpoint and resume: the resumed results equal an uninterrupted run's bit for bit."""
import json

import pandas as pd
import pytest

from weldcosim import scenario as sc
from weldcosim.checkpoint import load_checkpoint
from weldcosim.resume import resume
from weldcosim.cli import main
from weldcosim.runner import run_scenario


@pytest.fixture(autouse=True)
def _own_key(tmp_path, monkeypatch):
    # the checkpoints' HMAC key goes into a cache directory of the test's own
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))


def _scenario():
    s = sc.load(sc.SCENARIO_DIR / "straight.toml")
    return s.with_overrides({"run.stop": 4.0, "run.step": 0.01})


def test_resumed_results_equal_an_uninterrupted_run_bit_for_bit(tmp_path, fmu_dir):
    s = _scenario()
    whole = run_scenario(s, fmu_dir=fmu_dir, figures=False, log=lambda *a: None)
    cp = tmp_path / "cp.wcp"
    first = run_scenario(s, fmu_dir=fmu_dir, figures=False, log=lambda *a: None, checkpoint_every=1.5,
                         checkpoint=cp)
    data = load_checkpoint(cp)
    assert data["step"] == 300 and data["time"] == pytest.approx(3.0)       # the last one, at 3 s
    out = tmp_path / "resumed"
    again = resume(cp, out, fmu_dir, figures=False)
    assert again.completed and again.run.steps == whole.run.steps == first.run.steps
    pd.testing.assert_frame_equal(again.data, whole.data, check_exact=True)
    # the file holds the whole run too, the rows before the checkpoint included
    back = pd.read_csv(out / "results.csv")
    assert len(back) == len(whole.data) and back["time"].iloc[0] == 0.0
    assert json.loads((out / "summary.json").read_text())["completed"] is True


def test_resume_on_the_command_line_and_a_bad_checkpoint(tmp_path, fmu_dir, capsys):
    out = tmp_path / "run"
    rc = main(["run", str(sc.SCENARIO_DIR / "straight.toml"), "--stop", "2", "--out", str(out),
               "--checkpoint-every", "1", "--fmu-dir", str(fmu_dir)])
    assert rc in (0, 3) and (out / "checkpoint.wcp").is_file()
    whole = pd.read_csv(out / "results.csv")
    assert main(["resume", str(out / "checkpoint.wcp"), "--out", str(tmp_path / "r"),
                 "--fmu-dir", str(fmu_dir)]) in (0, 3)
    pd.testing.assert_frame_equal(pd.read_csv(tmp_path / "r" / "results.csv"), whole, check_exact=True)
    bad = tmp_path / "bad.wcp"
    bad.write_bytes(b"not a checkpoint")
    capsys.readouterr()
    assert main(["resume", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "bad.wcp: not a weldcosim checkpoint" in err and "Traceback" not in err
