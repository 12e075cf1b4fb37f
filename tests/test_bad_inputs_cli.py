"""Bad inputs and faults of the command line, the results format and hung FMUs (issue 17, items 11-13,
17, 19-21): each gives its exit status, one message naming the file, key, option or variable, no
traceback, and keeps what it should (docs/errors.md lists the messages).

The ``run`` cases go through the harness of tests/test_bad_inputs.py; the other commands through
:func:`check_cli`; hung FMUs and signals run the command line in a subprocess with
tests/replacements/hanging_sensor.py playing the sensor."""
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from test_bad_inputs import BASE, edit, plus
from test_bad_inputs import test_bad_input_or_fault as check_run       # the run harness, not collected twice
from weldcosim.cli import main

ROOT = Path(__file__).resolve().parent.parent
HANGING = Path(__file__).resolve().parent / "replacements" / "hanging_sensor.py"
DEEP = "a = " + "[" * 3000 + "]" * 3000 + "\n"

# --- `weldcosim run`: id, files, extra arguments, exit status, message (regex), what is kept ---------------
RUN_CASES = [
    ("nested TOML (RecursionError)", {"s.toml": BASE + DEEP}, [], 2, r"s\.toml: not valid TOML: arrays or tables "
     r"nested too deep", None),
    ("--set nesting too deep", BASE, ["--set", "run.step=" + "[" * 3000 + "]" * 3000], 2,
     r"--set .*nests arrays or tables too deep", None),
    ("arc radius 1e308 (OverflowError)", edit('segments = [{ type = "line", length = 0.2 }]',
                                              'segments = [{ type = "line", length = 0.1 }, '
                                              '{ type = "arc", radius = 1e308, angle_deg = 10 }]'), [], 2,
     r"s\.toml: .*seam\.segments\[1\]: the seam is 1\.7\d+e\+307 m long.*MAX_LENGTH = 100 m", None),
    ("b = 1e300 (IndexError)", plus("[robot]\nb = 1e300\n"), [], 2,
     r"s\.toml: robot\.b: expected a length of 1 mm to 10 m .*found 1e\+300", None),
    ("seam start 1e300 m away", edit("x0 = 0.0", "x0 = 1e300"), [], 2, r"seam\.x0 = 1e\+300 m: expected at most", None),
    ("--step-timeout negative", BASE, ["--step-timeout", "-1"], 2, r"--step-timeout: expected seconds .*found -1", None),
    ("--step-timeout nan", BASE, ["--step-timeout", "nan"], 2, r"--step-timeout: expected seconds .*found nan", None),
    ("abbreviated --ste", BASE, ["--ste", "0.01"], 2, r"unrecognized arguments: --ste", None),
    ("an unknown shipped name", {}, [], 2, r"s\.toml: scenario file not found \(nor is it a shipped scenario's "
     r"name: weldcosim scenarios lists them\)", None),
]


@pytest.mark.parametrize("name, files, args, code, message, kept", RUN_CASES, ids=[c[0] for c in RUN_CASES])
def test_run_bad_input(tmp_path, capsys, fmu_dir, name, files, args, code, message, kept):
    try:
        check_run(tmp_path, capsys, fmu_dir, name, files, args, code, message, kept)
    except SystemExit as exc:          # argparse's own refusals (status 2, its usage line)
        assert exc.code == code
        err = capsys.readouterr().err
        assert re.search(message, err) and "Traceback" not in err, err


