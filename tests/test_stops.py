"""A run stopped by SIGTERM, SIGINT or SIGKILL keeps a readable results.csv marked incomplete;
a second signal quits at once; a batch of runs exits cleanly every time."""
import concurrent.futures as cf
import json
import os
import signal
import subprocess
import sys
import time

import pandas as pd
import pytest

from weldcosim import scenario as sc

CASE1 = str(sc.SCENARIO_DIR / "paper_case1.toml")       # H = 1 ms, 140 s: long enough to stop


def _start(out, fmu_dir, *extra):
    env = {**os.environ, "PYTHONFAULTHANDLER": "1"}
    return subprocess.Popen([sys.executable, "-m", "weldcosim", "run", CASE1, "--out", str(out),
                             "--fmu-dir", str(fmu_dir), *extra], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=env)


def _wait_for_rows(out, proc, rows=1500, timeout=120):
    t0 = time.monotonic()
    csv = out / "results.csv"
    while time.monotonic() - t0 < timeout:
        assert proc.poll() is None, proc.communicate()
        if csv.exists() and csv.read_bytes().count(b"\n") > rows:
            return
        time.sleep(0.05)
    raise AssertionError("the run wrote no rows")


@pytest.mark.parametrize("sig", [signal.SIGTERM, pytest.param(signal.SIGINT, marks=pytest.mark.slow)])
def test_a_signal_stops_between_steps_and_keeps_the_results(tmp_path, fmu_dir, sig):
    out = tmp_path / "out"
    p = _start(out, fmu_dir)
    _wait_for_rows(out, p)
    # meanwhile summary.json says the run is not complete
    assert json.loads((out / "summary.json").read_text())["completed"] is False
    p.send_signal(sig)
    stdout, stderr = p.communicate(timeout=60)
    assert p.returncode == 1, stderr
    name = signal.Signals(sig).name
    assert f"interrupted by {name} at t = " in stderr and "Traceback" not in stderr
    assert "fatal" not in stderr and "unknown error" not in stderr
    df = pd.read_csv(out / "results.csv")
    summary = json.loads((out / "summary.json").read_text())
    assert summary["completed"] is False and summary["stopped"]["status"] == "interrupted"
    # the file holds every row up to where the run stopped
    assert len(df) > 150 and df["time"].iloc[-1] == pytest.approx(summary["stopped"]["time_s"], abs=0.011)
    assert df.notna().all().all()


def test_sigkill_leaves_a_readable_partial_csv_marked_incomplete(tmp_path, fmu_dir):
    out = tmp_path / "out"
    p = _start(out, fmu_dir)
    _wait_for_rows(out, p)
    p.kill()
    p.communicate(timeout=30)
    df = pd.read_csv(out / "results.csv")
    # whole rows, but for the last one: a SIGKILL inside a chunk's write can shorten it (Linux stops a
    # write to a file at a page boundary on a fatal signal), tearing the last line
    assert len(df) > 1500 and df.iloc[:-1].notna().all().all()
    assert list(df["time"]) == sorted(df["time"])
    summary = json.loads((out / "summary.json").read_text())
    assert summary["completed"] is False and summary["status"] == "running"


@pytest.mark.slow
def test_a_second_signal_during_the_figures_quits_at_once(tmp_path, fmu_dir):
    out = tmp_path / "out"
    p = _start(out, fmu_dir)
    _wait_for_rows(out, p)
    p.send_signal(signal.SIGINT)
    t0 = time.monotonic()
    while not (out / "path.png").exists():          # the first of the figures: they are being drawn
        time.sleep(0.02)
        assert time.monotonic() - t0 < 30
    p.send_signal(signal.SIGINT)
    stdout, stderr = p.communicate(timeout=30)
    assert p.returncode == 128 + signal.SIGINT and "quitting at once" in stderr and "Traceback" not in stderr
    assert len(pd.read_csv(out / "results.csv")) > 100
    summary = json.loads((out / "summary.json").read_text())    # the stopped run's, not the start marker
    assert summary["completed"] is False and summary["stopped"]["status"] == "interrupted"
    assert summary["figures_not_drawn"] == "SIGINT while the figures were drawn" and "figures" not in summary


@pytest.mark.slow
def test_a_batch_of_runs_exits_cleanly_every_time(tmp_path, fmu_dir):
    """The exit-time heap corruption (exit 134) came in about 3 % of runs; this batch of
    parallel runs must show none (benchmarks/stress_exit.py runs 200)."""
    case2 = str(sc.SCENARIO_DIR / "paper_case2.toml")

    def one(i):
        r = subprocess.run([sys.executable, "-m", "weldcosim", "run", case2, "--stop", "2", "--out",
                            str(tmp_path / f"r{i}"), "--fmu-dir", str(fmu_dir)], capture_output=True, text=True)
        return r.returncode, r.stderr[-500:]
    with cf.ThreadPoolExecutor(2) as pool:        # 12 runs: about 30 s on 2 idle cores
        done = list(pool.map(one, range(12)))
    assert [c for c in done if c[0] != 0] == []
