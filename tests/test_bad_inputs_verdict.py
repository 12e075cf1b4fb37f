"""Bad inputs and faults of the verdict and the summary (issue 17, items 5-10, 14, 15), in the
table of tests/test_bad_inputs.py: the input, the exit status, one message naming the file, key
or variable, no traceback, what is kept on disk, and here also what summary.json says of the weld."""
import json
import os
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from test_bad_inputs import BASE, CASE2, LINE, _csv, edit, measured, plus
from test_bad_inputs import test_bad_input_or_fault as run_case     # the shared harness (not collected here)

from weldcosim.cli import main

# id, files, extra arguments, exit status, message (regex), what is kept, what summary.json -> verdict says
CASES = [
    # --- 5: tolerances apply from the start, with the start error's settling allowance
    ("a 50 mm seam with the torch 10 mm off", {"s.toml": BASE.replace("length = 0.2", "length = 0.05").replace(
        "[start.on_seam]", "[start.on_seam]\noffset = [0.0, 0.01]")},
     [], 3, r"verdict +FAIL.*lateral_error_m +worst 9\.9\d\d mm .*allowed then while the start error decays", "both",
     {"status": "FAIL", "passed": False}),
    # --- 6: an incomplete weld is never a PASS
    ("a --stop before the seam end is not judged", BASE, ["--stop", "3"], 0,
     r"seam end reached NO.*verdict +NOT JUDGED \(the run stops at 3 s, before the reference reaches the seam end "
     r"at 26\.6667 s", "both", {"status": "NOT JUDGED", "passed": False, "judged": False}),
    ("the seam lost mid-run", plus("[[events]]\nat = 1.0\ninput = 'sensor.y_E'\naction = 'bias'\nvalue = 0.06\n"),
     ["--stop", "27"], 1, r"error: the run stopped early: sensor failed at t = 1\.01 s .*seam lost", "both",
     {"status": "FAIL", "passed": False, "failed": ["run_completed"]}),
    ("the watchdog stops an oscillating coupling", CASE2, ["--scheme", "jacobi", "--step", "0.05", "--set",
                                                           "components.platform_controller.parameters.jump_max=0.05"], 1,
     r"stopped early: .*oscillat", "both", {"status": "FAIL", "passed": False}),
    # --- 8: plausibility
    ("weld.speed 7.5 (mm/s given as m/s)", plus("[weld]\nspeed = 7.5\n"), [], 2,
     r"weld\.speed: expected a welding speed in m/s, at most 0\.05 m/s.*is it in mm/s\? 7\.5 mm/s is 0\.0075 m/s",
     None, None),
    ("a CSV in metres declared mm", measured(_csv(LINE), '\nunit = "mm"'), [], 2,
     r"seam\.unit: unit = \"mm\", but the points span only 0\.2 mm .*p\.csv.*is the file in metres", None, None),
    ("a 40 mm seam given in mm", edit("length = 0.2", "length = 40"), [], 2,
     r"seam\.segments\[0\]\.length: the seam is 40 m long, more than 20 m.*40 mm is 0\.04 m", None, None),
    ("a 0.2 mm seam", edit("length = 0.2", "length = 0.0002"), [], 2,
     r"s\.toml: seam: the seam is 0\.2 mm long, shorter than 5 mm", None, None),
    ("wheels beyond the platform's limit", plus("[robot]\nomega_W_max = 0.5\n"), [], 3,
     r"wheel speeds .*limit 0\.5 rad/s.*wheel_speed_rad_s +worst 1\.\d+ rad/s at .* \(limit 0\.5 rad/s\)", "both",
     {"status": "FAIL", "failed": ["wheel_speed_rad_s"]}),
    ("robot.omega_W_max negative", plus("[robot]\nomega_W_max = -1\n"), [], 2, r"robot\.omega_W_max: expected a number > 0",
     None, None),
    # --- 10: the printed summary says what it measured
    ("--stop 10: no late maximum from one sample", BASE, ["--stop", "10"], 0,
     r"\A(?!.*after 10 s max)(?!.*settled).*verdict +NOT JUDGED", "both", {"status": "NOT JUDGED"}),
    ("joint limits printed as the verdict checks them", BASE, ["--stop", "1"], 0,
     r"theta_1: [-\d.]+ \.\. [-\d.]+ \(limits -170 \.\. 170\)  theta_2: .*\(limits 30 \.\. 150\)", "both", None),
]