# --- other commands: id, files, argv, exit status, message (regex), paths that must not exist -----------
SWEEP = 'name = "sw"\nbase = "s.toml"\n[grid]\n"run.stop" = [0.2, 0.3]\n'
CLI_CASES = [
    # 11: no abbreviations, a real --fmu
    ("export --fmu-di (was --fmu-dir)", {"s.toml": BASE}, ["export", "{tmp}/s.toml", "--fmu-di", "{tmp}/d", "-o",
                                                           "{tmp}/x.ssp"], 2, r"unrecognized arguments: --fmu-di",
     ["x.ssp", "d"]),
    ("export --fmu is a real option", {"s.toml": BASE}, ["export", "{tmp}/s.toml", "--fmu", "sensor={tmp}/X.fmu",
                                                         "-o", "{tmp}/x.ssp"], 2,
     r"components\.sensor\.fmu.*X\.fmu.*not found", ["x.ssp", "sensor=X.fmu"]),
    ("doctor --fmu (abbreviated)", {}, ["doctor", "--fmu", "{tmp}/d"], 2, r"unrecognized arguments: --fmu", ["d"]),
    ("sweep --work (abbreviated)", {"s.toml": BASE, "sw.toml": SWEEP}, ["sweep", "{tmp}/sw.toml", "--work", "2",
                                                                         "--out", "{tmp}/o"], 2,
     r"unrecognized arguments: --work", ["o"]),
    ("sweep --fmu checked", {"s.toml": BASE, "sw.toml": SWEEP}, ["sweep", "{tmp}/sw.toml", "--fmu", "sensor",
                                                                  "--out", "{tmp}/o"], 2,
     r"--fmu 'sensor': expected ROLE=PATH", ["o"]),
    # 12: an archive's run is a run
    ("run X.ssp --set", {}, ["run", "{ssp}", "--set", "run.step=0.01", "--out", "{tmp}/o"], 2,
     r"a\.ssp: --set needs scenario keys", ["o"]),
    ("run X.ssp --fmu of no component", {}, ["run", "{ssp}", "--fmu", "welder={tmp}/X.fmu", "--out", "{tmp}/o"], 2,
     r"--fmu welder=.*: .*a\.ssp has no component 'welder'", ["o"]),
    ("run X.ssp --out a file", {"o": "x"}, ["run", "{ssp}", "--out", "{tmp}/o"], 2,
     r"output directory .*o: exists and is not a directory", []),
    ("SSD stopTime = 'two' (ValueError)", {}, ["run", "{tmp}/two.ssp", "--out", "{tmp}/o"], 2,
     r"two\.ssp: SystemStructure\.ssd: ssd:DefaultExperiment stopTime = 'two': expected a finite number", ["o"]),
    # 19, 20: sweeps, read-only or blocked directories
    ("sweep nested TOML", {"sw.toml": "name = 'x'\n" + DEEP}, ["sweep", "{tmp}/sw.toml", "--out", "{tmp}/o"], 2,
     r"sw\.toml: not valid TOML: arrays or tables nested too deep", ["o"]),
    ("sweep --out under a file", {"s.toml": BASE, "sw.toml": SWEEP, "f": "x"},
     ["sweep", "{tmp}/sw.toml", "--out", "{tmp}/f/o"], 2, r"output directory .*f/o: cannot create it", []),
    ("build into a file's place", {"f": "x"}, ["build", "--fmu-dir", "{tmp}/f/fmus"], 2,
     r"FMU directory .*f/fmus: cannot create it \(Not a directory\)", []),
    ("export under a file", {"s.toml": BASE, "f": "x"}, ["export", "{tmp}/s.toml", "-o", "{tmp}/f/x.ssp"], 2,
     r"output directory .*/f: exists and is not a directory", []),
    # 21: shipped names and documents
    ("docs of no document", {}, ["docs", "nope"], 2, r"docs 'nope': no such document; expected one of .*errors", []),
]


