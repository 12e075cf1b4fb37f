"""Results that survive: the streaming CSV writer, atomic writes, the output directory's lock,
stale files of an earlier run, write errors."""
import json

import numpy as np
import pandas as pd
import pytest

from weldcosim import scenario as sc
from weldcosim.cli import main
from weldcosim.master import Master
from weldcosim.observers import Observer
from weldcosim.runner import LOCK_FILE, OutputDir, run_scenario
from weldcosim import safeio
from weldcosim.writers import CSVWriter


def _short(stop=1.0):
    return sc.load(sc.SCENARIO_DIR / "paper_case2.toml").with_overrides({"run.stop": stop})


def test_streamed_csv_equals_the_recorded_rows_and_is_written_in_chunks(tmp_path, fmu_dir):
    s = _short(1.0)
    path = tmp_path / "r.csv"
    sizes = []

    class Watch(CSVWriter):
        def flush(self):
            super().flush()
            sizes.append(path.stat().st_size)
    w = Watch(path, interval=0.02, chunk_rows=10)
    res = Master(s.system(fmu_dir), s.step, output_interval=0.02, log=lambda *a: None).run(s.stop, observers=[w])
    assert res.completed and w.error is None
    back = pd.read_csv(path)
    assert list(back.columns) == list(res.data.columns)
    np.testing.assert_allclose(back.to_numpy(), res.data.to_numpy(), rtol=1e-9, atol=1e-12)
    assert len(back) == 51 and w.rows == 51
    # rows reach the disk as the run goes, a chunk at a time
    assert len(sizes) >= 5 and sizes == sorted(sizes) and sizes[0] < sizes[-1]


def test_a_full_disk_is_kept_as_an_error_and_the_run_goes_on(fmu_dir):
    s = _short(0.5)
    w = CSVWriter("/dev/full", chunk_rows=5)
    res = Master(s.system(fmu_dir), s.step, log=lambda *a: None).run(s.stop, observers=[w])
    assert res.completed and len(res.data) == 51          # nothing lost in memory
    assert w.error is not None and "/dev/full" in w.error and "space" in w.error.lower()


def test_an_atomic_write_leaves_the_old_file_when_writing_fails(tmp_path, monkeypatch):
    p = tmp_path / "summary.json"
    p.write_text("old")

    def boom(fd):
        raise OSError(28, "No space left on device")
    monkeypatch.setattr(safeio.os, "fsync", boom)
    with pytest.raises(OSError):
        safeio.write_text(p, "half")
    assert p.read_text() == "old" and [f.name for f in tmp_path.iterdir()] == ["summary.json"]
    monkeypatch.undo()
    safeio.write_text(p, "new")
    assert p.read_text() == "new"


def test_a_second_run_into_a_held_directory_is_refused(tmp_path, capsys):
    held = OutputDir(tmp_path / "out")
    try:
        rc = main(["run", str(sc.SCENARIO_DIR / "paper_case2.toml"), "--stop", "0.5", "--out", str(tmp_path / "out")])
        assert rc == 2
        err = capsys.readouterr().err
        assert "another run" in err and str(tmp_path / "out") in err and "Traceback" not in err
    finally:
        held.release()
    assert (tmp_path / "out" / LOCK_FILE).exists()


def test_an_earlier_runs_files_go_and_others_stay(tmp_path, fmu_dir):
    out = tmp_path / "out"
    out.mkdir()
    for name in ("summary.json", "results.csv", "path.png", "joint_rates.png"):
        (out / name).write_text('{"completed": true}' if name == "summary.json" else "stale")
    (out / "notes.txt").write_text("mine")

    class StopAtOnce(Observer):          # stops the run before its first step
        def started(self, execution):
            raise KeyboardInterrupt
    res = run_scenario(_short(1.0), out, fmu_dir=fmu_dir, observers=[StopAtOnce()], log=lambda *a: None)
    assert not res.completed
    assert sorted(p.name for p in out.iterdir()) == [LOCK_FILE, "notes.txt", "results.csv", "results.units.json",
                                                     "summary.json"]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["completed"] is False and summary["stopped"]["status"] == "interrupted"
    assert len(pd.read_csv(out / "results.csv")) == 1


def test_results_csv_in_the_way_keeps_the_rest_and_exits_1(tmp_path, capsys):
    out = tmp_path / "out"
    (out / "results.csv").mkdir(parents=True)
    rc = main(["run", str(sc.SCENARIO_DIR / "paper_case2.toml"), "--stop", "1", "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 1
    assert err.count("error:") == 1 and "results.csv: cannot write" in err and "Traceback" not in err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["completed"] is True and "results.csv" in summary["write_errors"][0]
    assert (out / "path.png").stat().st_size > 5000      # the figures are kept


def test_a_chunk_is_written_as_np_savetxt_would_and_leaves_nothing_for_the_cycle_collector(tmp_path):
    # np.savetxt made a class per call, whose reference cycle kept each chunk's text alive until a full
    # collection (18.8 MiB at the end of 280 s recorded every step): the writer formats the rows itself
    import gc
    import io

    from weldcosim.writers import FLOAT_FORMAT
    vals = [[1.0, -0.0, 1e-300], [np.nan, np.inf, -np.inf], [0.1, 2.5e17, -3.0]]

    class Execution:
        step, n_steps, resumed_rows, start_time = 1.0, 2, None, 0.0

        def sampler(self, outputs):
            rows = iter(vals)

            def fill(row):
                row[1:] = next(rows)
            return ["a", "b", "c"], fill
    w = CSVWriter(tmp_path / "r.csv", interval=1.0, chunk_rows=2)
    ex = Execution()
    w.prepare(ex)
    gc.collect()
    gc.disable()
    try:
        w.started(ex)
        w.stepped(ex, 1, 1.0)         # a full chunk of two rows: written
        w.stepped(ex, 2, 2.0)
        w.finished(ex, None)
        garbage = gc.collect()
    finally:
        gc.enable()
    expected = io.StringIO()
    np.savetxt(expected, np.column_stack([[0.0, 1.0, 2.0], vals]), fmt=FLOAT_FORMAT, delimiter=",")
    assert (tmp_path / "r.csv").read_text() == "time,a,b,c\n" + expected.getvalue()
    assert w.rows == 3 and garbage == 0