SLOW = {"a 50 mm seam with the torch 10 mm off", "wheels beyond the platform's limit",
        "the watchdog stops an oscillating coupling", "the seam lost mid-run"}       # runs with figures
PARAMS = [pytest.param(*c, id=c[0], marks=[pytest.mark.slow] if c[0] in SLOW else []) for c in CASES]


@pytest.mark.parametrize("name, files, args, code, message, kept, verdict", PARAMS)
def test_verdict_bad_input_or_fault(tmp_path, capsys, fmu_dir, name, files, args, code, message, kept, verdict):
    run_case(tmp_path, capsys, fmu_dir, name, files, args, code, message, kept)
    if verdict is not None:
        summary = json.loads((tmp_path / "o" / "summary.json").read_text())
        v = summary["verdict"]
        for key, value in verdict.items():
            if key == "failed":
                assert set(value) <= set(v["failed"]), v["failed"]
            else:
                assert v[key] == value, (key, v[key])
        if not summary["completed"]:
            assert not v["passed"] and "run_completed" in v["failed"]


def test_the_table_counts_its_cases_and_docs_list_the_messages():
    assert len(CASES) == 12
    doc = (Path(__file__).resolve().parents[1] / "docs" / "errors.md").read_text()
    for phrase in ("NOT JUDGED", "run_completed", "seam_end_reached", "wheel_speed_rad_s", "weld.speed",
                   "is the file in metres", "more than 20 m", "is not finite", "expect_stop",
                   "allowed then while the start error decays"):
        assert phrase in doc, phrase


# --- 7: a NaN or an infinity in an output stops the run, naming the FMU and the variable ----------------
NAN_SENSOR = '''
        self.x_R, self.y_R, self.phi_R = self.x0 + self.s_R * c, self.y0 + self.s_R * s, self.phi0
        if self.time > 1.0 - 1e-9:
            self.phi_R = float("nan")      # and with it e_3: a consumer that does not check would take it
'''


@pytest.fixture(scope="module")
def nan_sensor(tmp_path_factory):
    from pythonfmu import FmuBuilder
    here = Path(__file__).resolve().parent / "replacements"
    text = (here / "plain_sensor.py").read_text()
    old = "        self.x_R, self.y_R, self.phi_R = self.x0 + self.s_R * c, self.y0 + self.s_R * s, self.phi0\n"
    assert old in text
    src = tmp_path_factory.mktemp("nan_src") / "nan_sensor.py"
    src.write_text(text.replace(old, NAN_SENSOR.lstrip("\n")).replace("class PlainSensor", "class NanSensor"))
    dest = tmp_path_factory.mktemp("nan_fmu")
    FmuBuilder.build_FMU(src, dest=dest)       # plain pythonfmu, as a replacement of someone else's
    return dest / "NanSensor.fmu"


@pytest.mark.slow
@pytest.mark.parametrize("path", [[], ["--fmi-c"]], ids=["in-process", "C interface"])
def test_a_nan_output_stops_the_run_naming_the_fmu_and_the_variable(nan_sensor, tmp_path, capsys, fmu_dir, path):
    out = tmp_path / "o"
    rc = main(["run", "--fmu", f"sensor={nan_sensor}", "--stop", "3", "--out", str(out), "--fmu-dir", str(fmu_dir),
               *path])
    cap = capsys.readouterr()
    assert rc == 1 and "Traceback" not in cap.err + cap.out
    errors = [ln for ln in cap.err.splitlines() if ln.startswith("error:")]
    assert len(errors) == 1 and "sensor failed at t = 1 s (output e_3 = nan is not finite)" in errors[0], cap.err
    summary = json.loads((out / "summary.json").read_text())
    assert not summary["completed"] and summary["stopped"]["instance"] == "sensor"
    assert not summary["verdict"]["passed"]
    df = pd.read_csv(out / "results.csv")
    assert len(df) > 50 and df["sensor.phi_R"].notna().all() and df["sensor.e_3"].notna().all()  # no NaN kept


def test_the_output_block_check_names_the_first_non_finite_output():
    import ctypes

    import numpy as np

    from weldcosim.running import NonFiniteOutput, OutputBlock, RunningFMU

    class Unit(RunningFMU):
        def __init__(self, name, names):         # the buffers only, no FMU
            self.name, self.real_out, self.out_n = name, names, len(names)
            self.out_vals = (ctypes.c_double * self.out_n)()
            self.out_np = np.ctypeslib.as_array(self.out_vals)

    a, b = Unit("plant", ["x_E", "y_E"]), Unit("sensor", ["e_1", "e_2", "e_3"])
    block = OutputBlock([a, b])
    block.check()
    b.out_vals[2] = float("inf")               # written as fmi2GetReal writes: into the unit's buffer
    assert b.out_np[2] == np.inf and block.values[4] == np.inf
    with pytest.raises(NonFiniteOutput, match=r"output e_3 = inf is not finite") as exc:
        block.check()
    assert exc.value.unit is b and exc.value.variable == "e_3"