@pytest.fixture(scope="module")
def archive(fmu_dir, tmp_path_factory):
    """``a.ssp``: the straight 0.2 m seam, 1 s at H = 10 ms, and ``two.ssp``: the same, stopTime = "two"."""
    import zipfile
    d = tmp_path_factory.mktemp("ssp")
    (d / "s.toml").write_text(BASE)
    assert main(["export", str(d / "s.toml"), "-o", str(d / "a.ssp"), "--step", "0.01", "--stop", "1",
                 "--fmu-dir", str(fmu_dir)]) == 0
    with zipfile.ZipFile(d / "a.ssp") as src, zipfile.ZipFile(d / "two.ssp", "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "SystemStructure.ssd":
                data = re.sub(rb'stopTime="[^"]*"', b'stopTime="two"', data)
            dst.writestr(item, data)
    return d


def check_cli(tmp_path, capsys, archive, files, argv, code, message, absent):
    """Run ``weldcosim ARGV`` in this process: its status, one message, no traceback, nothing left behind."""
    for rel, text in files.items():
        p = tmp_path / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(text)
    for name in ("a.ssp", "two.ssp"):
        if "two.ssp" in " ".join(argv):
            (tmp_path / name).write_bytes((archive / name).read_bytes())
    argv = [a.replace("{tmp}", str(tmp_path)).replace("{ssp}", str(archive / "a.ssp")) for a in argv]
    try:
        rc = main(argv)
    except SystemExit as exc:          # argparse refuses an option before any command runs
        rc = exc.code
    cap = capsys.readouterr()
    assert rc == code, cap.err
    assert "Traceback" not in cap.err + cap.out
    assert re.search(message, cap.err if code else cap.out, re.S), cap.err
    if code == 2:
        assert len([ln for ln in cap.err.splitlines() if "error:" in ln]) == 1, cap.err      # one message
    for rel in absent:
        assert not (tmp_path / rel).exists(), rel
    return cap


@pytest.mark.parametrize("name, files, argv, code, message, absent", CLI_CASES, ids=[c[0] for c in CLI_CASES])
def test_cli_bad_input(tmp_path, capsys, archive, name, files, argv, code, message, absent):
    check_cli(tmp_path, capsys, archive, files, argv, code, message, absent)


def test_a_second_sweep_into_the_same_directory_names_the_lock_and_the_pid(tmp_path, capsys, archive):
    from weldcosim.runner import OutputDir
    held = OutputDir(tmp_path / "o", "sweep")          # the first sweep, still running
    try:
        check_cli(tmp_path, capsys, archive, {"s.toml": BASE, "sw.toml": SWEEP},
                  ["sweep", "{tmp}/sw.toml", "--out", "{tmp}/o"], 2,
                  rf"output directory .*o: another sweep \(pid {os.getpid()}\) is writing there \(it holds "
                  rf".*o/\.weldcosim\.lock\)", ["o/runs", "o/sweep.csv"])
    finally:
        held.release()


def test_a_run_of_an_archive_refuses_a_directory_another_run_holds(tmp_path, capsys, archive):
    from weldcosim.runner import OutputDir
    held = OutputDir(tmp_path / "o")
    try:
        check_cli(tmp_path, capsys, archive, {}, ["run", "{ssp}", "--out", "{tmp}/o"], 2,
                  rf"another run \(pid {os.getpid()}\) is writing there", ["o/results.csv"])
    finally:
        held.release()


# --- what works now ----------------------------------------------------------------------------------
def test_no_parser_takes_abbreviations():
    import argparse
    from weldcosim.cli import parser
    ap = parser()
    subs = next(a for a in ap._actions if isinstance(a, argparse._SubParsersAction))
    assert ap.allow_abbrev is False
    assert [n for n, sub in subs.choices.items() if sub.allow_abbrev is not False] == []
    for script in [ROOT / "build_fmus.py", *sorted((ROOT / "benchmarks").glob("*.py"))]:
        text = script.read_text()
        assert "ArgumentParser(" not in text or "allow_abbrev=False" in text, script


def test_build_takes_fmu_dir_and_the_old_out(tmp_path, capsys, fmu_dir):
    import shutil
    for option in ("--fmu-dir", "--out"):            # --out: the deprecated name of the same option
        d = tmp_path / option.strip("-")
        shutil.copytree(fmu_dir, d)
        assert main(["build", option, str(d)]) == 0
        assert "up to date" in capsys.readouterr().out and not (tmp_path / "fmu-dir").is_file()


def test_export_plays_a_role_with_fmu(tmp_path, capsys, fmu_dir, fmus):
    import zipfile
    mine = tmp_path / "MySensor.fmu"
    mine.write_bytes(fmus["sensor"].read_bytes())
    (tmp_path / "s.toml").write_text(BASE)
    assert main(["export", str(tmp_path / "s.toml"), "--fmu", f"sensor={mine}", "-o", str(tmp_path / "x.ssp"),
                 "--fmu-dir", str(fmu_dir)]) == 0
    with zipfile.ZipFile(tmp_path / "x.ssp") as z:
        assert "resources/MySensor.fmu" in z.namelist()
    assert not (tmp_path / f"sensor={mine}").exists()


def test_an_archive_runs_like_its_scenario_same_files_same_bytes(tmp_path, capsys, fmu_dir, archive):
    """results.csv of `run a.ssp` equals the scenario's byte for byte; both have the units and a verdict."""
    assert main(["run", str(archive / "s.toml"), "--step", "0.01", "--stop", "1", "--out", str(tmp_path / "s"),
                 "--fmu-dir", str(fmu_dir)]) == 0
    monkey_cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        assert main(["run", str(archive / "a.ssp")]) == 0
    finally:
        os.chdir(monkey_cwd)
    out = capsys.readouterr().out
    mine = tmp_path / "runs" / "a"                   # runs/<archive stem>/, not the scenario's directory
    # a 1 s run of a 0.2 m seam stops on purpose before the seam end: not judged, in both
    assert "== t ==" in out and "verdict          NOT JUDGED" in out and str(mine) in out
    assert (mine / "results.csv").read_bytes() == (tmp_path / "s" / "results.csv").read_bytes()
    assert (mine / "results.units.json").read_text() == (tmp_path / "s" / "results.units.json").read_text()
    summary = json.loads((mine / "summary.json").read_text())
    theirs = json.loads((tmp_path / "s" / "summary.json").read_text())
    assert summary["completed"] and summary["file"].endswith("a.ssp")
    assert summary["verdict"]["passed"] is False and summary["verdict"] == theirs["verdict"]
    assert (mine / "path.png").is_file()


def test_an_archive_without_its_scenario_is_not_judged(tmp_path, capsys, fmu_dir, archive):
    import zipfile
    bare = tmp_path / "bare.ssp"
    with zipfile.ZipFile(archive / "a.ssp") as src, zipfile.ZipFile(bare, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "SystemStructure.ssd":          # as another tool writes it
                data = re.sub(rb"<wc:Scenario>.*?</wc:Scenario>", b"", data, flags=re.S)
                assert b"Scenario" not in data
            dst.writestr(item, data)
    assert main(["run", str(bare), "--out", str(tmp_path / "o")]) == 0
    out = capsys.readouterr().out
    assert "verdict          not judged: the archive carries no weldcosim scenario" in out
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert "verdict" not in summary and "no weldcosim scenario" in summary["verdict_not_judged"]
    assert summary["completed"] and "distance_R_E_m" in summary


def test_results_csv_is_lossless(tmp_path, fmu_dir):
    """Every value read back from results.csv is the recorded float, bit for bit."""
    import csv
    from weldcosim import scenario
    from weldcosim.runner import run_scenario
    from weldcosim.writers import read_results
    (tmp_path / "s.toml").write_text(BASE)
    s = scenario.load(tmp_path / "s.toml").with_overrides({"run.stop": 1.0, "run.step": 0.01})
    res = run_scenario(s, tmp_path / "o", fmu_dir=fmu_dir, figures=False)
    mem = res.data.to_numpy(dtype=float)
    with open(tmp_path / "o" / "results.csv") as f:
        rows = list(csv.reader(f))
    assert rows[0] == list(res.data.columns)
    disk = np.array([[float(v) for v in r] for r in rows[1:]])
    assert disk.shape == mem.shape and np.array_equal(disk.view(np.int64), mem.view(np.int64))
    back = read_results(tmp_path / "o" / "results.csv").to_numpy(dtype=float)
    assert np.array_equal(back.view(np.int64), mem.view(np.int64))
    assert not np.array_equal(np.round(mem, 9), mem)        # the data does need the digits


def test_shipped_names_are_taken_and_listed(tmp_path, capsys, fmu_dir, monkeypatch):
    from weldcosim.scenario import shipped_names
    monkeypatch.chdir(tmp_path)
    assert main(["run", "straight", "--stop", "0.5", "--step", "0.01", "--fmu-dir", str(fmu_dir)]) == 0
    assert json.loads((tmp_path / "runs" / "straight" / "summary.json").read_text())["completed"]
    assert main(["validate", "paper_case2", "--fmu-dir", str(fmu_dir)]) == 0
    assert main(["export", "corner", "-o", str(tmp_path / "c.ssp"), "--fmu-dir", str(fmu_dir)]) == 0
    capsys.readouterr()
    assert main(["scenarios"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split() == ["name", "seam", "mode", "description"]
    listed = {ln.split()[0] for ln in lines[1:-1]}
    assert listed == set(shipped_names()) and "paper_case1" in listed
    case2 = next(ln for ln in lines if ln.startswith("paper_case2 "))
    assert "1.050 m" in case2 and "singularity_avoidance" in case2 and "Case 2" in case2


def test_docs_prints_the_documents_the_messages_cite(capsys):
    from weldcosim import paths
    assert main(["docs"]) == 0
    listing = capsys.readouterr().out
    for name in ("errors", "scenarios", "hosts", "replacing", "model", "interfaces"):
        assert re.search(rf"^{name} +\S", listing, re.M), listing
    assert main(["docs", "errors"]) == 0
    assert capsys.readouterr().out == (paths.DOCS_DIR / "errors.md").read_text()
    pyproject = (ROOT / "pyproject.toml").read_text()
    assert '"weldcosim.manual" = "docs"' in pyproject and '"weldcosim.manual" = ["*.md"]' in pyproject


# --- hung FMUs, signals, pipes: the command line in a subprocess ------------------------------------------
@pytest.fixture(scope="module")
def hanging(tmp_path_factory):
    from weldcosim.build import build_component
    fmu, _ = build_component(HANGING, tmp_path_factory.mktemp("hang") / "HangingSensor.fmu")
    return fmu


def _start(tmp_path, fmu_dir, hanging, hang, *args, command="run"):
    (tmp_path / "s.toml").write_text(BASE)
    (tmp_path / "tmp").mkdir()            # the FMUs' extracted files go here (and must go away)
    env = {**os.environ, "WELDCOSIM_TEST_HANG": hang, "PYTHONPATH": str(ROOT), "TMPDIR": str(tmp_path / "tmp")}
    target = [str(tmp_path / "s.toml"), "--out", str(tmp_path / "o")] if command == "run" else []
    err = open(tmp_path / "stderr.txt", "w")
    p = subprocess.Popen([sys.executable, "-m", "weldcosim", command, *target, "--fmu", f"sensor={hanging}",
                          "--fmu-dir", str(fmu_dir), *args], stdout=subprocess.PIPE, stderr=err, text=True,
                         env=env, cwd=tmp_path)
    return p


def _wait_for(tmp_path, p, text, timeout=60):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        err = (tmp_path / "stderr.txt").read_text()
        if text in err:
            return err
        assert p.poll() is None, err
        time.sleep(0.05)
    raise AssertionError(f"no {text!r} in stderr: {(tmp_path / 'stderr.txt').read_text()}")


def _kept(tmp_path, rows, status):
    """The rows simulated before the hang at t = 2 s are on disk, and the summary says why it ended."""
    df = pd.read_csv(tmp_path / "o" / "results.csv")
    assert len(df) == rows and df["time"].iloc[-1] == pytest.approx(2.0) and df.notna().all().all()
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["completed"] is False and summary["status"] == status and summary["rows"] == rows
    assert summary["stopped"]["status"] == status and summary["stopped"]["time_s"] == pytest.approx(2.0)
    assert list((tmp_path / "tmp").iterdir()) == []          # no extracted FMU left behind
    return summary


def test_a_step_that_hangs_in_python_ends_at_the_step_timeout_with_its_rows(tmp_path, fmu_dir, hanging):
    p = _start(tmp_path, fmu_dir, hanging, "python@2", "--stop", "4", "--step", "0.01", "--step-timeout", "2")
    _, _ = p.communicate(timeout=120)
    err = (tmp_path / "stderr.txt").read_text()
    assert p.returncode == 1, err
    assert "Traceback" not in err
    lines = [ln for ln in err.splitlines() if ln.startswith("error:")]
    assert lines == ["error: the run stopped early: no macro step finished within 2 s of wall time after t = 2 s: "
                     "an FMU hangs (--step-timeout)"], err
    summary = _kept(tmp_path, 201, "stopped")
    assert "--step-timeout" in summary["stopped"]["reason"]


@pytest.mark.parametrize("hang, sig", [("python", signal.SIGTERM), ("native", signal.SIGINT),
                                       ("python", signal.SIGHUP)])
def test_a_second_signal_ends_a_hung_step_and_keeps_the_rows(tmp_path, fmu_dir, hanging, hang, sig):
    """The first signal asks for a stop after the step (which never ends); the second ends the run,
    in Python code or in native code that never returns, with the rows and the summary on disk."""
    p = _start(tmp_path, fmu_dir, hanging, f"{hang}@2", "--stop", "4", "--step", "0.01", "--step-timeout", "0")
    _wait_for(tmp_path, p, "50%")
    time.sleep(0.5)                                   # inside the step from t = 2 s, for ever
    p.send_signal(sig)
    name = signal.Signals(sig).name
    _wait_for(tmp_path, p, f"{name}: stopping after this macro step")
    time.sleep(1.0)
    assert p.poll() is None                           # still in the step: the first signal waits for it
    p.send_signal(sig)
    p.communicate(timeout=30)
    err = (tmp_path / "stderr.txt").read_text()
    assert p.returncode == 128 + sig, err
    assert "Traceback" not in err
    assert [ln for ln in err.splitlines() if ln.startswith("error:")] == [
        f"error: the run stopped early: quit by a second {name} at t = 2 s (the macro step in progress did "
        f"not finish)"], err
    _kept(tmp_path, 201, "interrupted")


@pytest.mark.slow            # about 25 s with the figures of the stopped run
def test_sighup_stops_after_the_step_like_sigterm(tmp_path, fmu_dir, hanging):
    p = _start(tmp_path, fmu_dir, hanging, "slow@0", "--stop", "8", "--step", "0.01")
    _wait_for(tmp_path, p, "25%")
    p.send_signal(signal.SIGHUP)
    p.communicate(timeout=60)
    err = (tmp_path / "stderr.txt").read_text()
    assert p.returncode == 1, err                    # not killed at once (129)
    assert "stopped: interrupted by SIGHUP at t = " in err and "Traceback" not in err
    df = pd.read_csv(tmp_path / "o" / "results.csv")
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["completed"] is False and summary["stopped"]["status"] == "interrupted"
    assert len(df) > 150 and df["time"].iloc[-1] == pytest.approx(summary["stopped"]["time_s"], abs=0.011)


def test_sigterm_stops_a_sweep_ends_its_runs_and_writes_sweep_csv(tmp_path, fmu_dir, hanging):
    (tmp_path / "s.toml").write_text(BASE)
    (tmp_path / "sw.toml").write_text('name = "sw"\nbase = "s.toml"\n[grid]\n"run.stop" = [0.2, 30.0, 30.0]\n')
    p = _start(tmp_path, fmu_dir, hanging, "slow@0.1", str(tmp_path / "sw.toml"), "--out", str(tmp_path / "o"),
               "--workers", "2", command="sweep")
    _wait_for(tmp_path, p, "1/3 runs", timeout=90)
    time.sleep(1.0)
    p.send_signal(signal.SIGTERM)
    p.communicate(timeout=60)
    err = (tmp_path / "stderr.txt").read_text()
    assert p.returncode == 128 + signal.SIGTERM, err
    assert "interrupted: 1 of 3 runs done; the same command resumes the sweep" in err and "Traceback" not in err
    table = pd.read_csv(tmp_path / "o" / "sweep.csv", dtype={"run": str})
    assert list(table["run"]) == ["000"] and list(table["status"]) == ["completed"]
    left = [pid for pid in os.listdir("/proc") if pid.isdigit() and _cmdline(pid).count(str(tmp_path / "o"))]
    assert left == [], "the sweep left its runs' processes behind"
    # and the interrupted runs are not recorded as done: the same command redoes them
    for run in ("001", "002"):
        assert not (tmp_path / "o" / "runs" / run / "run.json").exists()


def _cmdline(pid):
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().decode(errors="replace")
    except OSError:
        return ""


def test_a_closed_pipe_ends_a_listing_quietly(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    # `true` leaves before the listing is written: its write meets a closed pipe, every time
    r = subprocess.run(["bash", "-c", f"set -o pipefail; '{sys.executable}' -m weldcosim scenarios 2>err.txt "
                        f"| true; echo \"status $?\""], cwd=tmp_path, env=env, capture_output=True, text=True,
                       timeout=120)
    assert r.stdout.splitlines() == ["status 141"]
    assert (tmp_path / "err.txt").read_text() == ""


@pytest.mark.slow            # about 20 s with the figures
def test_a_closed_pipe_ends_quietly_with_the_results_written(tmp_path, fmu_dir):
    (tmp_path / "s.toml").write_text(BASE)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    r = subprocess.run(["bash", "-c", f"set -o pipefail; '{sys.executable}' -m weldcosim run s.toml --out o --stop 1 "
                        f"--step 0.01 --fmu-dir '{fmu_dir}' 2>err.txt | head -1; echo \"status $?\""],
                       cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120)
    first, status = r.stdout.splitlines()
    assert first.startswith("t: 1 s at H = 10 ms") and status == "status 141"     # as if killed by SIGPIPE
    err = (tmp_path / "err.txt").read_text()
    assert "Traceback" not in err and "BrokenPipe" not in err and "error" not in err, err
    assert json.loads((tmp_path / "o" / "summary.json").read_text())["completed"]


def test_the_table_counts_its_cases_and_every_message_is_documented():
    n = len(RUN_CASES) + len(CLI_CASES) + 2     # + the two lock cases
    assert n >= 25, n
    doc = (ROOT / "docs" / "errors.md").read_text()
    for phrase in ("nested too deep", "expected at most 100 m", "robot.KEY: expected a length of 1 mm to 10 m",
                   "--step-timeout", "unrecognized arguments", "another sweep (pid N)", "has no component",
                   "needs scenario keys", "expected a finite number of seconds", "cannot build", "cannot write the export",
                   "quit by a second", "no macro step finished within", "SIGHUP", "no such document",
                   "nor is it a shipped scenario's name", "not judged", "141"):
        assert phrase in doc, phrase
