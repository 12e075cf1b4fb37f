"""FMI 3.0: the same components built with pythonfmu3, valid, run by our master through fmpy's
FMI 3.0 interface with the FMI 2.0 results, checked by check-fmu, and exported in an SSP that ecos
runs (libcosimpy 0.0.6 refuses FMI 3.0).  The hosts run in subprocesses (tests/host_run.py)."""
import json
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu as fmpy_validate

from weldcosim import contract, scenario
from weldcosim.build import build_all, built_module, fmi_dir, rewrite_imports, shipped_components
from weldcosim.checkfmu import check_fmu
from weldcosim.cli import main
from weldcosim.export import export_system
from weldcosim.export.ssp import write_ssp
from weldcosim.export.standards import validate_fmu as schema_problems
from weldcosim.master import Master, Observer
from weldcosim.paths import COMPONENTS_DIR, PACKAGE_DIR
from weldcosim.running3 import RunningFMU3
from weldcosim.runner import run_scenario
from weldcosim.system import Instance

HOST_RUN = Path(__file__).with_name("host_run.py")
COMPARED = ["plant.x_E", "plant.y_E", "sensor.e_1", "sensor.e_2", "sensor.e_3"]


@pytest.fixture(scope="module")
def fmu3_dir(fmu_dir):
    build_all(fmu_dir, log=None, fmi=3)
    return fmi_dir(fmu_dir, 3)


class Kinds(Observer):
    """Which kind of unit drives each instance."""

    def prepare(self, execution):
        self.kinds = {u.name: type(u) for u in execution.units}


@pytest.mark.parametrize("component", list(shipped_components()))
def test_every_fmi3_fmu_is_valid_and_declares_the_contract(fmu_dir, fmu3_dir, component):
    role = shipped_components()[component]
    path = next(p for p in fmu3_dir.glob("*.fmu") if built_module(p).startswith(f"wcs_{component}_"))
    assert fmpy_validate(str(path)) == []
    assert schema_problems(path) == []                  # the FMI 3.0 schema (weldcosim.export.standards)
    md = read_model_description(str(path))
    assert md.fmiVersion == "3.0" and md.generationTool.startswith("PythonFMU3 ")
    cs = md.coSimulation
    assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate and not cs.needsExecutionTool
    assert [u.name for u in md.unitDefinitions] == list(contract.UNITS)
    fmi3 = {v.name: v for v in md.modelVariables}
    assert fmi3["time"].causality == "independent"
    inst = Instance(role, path)
    assert inst.fmi_version == 3
    for v in contract.ROLES[role].variables:
        if v.causality != "parameter":
            got = inst.variables[v.name]
            assert (got.causality, got.type, got.unit) == (v.causality, v.type, v.unit), v.name
        if v.causality == "output":
            assert inst.feedthrough[v.name] == set(v.depends), v.name       # ModelStructure/Output
    # the FMI 2.0 build of the same code: the same variables, units, causalities and start values
    fmi2 = Instance(role, fmu_dir / path.name)
    assert fmi2.fmi_version == 2
    assert [(v.name, v.causality, v.type, v.unit, v.start) for v in fmi2.md.modelVariables] == \
        [(v.name, v.causality, v.type, v.unit, v.start) for v in inst.md.modelVariables if v.name != "time"]
    for v in inst.md.modelVariables:
        if v.name != "time":
            assert v.variability == (fmi2.variables[v.name].variability if v.causality == "parameter"      # fixed, tunable
                                     else "continuous" if v.type == "Real" else "discrete"), v.name
    assert fmi2.feedthrough == inst.feedthrough
    assert {u.variable.name for u in md.initialUnknowns} == {v.name for v in contract.ROLES[role]
                                                             .by_causality("output")}


def test_fmi3_fmus_carry_the_same_component_code_with_the_fmi3_glue(fmu3_dir):
    path = fmu3_dir / "Plant.fmu"
    package = built_module(path).removesuffix("_fmu")
    with zipfile.ZipFile(path) as z:
        component = z.read(f"resources/{package}/component.py").decode()
        glue = z.read(f"resources/{package}/fmu.py")
        slave = z.read(f"resources/{package}_fmu.py").decode()
    assert component == rewrite_imports(COMPONENTS_DIR / "plant.py", package)
    assert glue == (PACKAGE_DIR / "fmu3.py").read_bytes()
    assert "class Plant(_Component, Fmi3Slave):" in slave          # how pythonfmu3 finds the class


@pytest.mark.parametrize("case,stop", [("paper_case1", 5.0), ("paper_case2", 10.0)])
def test_fmi3_runs_equal_the_fmi2_run(fmu_dir, fmu3_dir, case, stop):
    s = scenario.load(scenario.SCENARIO_DIR / f"{case}.toml").with_overrides({"run.stop": stop})
    runs, kinds = {}, {}
    for fmi in (2, 3):
        k = Kinds()
        r = run_scenario(s, None, fmu_dir=fmu_dir, figures=False, observers=[k], log=lambda *a: None, fmi=fmi)
        assert r.completed, r.run.reason
        runs[fmi], kinds[fmi] = r.data, k.kinds
    assert set(kinds[3].values()) == {RunningFMU3} and RunningFMU3 not in kinds[2].values()
    a, b = runs[2], runs[3]
    assert len(a) == len(b) > 100
    assert np.array_equal(a["time"], b["time"])
    diff = (a[COMPARED] - b[COMPARED]).abs().to_numpy().max()
    assert diff <= 1e-12, diff
    assert (a["plant.x_E"].iloc[-1] - a["plant.x_E"].iloc[0]) > 0.02       # the torch moved: not a trivial run