# --- 10: the sweep declares the runs that are expected to stop -----------------------------------------
def test_the_step_study_declares_its_stability_limit_runs(tmp_path):
    from weldcosim.scenario import ScenarioError
    from weldcosim.scenario import SCENARIO_DIR
    from weldcosim.sweep import load_sweep
    sweep = load_sweep(SCENARIO_DIR / "sweeps" / "step_study.toml")
    assert sweep.expect_stop == {"key": "run.step", "above": 0.25}
    assert sweep.stop_expected({"run.step": 0.3}) and not sweep.stop_expected({"run.step": 0.25})
    p = tmp_path / "sw.toml"
    p.write_text('base = "x.toml"\n[grid]\n"run.step" = [0.01, 0.1]\n[expect_stop]\nkey = "run.stop"\nabove = 1\n')
    with pytest.raises(ScenarioError, match=r"sw\.toml: expect_stop\.key: expected one of the keys that vary "
                                            r"\(run\.step\), found 'run\.stop'"):
        load_sweep(p)


def test_a_sweep_with_expected_stops_exits_0_and_says_so(tmp_path, capsys, fmu_dir):
    from weldcosim.scenario import SCENARIO_DIR
    sw = tmp_path / "sw.toml"
    # the paper's sampled law (step_exact off: docs/model.md §8.8) loses the seam at H = 0.5 s
    sw.write_text(f'base = "{SCENARIO_DIR / "paper_case2.toml"}"\nset = {{ "run.stop" = 4.0, '
                  '"components.manipulator_controller.parameters.step_exact" = false }\n'
                  '[grid]\n"run.step" = [0.01, 0.5]\n[expect_stop]\nkey = "run.step"\nabove = 0.25\n')
    rc = main(["sweep", str(sw), "--out", str(tmp_path / "o"), "--workers", "1", "--fmu-dir", str(fmu_dir)])
    cap = capsys.readouterr()
    assert rc == 0, cap.err
    assert "run 001: stopped (expected: run.step > 0.25): sensor failed" in cap.err
    assert "2 runs, 1 not completed (1 of them stopped as [expect_stop] declares)" in cap.out


# --- 15: an FMU that stops on its own says why, with the status that ends a host's run --------------------
@pytest.mark.slow
@pytest.mark.parametrize("logging", [False, True], ids=["fmpy's default", "--debug-logging"])
def test_fmpy_simulate_ends_at_the_refused_step_and_says_why(fmu_dir, tmp_path, logging):
    # the sensor alone, its torch held at the start: R walks away and the seam is lost at 5.98 s
    import os

    from weldcosim.contract import STOP_TO_STDERR_ENV
    out = tmp_path / "x.csv"
    env = {k: v for k, v in os.environ.items() if k != STOP_TO_STDERR_ENV}     # a host that is not ours
    r = subprocess.run([sys.executable, "-c", "from fmpy.cli import main; main()", "simulate",
                        str(fmu_dir / "Sensor.fmu"), "--stop-time", "20", "--output-file", str(out)]
                       + (["--debug-logging"] if logging else []), capture_output=True, text=True, timeout=300,
                       env=env)
    why = "t = 5.98 s: seam lost: the torch is 50.1 mm from the reference point"
    # at fmpy's default log level the FMU's stderr line says why; with logging on, fmpy prints the log too
    assert f"sensor [DISCARD]: {why}" in r.stderr or f"[DISCARD]: {why}" in r.stderr, r.stderr
    assert (f"[DISCARD] {why}" in r.stdout) == logging, r.stdout
    rows = pd.read_csv(out)
    assert rows["time"].iloc[-1] == pytest.approx(5.96)      # fmi2Discard + fmi2Terminated: the host stops there


