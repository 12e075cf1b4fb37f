"""FMI Cross-Check folders (weldcosim export --format cross-check): the rules' layout and size
limits, fmpy's cross-check validation passes on them, and each FMU replayed by fmpy from its
_in.csv reproduces its _ref.csv.  The replays run in subprocesses."""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from weldcosim import __version__, contract, scenario
from weldcosim.cli import main
from weldcosim.export import export_system
from weldcosim.export.crosscheck import MAX_CSV_BYTES, SYSTEM_MODEL, model_dir, write_cross_check
from weldcosim.system import MasterError

H = 0.005
MODELS = [r.model_name for r in contract.ROLES.values()] + [SYSTEM_MODEL]

REPLAY = """
import json, sys
from pathlib import Path
import numpy as np
from fmpy import simulate_fmu
from fmpy.util import read_csv, read_ref_opt_file
d = Path(sys.argv[1]); m = d.name
opt = read_ref_opt_file(str(d / f"{m}_ref.opt"))
inp = read_csv(str(d / f"{m}_in.csv")) if (d / f"{m}_in.csv").exists() else None
ref = read_csv(str(d / f"{m}_ref.csv"))
# as an importer reads the folder: the step and times of _ref.opt, the inputs of _in.csv
r = simulate_fmu(str(d / f"{m}.fmu"), start_time=opt["StartTime"], stop_time=opt["StopTime"],
                 output_interval=opt["StepSize"], input=inp)
idx = np.searchsorted(np.round(r["time"], 9), np.round(ref["time"], 9))
diff = {n: float(np.abs(r[n][idx].astype(float) - ref[n].astype(float)).max()) for n in ref.dtype.names[1:]}
print("RESULT " + json.dumps({"rows": len(ref), "last": float(r["time"][-1]), "diff": diff}), flush=True)
"""


@pytest.fixture(scope="module")
def folders(fmu_dir, tmp_path_factory):
    s = scenario.load(scenario.SCENARIO_DIR / "paper_case2.toml").with_overrides({"run.step": H})
    out = tmp_path_factory.mktemp("xc")
    return out, write_cross_check(export_system(s, fmu_dir), out)


def test_the_layout_and_the_size_limits(folders):
    out, written = folders
    assert written == [model_dir(out, m, __version__) for m in MODELS]
    for d in written:
        m = d.name
        assert d.relative_to(out).parts == ("fmus", "2.0", "cs", "linux64", "weldcosim", __version__, m)
        expected = {f"{m}.fmu", f"{m}_ref.csv", f"{m}_ref.opt", "ReadMe.md"} | \
            (set() if m == SYSTEM_MODEL else {f"{m}_in.csv"})
        assert {f.name for f in d.iterdir()} == expected
        from fmpy import read_model_description
        md = read_model_description(str(d / f"{m}.fmu"))
        causality = {v.name: v.causality for v in md.modelVariables}
        for csv in d.glob("*.csv"):
            assert csv.stat().st_size <= MAX_CSV_BYTES, csv
            names = [n.strip('"') for n in csv.read_text().splitlines()[0].split(",")]
            assert names[0] == "time" and set(names[1:]) <= set(causality), csv   # the modelDescription's names
            kind = "input" if csv.name.endswith("_in.csv") else "output"
            assert {causality[n] for n in names[1:]} == {kind}, csv
            if m != SYSTEM_MODEL:                     # every input fed, every output referenced
                assert len(names) - 1 == sum(c == kind for c in causality.values()), csv
    # the Case 2 controller's CSVs are the largest: the stop time is cut where they would pass 1 MB
    opt = (written[0] / f"{written[0].name}_ref.opt").read_text()
    assert "StepSize, 0.005" in opt and "RelTol" in opt


def test_fmpy_cross_check_validation_passes(folders):
    from fmpy.cross_check.validate_vendor_repo import validate_repo
    fmus, results, problems = validate_repo(str(folders[0]))
    assert (fmus, problems) == (len(MODELS), [])


def test_the_validation_sees_a_broken_folder(folders, tmp_path):
    import shutil
    from fmpy.cross_check.validate_vendor_repo import validate_repo
    shutil.copytree(folders[0], tmp_path / "x")
    d = model_dir(tmp_path / "x", "Sensor", __version__)
    ref = d / "Sensor_ref.csv"
    ref.write_text(ref.read_text().replace('"e_1"', '"e_one"', 1))
    _, _, problems = validate_repo(str(tmp_path / "x"))
    assert len(problems) == 1 and "e_one" in problems[0]


@pytest.mark.slow
@pytest.mark.parametrize("model", MODELS)
def test_each_fmu_replayed_from_its_inputs_reproduces_its_reference(folders, model):
    d = model_dir(folders[0], model, __version__)
    run = subprocess.run([sys.executable, "-c", REPLAY, str(d)], capture_output=True, text=True, timeout=600)
    got = json.loads(next(line[7:] for line in run.stdout.splitlines() if line.startswith("RESULT ")))
    assert run.returncode == 0, run.stderr[-2000:]
    stop = float(next(line for line in (d / f"{model}_ref.opt").read_text().splitlines()
                      if line.startswith("StopTime")).split(",")[1])
    assert got["last"] == pytest.approx(stop)
    # inputs held over each step as in the closed loop: the same outputs to round-off
    assert max(got["diff"].values()) <= 1e-12, got["diff"]


def test_cli_writes_the_folders_and_refuses_a_stop_that_does_not_fit(tmp_path, capsys):
    case1 = str(scenario.SCENARIO_DIR / "paper_case1.toml")
    assert main(["export", case1, "--format", "cross-check", "-o", str(tmp_path / "xc"), "--step", "0.01",
                 "--stop", "2"]) == 0
    out = capsys.readouterr().out
    # a folder for each role's FMU and one for the system (SYSTEM_MODEL)
    assert f"{len(contract.ROLES) + 1} cross-check folders, H = 0.01 s, stop 2 s" in out
    assert main(["export", case1, "--format", "cross-check", "-o", str(tmp_path / "xc2"), "--step", "0.001",
                 "--stop", "60"]) == 2
    err = capsys.readouterr().err
    assert "cross-check CSVs pass 1 MB after t = " in err and "--stop" in err


def test_a_reference_run_that_stops_is_named(fmu_dir, tmp_path):
    # the paper's sampled law (step_exact off) loses the seam at H = 0.5 s: no folder from a broken run
    s = scenario.load(scenario.SCENARIO_DIR / "paper_case2.toml").with_overrides(
        {"run.step": 0.5, "run.stop": 4.0, "components.manipulator_controller.parameters.step_exact": False})
    with pytest.raises(MasterError, match="the reference run of paper_case2 stopped early"):
        write_cross_check(export_system(s, fmu_dir), tmp_path / "xc")
    assert not (tmp_path / "xc").exists()