@pytest.mark.parametrize("component", ["roller_sensor", "kanayama_controller"])
def test_check_fmu_checks_fmi3_replacements_as_fmi2_ones(fmu_dir, tmp_path, component, capsys):
    role = shipped_components()[component]
    assert main(["build-component", str(COMPONENTS_DIR / f"{component}.py"), "--fmi", "3",
                 "-o", str(tmp_path)]) == 0
    built = next((tmp_path / "fmi3").glob("*.fmu"))
    assert read_model_description(str(built)).fmiVersion == "3.0"
    report3 = check_fmu(role, built, fmu_dir=fmu_dir)
    assert report3.ok, report3.format()
    checks3 = {f.check for f in report3.findings}
    assert {"contract", "fmu-state", "dependencies", "closed-loop"} <= checks3
    report2 = check_fmu(role, fmu_dir / built.name, fmu_dir=fmu_dir)
    # the same findings, but "modules": whether the FMI 2.0 build's module is already loaded in this
    # process (from an extraction an earlier test removed: a warning) depends on the tests run before
    same = [(f.level, f.check) for f in report3.findings if f.check != "modules"]
    assert same == [(f.level, f.check) for f in report2.findings if f.check != "modules"]
    assert [f.level for f in report3.findings if f.check == "modules"] == ["ok"]


def test_check_fmu_finds_a_broken_fmi3_contract(fmu3_dir, fmu_dir):
    # the FMI 3.0 sensor offered as the plant: causalities and names do not fit
    report = check_fmu("plant", fmu3_dir / "Sensor.fmu", fmu_dir=fmu_dir, closed_loop_s=0)
    assert not report.ok and any(f.check == "contract" and f.level == "error" for f in report.findings)


def test_build_fmi3_goes_to_its_own_folder(tmp_path, capsys):
    assert main(["build", "--fmi", "3", "--fmu-dir", str(tmp_path)]) == 0
    names = sorted(p.name for p in (tmp_path / "fmi3").glob("*.fmu"))
    assert len(names) == len(shipped_components()) and not list(tmp_path.glob("*.fmu"))
    capsys.readouterr()
    # build_fmus.py: up to date, nothing rebuilt, and every one valid (fmpy validate)
    sys.path.insert(0, str(PACKAGE_DIR.parent))
    try:
        import build_fmus
    finally:
        sys.path.remove(str(PACKAGE_DIR.parent))
    assert build_fmus.main(["--fmu-dir", str(tmp_path), "--fmi", "3", "--check"]) == 0
    out = capsys.readouterr().out
    assert "built " not in out and out.count("up to date") == len(names) and out.count("valid ") == len(names)


def test_an_fmi3_ssp_runs_in_our_master_like_the_fmi2_one(fmu_dir, fmu3_dir, tmp_path):
    s = scenario.load(scenario.SCENARIO_DIR / "paper_case1.toml").with_overrides({"run.stop": 2.0})
    path = write_ssp(export_system(s, fmu_dir, fmi=3), tmp_path / "case1_fmi3.ssp")
    with zipfile.ZipFile(path) as z:
        fmus = [n for n in z.namelist() if n.endswith(".fmu")]
        for n in fmus:
            z.extract(n, tmp_path)
            assert read_model_description(str(tmp_path / n)).fmiVersion == "3.0"
    out = tmp_path / "run"
    assert main(["run", str(path), "--out", str(out)]) in (0, 3)
    got = pd.read_csv(out / "results.csv")
    ours = run_scenario(s, None, fmu_dir=fmu_dir, figures=False, log=lambda *a: None).data
    assert len(got) == len(ours) and np.abs(got["plant.x_E"] - ours["plant.x_E"]).max() <= 1e-12


def test_run_refuses_fmi3_for_an_ssp(tmp_path, capsys):
    assert main(["run", str(tmp_path / "x.ssp"), "--fmi", "3"]) == 2
    assert "an SSP archive runs the FMUs it holds" in capsys.readouterr().err


@pytest.fixture(scope="module")
def case1_fmi3_ssp(fmu_dir, fmu3_dir, tmp_path_factory):
    s = scenario.load(scenario.SCENARIO_DIR / "paper_case1.toml").with_overrides({"run.step": 0.001,
                                                                                 "run.stop": 3.0})
    ours = Master(s.system(fmu_dir), 0.001, scheme="jacobi", output_interval=0.5).run(3.0).raise_for_status().data
    return write_ssp(export_system(s, fmu_dir, fmi=3), tmp_path_factory.mktemp("ssp3") / "case1.ssp"), ours