def test_our_master_shows_the_reason_once(tmp_path, capfd, fmu_dir):
    """In our master the FMUs leave stderr alone: the run's own message says why it stopped."""
    from weldcosim.contract import STOP_TO_STDERR_ENV
    s = tmp_path / "s.toml"
    s.write_text(BASE + "[[events]]\nat = 1.0\ninput = 'sensor.y_E'\naction = 'bias'\nvalue = 0.06\n")
    rc = main(["run", str(s), "--stop", "3", "--out", str(tmp_path / "o"), "--fmu-dir", str(fmu_dir)])
    err = capfd.readouterr().err
    assert rc == 1 and "seam lost" in err, err
    assert "[DISCARD]:" not in err and os.environ.get(STOP_TO_STDERR_ENV) == "0"


# --- 14: check-fmu finds the real mistakes --------------------------------------------------------------
def test_check_fmu_finds_an_edited_copy_under_the_builtin_module_name(tmp_path, fmu_dir):
    import zipfile

    from weldcosim.build import built_module
    from weldcosim.checkfmu import check_fmu
    src = fmu_dir / "PlatformController.fmu"
    module = built_module(src)
    dest = tmp_path / "Edited.fmu"
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dest, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item)
            if item.filename == f"resources/{module}.py":
                data += b"\n# edited: 10 % faster platform commands would go here\n"
            zout.writestr(item.filename, data)
    report = check_fmu("platform_controller", dest, fmu_dir, closed_loop_s=0)
    errors = [f.message for f in report.findings if f.level == "error"]
    assert any(f"its Python module '{module}' is also the one of the built-in platform_controller FMU, with other "
               f"code (module source sha256" in e for e in errors), errors
    same = check_fmu("platform_controller", src, fmu_dir, closed_loop_s=0)       # the built-in itself
    assert same.ok and any("with the same code" in f.message for f in same.findings)


def test_check_fmu_takes_a_scenario_and_explains_a_refused_step(tmp_path, fmu_dir):
    from weldcosim import scenario as sc
    from weldcosim.checkfmu import check_fmu
    p = tmp_path / "s.toml"
    p.write_text(BASE + "[components.sensor.parameters]\nrange_max = 0.001\n")
    report = check_fmu("sensor", fmu_dir / "Sensor.fmu", fmu_dir, closed_loop_s=0, scenario=sc.load(p))
    errors = [f.message for f in report.findings if f.level == "error"]
    assert len(errors) == 1 and "fmi2DoStep" in errors[0] and "the FMU says: t = " in errors[0] \
        and "seam lost" in errors[0], errors
    p.write_text(BASE)
    assert check_fmu("sensor", fmu_dir / "Sensor.fmu", fmu_dir, closed_loop_s=1.0, scenario=sc.load(p)).ok


def test_set_with_an_empty_value_removes_a_key():
    from weldcosim.scenario.overrides import parse_set
    assert parse_set("components.platform_controller.parameters.mode=") == (
        "components.platform_controller.parameters.mode", None)
    assert parse_set("run.step=0.001") == ("run.step", 0.001)


@pytest.mark.slow
def test_a_replacement_without_a_parameter_the_scenario_sets(nan_sensor, tmp_path, capsys, fmu_dir):
    s = tmp_path / "s.toml"
    s.write_text(BASE + "[components.sensor.parameters]\nrange_max = 0.05\n")
    argv = ["run", str(s), "--fmu", f"sensor={nan_sensor}", "--stop", "2", "--out", str(tmp_path / "o"),
            "--fmu-dir", str(fmu_dir)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "components.sensor.parameters.range_max: NanSensor.fmu has no parameter 'range_max', which the scenario " \
           "sets; remove the key from the scenario, or for one run with --set components.sensor.parameters." \
           "range_max= (an empty value removes a key)" in err, err
    assert not (tmp_path / "o" / "results.csv").exists()
    # removed for this run: it runs (and stops early: this sensor's own straight seam is not the scenario's)
    assert main(argv + ["--set", "components.sensor.parameters.range_max="]) == 1
    err = capsys.readouterr().err
    assert "has no parameter" not in err and "stopped early" in err


def test_check_fmu_refuses_initial_unknowns_the_contract_leaves_out(tmp_path, fmu_dir):
    import xml.etree.ElementTree as ET
    import zipfile

    from weldcosim.checkfmu import check_fmu
    src = fmu_dir / "PlatformController.fmu"
    dest = tmp_path / "AsTheOldDocsSaid.fmu"
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dest, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item)
            if item.filename == "modelDescription.xml":
                root = ET.fromstring(data)
                index = {sv.get("name"): i for i, sv in enumerate(root.find("ModelVariables"), start=1)}
                for u in root.find("ModelStructure/InitialUnknowns"):
                    if u.get("index") == str(index["omega_rW"]):
                        deps = sorted(set(map(int, u.get("dependencies").split())) | {index["dtheta_1"],
                                                                                        index["dtheta_2"]})
                        u.set("dependencies", " ".join(map(str, deps)))
                        u.set("dependenciesKind", " ".join("dependent" for _ in deps))
                data = ET.tostring(root, encoding="utf-8", xml_declaration=True)
            zout.writestr(item.filename, data)
    report = check_fmu("platform_controller", dest, fmu_dir, closed_loop_s=0)
    errors = [f.message for f in report.findings if f.level == "error"]
    assert any(e.startswith("output omega_rW lists input(s) dtheta_1, dtheta_2 in its InitialUnknowns, which the "
                            "contract leaves out") for e in errors), errors


