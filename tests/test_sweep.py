"""Sweeps: expansion of the file, runs in their own processes, resume, failures, the Dask engine."""
import json

import pandas as pd
import pytest

from weldcosim import cli
from weldcosim.scenario import ScenarioError
from weldcosim.sweep import load_sweep, run_sweep

SMALL = '''
base = "paper_case2"
[set]
"run.stop" = 1.0
[grid]
"run.step" = [0.01, 0.02]
[[runs]]
components.platform_controller.parameters.k_phi = 0.4
[[runs]]
"components.sensor.parameters.range_max" = 0.0001      # below the start error: the scenario is refused
'''


def _write(tmp_path, text, name="sw.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_a_sweep_file_expands_grid_runs_and_random_samples(tmp_path):
    sw = load_sweep(_write(tmp_path, SMALL))
    assert [r.id for r in sw.runs] == ["000", "001", "002", "003"]
    assert [r.varied for r in sw.runs][:2] == [
        {"run.step": 0.01, "components.platform_controller.parameters.k_phi": 0.4,
         "components.sensor.parameters.range_max": None},
        {"run.step": 0.01, "components.platform_controller.parameters.k_phi": None,
         "components.sensor.parameters.range_max": 0.0001}]
    assert all(r.overrides["run.stop"] == 1.0 and r.base.name == "paper_case2.toml" for r in sw.runs)
    text = 'base = "paper_case1"\n[random]\nsamples = 5\nseed = 3\nuniform = { "run.stop" = [1.0, 2.0] }\n' \
           'choice = { "run.scheme" = ["jacobi", "gauss-seidel"] }\n'
    a, b = load_sweep(_write(tmp_path, text, "r.toml")), load_sweep(_write(tmp_path, text, "r2.toml"))
    assert len(a.runs) == 5 and [r.overrides for r in a.runs] == [r.overrides for r in b.runs]
    assert all(1.0 <= r.overrides["run.stop"] <= 2.0 for r in a.runs)
    assert len({r.overrides["run.stop"] for r in a.runs}) == 5


@pytest.mark.parametrize("text, key", [
    ('[grid]\n"run.step" = [0.01]\n', "base"),
    ('base = "nowhere.toml"\n', "base"),
    ('base = "paper_case1"\n[grid]\n"run.step" = 0.01\n', "grid.run.step"),
    ('base = "paper_case1"\n[random]\nsamples = 0\nuniform = { "run.stop" = [1, 2] }\n', "random.samples"),
    ('base = "paper_case1"\n[random]\nsamples = 2\nuniform = { "run.stop" = [2, 1] }\n', "random.uniform.run.stop"),
    ('base = "paper_case1"\n[grids]\n', "grids"),
    ('base = "paper_case1"\n[grid]\n"run.step" = [0.01, 0.02]\n[compare]\nby = "run.stop"\n', "compare.by"),
])
def test_a_wrong_sweep_file_names_the_file_and_key(tmp_path, text, key):
    with pytest.raises(ScenarioError, match=key.replace(".", r"\.")) as exc:
        load_sweep(_write(tmp_path, text))
    assert "sw.toml" in str(exc.value)


def test_a_sweep_runs_in_processes_records_failures_and_resumes(tmp_path, fmu_dir, capsys):
    sw = load_sweep(_write(tmp_path, SMALL))
    sw.runs = sw.runs[:3]            # two completed runs and a failed one are enough here
    out = tmp_path / "out"
    df = run_sweep(sw, out, workers=2, fmu_dir=fmu_dir)
    assert list(df["run"]) == ["000", "001", "002"]
    assert list(df["status"]) == ["completed", "error", "completed"]
    assert "paper_case2.toml" in df["reason"][1] and "range_max" in df["reason"][1]
    assert df["stop_s"][[0, 2]].tolist() == [1.0, 1.0] and df["run.step"].tolist() == [0.01, 0.01, 0.02]
    assert df["step_s"][[0, 2]].tolist() == [0.01, 0.02]
    table = pd.read_csv(out / "sweep.csv", dtype={"run": str})
    assert list(table["run"]) == list(df["run"]) and (out / "sweep.png").is_file()
    for r in ("000", "002"):
        res = pd.read_csv(out / "runs" / r / "results.csv")
        assert res["time"].iloc[-1] == pytest.approx(1.0)
    assert json.loads((out / "runs" / "000" / "spec.json").read_text())["overrides"][
        "components.platform_controller.parameters.k_phi"] == 0.4
    # resume: a finished run is not redone; a run whose result vanished is
    (out / "runs" / "002" / "run.json").unlink()
    stamp = (out / "runs" / "000" / "run.json").stat().st_mtime_ns
    capsys.readouterr()
    again = run_sweep(sw, out, workers=2, fmu_dir=fmu_dir)
    assert "2 already done" in capsys.readouterr().err
    assert (out / "runs" / "000" / "run.json").stat().st_mtime_ns == stamp
    assert (out / "runs" / "002" / "run.json").is_file()
    assert list(again["status"]) == list(df["status"])


@pytest.mark.slow
def test_a_run_whose_scenario_is_wrong_is_a_row_not_the_end(tmp_path, fmu_dir, capsys):
    text = 'base = "paper_case2"\n[set]\n"run.stop" = 0.5\n[grid]\n"run.step" = [0.01, -1.0]\n'
    code = cli.main(["sweep", str(_write(tmp_path, text)), "--out", str(tmp_path / "o"), "--workers", "2",
                     "--fmu-dir", str(fmu_dir)])
    assert code == 1
    df = pd.read_csv(tmp_path / "o" / "sweep.csv")
    assert list(df["status"]) == ["completed", "error"]
    assert "run.step" in df["reason"][1] and "paper_case2.toml" in df["reason"][1]
    assert "run 001: error" in capsys.readouterr().err


@pytest.mark.slow
def test_a_sweep_runs_on_a_dask_local_cluster(tmp_path, fmu_dir):
    pytest.importorskip("distributed", reason="the test extra installs dask[distributed]")
    text = 'base = "paper_case2"\n[set]\n"run.stop" = 0.5\n[grid]\n"run.step" = [0.01, 0.02]\n'
    sw = load_sweep(_write(tmp_path, text))
    df = run_sweep(sw, tmp_path / "d", workers=2, engine="dask", fmu_dir=fmu_dir)
    local = run_sweep(sw, tmp_path / "l", workers=1, fmu_dir=fmu_dir)
    assert list(df["status"]) == ["completed", "completed"]
    for r in ("000", "001"):
        assert (tmp_path / "d" / "runs" / r / "results.csv").read_bytes() == \
               (tmp_path / "l" / "runs" / r / "results.csv").read_bytes()


def test_a_run_whose_process_dies_is_an_error_row_and_an_interrupted_one_is_redone(tmp_path, monkeypatch):
    import shutil
    import sys

    from weldcosim.sweep import engines, study
    spec = {"id": "000", "base": "b.toml", "overrides": {"run.stop": 1.0}, "varied": {"run.stop": 1.0},
            "out": str(tmp_path / "runs" / "000"), "fmu_dir": None, "fmi_c": False}
    monkeypatch.setattr(sys, "executable", shutil.which("false"))      # a process that dies at once
    row = engines.execute(spec)
    assert row["status"] == "error" and "ended with status 1" in row["reason"]
    assert study.finished(spec)["status"] == "error"                    # a failure is a result: not redone
    engines.write_row(tmp_path / "runs" / "000" / "run.json", dict(row, status="interrupted"))
    assert study.finished(spec) is None                                 # an interrupted run is redone
    assert study.finished(dict(spec, overrides={"run.stop": 2.0})) is None    # so is a run whose overrides changed


def test_a_worker_process_does_one_run_after_another_with_the_same_results(tmp_path, fmu_dir, monkeypatch):
    from weldcosim.sweep import engines
    started = []

    class Counted(engines.WorkerProcess):
        def __init__(self, sweep_dir):
            super().__init__(sweep_dir)
            started.append(self.proc.pid)
    monkeypatch.setattr(engines, "WorkerProcess", Counted)
    text = 'base = "paper_case2"\n[set]\n"run.stop" = 0.5\n[grid]\n"run.step" = [0.01, -1.0, 0.01]\n'
    df = run_sweep(load_sweep(_write(tmp_path, text)), tmp_path / "o", workers=1, fmu_dir=fmu_dir)
    assert list(df["status"]) == ["completed", "error", "completed"] and "run.step" in df["reason"][1]
    assert len(started) == 1                      # a wrong scenario is a row; the process goes on
    runs = tmp_path / "o" / "runs"
    assert (runs / "000" / "results.csv").read_bytes() == (runs / "002" / "results.csv").read_bytes()
    assert engines._LIVE == set()                 # the sweep's end let its worker processes go