def _host(host, path):
    return subprocess.run([sys.executable, str(HOST_RUN), host, str(path), "0.001", "3.0", "0.5"],
                          capture_output=True, text=True, timeout=300)


@pytest.mark.slow
def test_ecos_runs_the_fmi3_ssp_like_our_jacobi_master(case1_fmi3_ssp):
    from test_hosts import require_ecos
    require_ecos()
    path, ours = case1_fmi3_ssp
    run = _host("ecos", path)
    assert run.returncode == 0, run.stderr[-2000:]
    got = json.loads(next(line[7:] for line in run.stdout.splitlines() if line.startswith("RESULT ")))
    rows = np.array(got["rows"])
    cols = ["plant.x_E", "plant.y_E", "sensor.x_R", "sensor.y_R"]
    ref = ours.set_index(ours["time"].round(9)).loc[np.round(rows[:, 0], 9), cols].to_numpy()
    assert len(rows) == 6 and np.abs(rows[:, 1:] - ref).max() <= 1e-9


@pytest.mark.slow
def test_libcosim_refuses_the_fmi3_ssp(case1_fmi3_ssp):
    # libcosimpy 0.0.6 (libcosim) loads FMI 1.0 and 2.0 only: docs/hosts.md says so; this notices a change
    path, _ = case1_fmi3_ssp
    probe = ("import sys\nfrom libcosimpy.CosimExecution import CosimExecution\n"
             "from libcosimpy._internal import get_last_error_message\n"
             "try:\n    CosimExecution.from_ssp_file(sys.argv[1], step_size=1000000)\n"
             "except AssertionError:\n    print('REFUSED', get_last_error_message())\n")
    run = subprocess.run([sys.executable, "-c", probe, str(path)], capture_output=True, text=True, timeout=300)
    assert "REFUSED" in run.stdout and "Unsupported FMI version" in run.stdout, (run.stdout[-500:],
                                                                                 run.stderr[-500:])


def test_an_fmi3_run_resumes_from_its_checkpoint_bit_for_bit(fmu_dir, fmu3_dir, tmp_path):
    # the FMI 3.0 FMU state, serialized and restored (fmi3SerializeFMUState, fmi3SetFMUState)
    from weldcosim.resume import resume
    s = scenario.load(scenario.SCENARIO_DIR / "paper_case1.toml").with_overrides({"run.stop": 2.0})
    whole = run_scenario(s, tmp_path / "a", fmu_dir=fmu_dir, figures=False, log=lambda *a: None,
                         checkpoint_every=1.0, fmi=3)
    assert whole.completed
    again = resume(tmp_path / "a" / "checkpoint.wcp", tmp_path / "b", fmu_dir, figures=False)
    assert again.completed
    a, b = pd.read_csv(tmp_path / "a" / "results.csv"), pd.read_csv(tmp_path / "b" / "results.csv")
    assert len(a) == len(b) == 201 and (a - b).abs().to_numpy().max() == 0.0


@pytest.mark.slow
def test_ecos_command_line_runs_the_fmi3_ssp_with_the_preload(case1_fmi3_ssp, tmp_path):
    import csv
    import os

    from test_hosts import _ecos_cli, require_ecos
    from weldcosim.doctor import host_environment
    require_ecos()
    path, ours = case1_fmi3_ssp
    env = {**os.environ, **host_environment()}         # libpython preloaded, as for FMI 2.0
    run = subprocess.run([str(_ecos_cli(tmp_path)), "simulate", "--path", str(path), "--stepSize", "0.001",
                          "--stopTime", "3.0", "--parameterSet", "initialValues", "-l", "warn"],
                         cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, (run.stdout + run.stderr)[-2000:]
    assert "Loading FMI version 3" in run.stdout + run.stderr
    rows = list(csv.reader(next(tmp_path.glob("*.csv")).open()))
    head = [h.strip() for h in rows[0]]
    cut = next(i for i, h in enumerate(head) if h.endswith("[STR]"))     # String columns hold commas
    last = dict(zip(head[:cut], (c.strip() for c in rows[-1][:cut])))
    assert float(last["time"]) == pytest.approx(3.0)
    for col, mine in (("sensor::x_E[REAL]", "plant.x_E"), ("sensor::y_E[REAL]", "plant.y_E"),
                      ("sensor::x_R[REAL]", "sensor.x_R")):
        assert float(last[col]) == pytest.approx(ours[mine].iloc[-1], abs=1e-6), col    # 6 decimals


def test_a_bad_parameter_in_an_fmi3_fmu_names_the_parameter_and_the_fmi3_call(fmu3_dir):
    s = scenario.load(scenario.SCENARIO_DIR / "paper_case1.toml")
    system = s.system(fmu3_dir)
    system.instances["sensor"].parameters["range_max"] = -1.0     # past the scenario's own check
    r = Master(system, 0.001).run(0.01)
    assert not r.completed and r.instance == "sensor"
    assert "fmi3" in r.reason and "range_max = -1.0: expected a finite value > 0" in r.reason, r.reason