# --- 10: the summary's late figures need a late window, and an unsettled run says so ---------------------
def test_the_summary_says_nothing_late_from_one_sample_and_says_not_settled():
    import numpy as np

    from weldcosim.results import format_summary, settled, summarize
    t = np.linspace(0.0, 10.0, 1001)                   # --stop 10: one sample at 10 s
    d = 0.001 * np.exp(-t)
    df = pd.DataFrame({"time": t, "sensor.x_R": d, "sensor.y_R": 0 * t, "plant.x_E": 0 * t, "plant.y_E": 0 * t})
    s = summarize(df)
    assert s["distance_R_E_after_10s_m"] is None and s["distance_R_E_settled"] is None
    text = format_summary("x", s)
    assert "after 10 s" not in text and "settled" not in text
    t = np.linspace(0.0, 30.0, 3001)                   # still growing at the end: never within the band
    st = settled(t, 1e-4 * t)
    assert st["settling_time_s"] is None
    line = format_summary("x", {"distance_R_E_m": {}, "distance_R_E_settled": st})
    assert "from never on" not in line and "|R-E| not settled: the median after 10 s is 2.000" in line


# --- 9: the path figure marks a wheel across the seam on the platform's own side --------------------------
@pytest.mark.parametrize("side, marked", [("left", False), ("right", True)])
def test_the_path_figure_marks_crossings_on_the_platforms_side(tmp_path, monkeypatch, side, marked):
    import matplotlib.axes
    import numpy as np

    from weldcosim import plots
    from weldcosim.laws.seam import Seam
    from weldcosim.results import ReportContext
    t = np.linspace(0.0, 20.0, 201)
    df = pd.DataFrame({"time": t, "plant.x_P": 0.01 * t, "plant.y_P": 0 * t + 0.2, "plant.phi_P": 0 * t,
                       "plant.x_E": 0.01 * t, "plant.y_E": 0 * t, "sensor.x_R": 0.01 * t, "sensor.y_R": 0 * t})
    labels = []
    real = matplotlib.axes.Axes.plot

    def spy(self, *a, **k):
        labels.append(k.get("label"))
        return real(self, *a, **k)
    monkeypatch.setattr(matplotlib.axes.Axes, "plot", spy)
    seam = Seam({"x0": 0.0, "y0": 0.0, "phi0": 0.0, "segments": [{"type": "line", "length": 0.3}]})
    plots.path_figure(df, tmp_path / "path.png", "c", "t", ReportContext(seam=seam, b=0.105, side=side), None)
    assert ("wheel across the seam" in labels) is marked


def test_no_fixed_point_names_the_input_that_keeps_moving_and_its_source():
    from types import SimpleNamespace

    from weldcosim.schemes import Jacobi
    from weldcosim.system import Connection, MasterError

    class Unit:        # y = 1 - 2 u: iterated with its partner, a loop with no fixed point
        def __init__(self, name, src_name):
            self.name = name
            self.inst = SimpleNamespace(parameters={}, variables={"u": SimpleNamespace(start=0.0)})
            self.in_conns = [Connection(src_name, "y", name, "u")]
            self.in_vals, self.in_n, self.out_vals = [0.0], 1, [0.0]

        def push(self):
            self.out_vals = [1.0 - 2.0 * self.in_vals[0]]

        def pull(self):
            pass

    a, b = Unit("platform_controller", "manipulator_controller"), Unit("manipulator_controller",
                                                                       "platform_controller")
    a.in_src, b.in_src = [(b, 0, False)], [(a, 0, False)]
    with pytest.raises(MasterError, match=r"most input (platform_controller|manipulator_controller)\.u \(from "
                                          r"(manipulator_controller|platform_controller)\.y\); the initialization "
                                          r"has no fixed point"):
        Jacobi().initialize([a, b])
