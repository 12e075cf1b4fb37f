"""The whole closed loop as one FMI 2.0 co-simulation FMU (weldcosim export --format fmu, built
by fmu-manipulation-toolbox's container): valid FMI, the plotted signals and the tunables
exposed, every scenario parameter applied (Case 1, Case 2 and circle_standoff agree
with our Jacobi run to <= 1e-9 m at H = 1 ms), and the same FMU run unchanged in fmpy (Python
API and command line), libcosim, ecos (Python API and command line, with the preload) and our
own master.  Hosts run in subprocesses (tests/host_run.py)."""
import csv
import json
import os
import shutil
import stat
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from weldcosim import contract, scenario
from weldcosim.cli import main
from weldcosim.doctor import host_environment
from weldcosim.export import export_system
from weldcosim.export.container import OUTPUTS, TUNABLES, build_container, one_component_ssp
from weldcosim.export.ssp import parameter_values
from weldcosim.export.standards import validate_fmu
from weldcosim.master import Master
from weldcosim.system import MasterError

from conftest import SetAt

H, SAMPLE = 0.001, 0.5
HOST_RUN = Path(__file__).with_name("host_run.py")
COLUMNS = ["plant.x_E", "plant.y_E", "sensor.x_R", "sensor.y_R"]


def _scenario(case, stop, told=False):
    # told: run.scheme = "jacobi", the controllers told the coupling (export --scheme jacobi, docs/model.md §8.9)
    return scenario.load(scenario.SCENARIO_DIR / f"{case}.toml").with_overrides(
        {"run.step": H, "run.stop": stop, **({"run.scheme": "jacobi"} if told else {})})


def _ours(case, stop, fmu_dir, told=False):
    return Master(_scenario(case, stop, told).system(fmu_dir), H, scheme="jacobi", output_interval=SAMPLE) \
        .run(stop).raise_for_status().data


@pytest.fixture(scope="module")
def containers(fmu_dir, tmp_path_factory):
    """``containers(case, stop)``: the container FMU of a shipped scenario, built once."""
    cache, d = {}, tmp_path_factory.mktemp("container")

    def get(case, stop, told=False):
        if (case, stop, told) not in cache:
            # not told: the API refuses such a container unless asked (check_told_jacobi)
            cache[(case, stop, told)] = build_container(export_system(_scenario(case, stop, told), fmu_dir),
                                                        d / f"{case}_{stop:g}_{told}" / "WeldingSystem.fmu",
                                                        any_coupling=not told)
        return cache[(case, stop, told)]
    return get


def _host(host, path, stop, *extra):
    run = subprocess.run([sys.executable, str(HOST_RUN), host, str(path), str(H), str(stop), str(SAMPLE), *extra],
                         capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr[-2000:]
    return json.loads(next(line[7:] for line in run.stdout.splitlines() if line.startswith("RESULT ")))


def _diff(rows, ours):
    """Largest difference [m] of the torch and reference positions at the sample times."""
    rows = np.asarray(rows)
    ref = ours.set_index(ours["time"].round(9)).loc[np.round(rows[:, 0], 9), COLUMNS].to_numpy()
    return np.abs(rows[:, 1:] - ref).max()


def test_the_container_is_valid_fmi_2_0_with_the_plotted_outputs_and_the_tunables(containers, fmu_dir):
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu as fmpy_validate
    fmu = containers("paper_case2", 1.0)
    assert fmpy_validate(str(fmu)) == []
    assert validate_fmu(fmu) == []                            # and the FMI 2.0 schema
    md = read_model_description(str(fmu))
    assert md.fmiVersion == "2.0" and md.coSimulation.modelIdentifier == "WeldingSystem"
    assert float(md.defaultExperiment.stepSize) == H and float(md.defaultExperiment.stopTime) == 1.0
    outputs = {v.name for v in md.modelVariables if v.causality == "output"}
    assert outputs == {f"{role}.{var}" for role, names in OUTPUTS.items() for var in names}
    params = {v.name: v for v in md.modelVariables if v.causality == "parameter"}
    assert set(params) == {f"{role}.{var}" for role, names in TUNABLES.items() for var in names}
    # the exposed parameters start at the values the SSP export binds (Case 2's gains, the weld speed)
    ex = export_system(_scenario("paper_case2", 1.0), fmu_dir)
    for name, v in params.items():
        inst, var = name.split(".")
        assert float(v.start) == parameter_values(ex, inst)[var][1], name
    assert not [v for v in md.modelVariables if v.causality == "input"]     # a closed loop: nothing to feed
    with zipfile.ZipFile(fmu) as z:
        names = z.namelist()
    assert "binaries/linux64/WeldingSystem.so" in names
    assert sum(n.endswith("/modelDescription.xml") for n in names) == len(contract.ROLES)   # one FMU a role


def test_fmpy_command_line_runs_it_and_case2_matches_our_jacobi(containers, fmu_dir, tmp_path):
    fmu = containers("paper_case2", 1.0)
    fmpy = Path(sys.executable).with_name("fmpy")
    out = tmp_path / "out.csv"
    run = subprocess.run([str(fmpy), "simulate", str(fmu), "--stop-time", "1", "--output-interval", str(H),
                          "--output-file", str(out)], capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, (run.stdout + run.stderr)[-2000:]
    valid = subprocess.run([str(fmpy), "validate", str(fmu)], capture_output=True, text=True, timeout=600)
    assert valid.returncode == 0 and "No problems found" in valid.stdout, valid.stdout
    with out.open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 1001
    got = [[float(r["time"])] + [float(r[c]) for c in COLUMNS] for r in rows[500::500]]
    # Case 2's mode, schedule and seam Strings and the IK start pose reach the embedded FMUs:
    # without them (Case 1's defaults) the torch would be 0.4 mm away
    assert _diff(got, _ours("paper_case2", 1.0, fmu_dir)) <= 1e-9


OUR_MASTER = """
import json, sys
from weldcosim.master import Master
from weldcosim.system import System
system = System()
system.add("welding", sys.argv[1])
d = Master(system, 0.001, output_interval=0.5).run(1.0).raise_for_status().data
cols = ["time"] + ["welding." + c for c in %r]
print("RESULT " + json.dumps(d[d["time"] > 0][cols].to_numpy().tolist()), flush=True)
""" % (COLUMNS,)


def test_our_master_runs_the_container_as_one_component(containers, fmu_dir):
    # in its own process, as every host: the container's runtime embeds the FMUs' interpreters
    run = subprocess.run([sys.executable, "-c", OUR_MASTER, str(containers("paper_case1", 1.0))],
                         capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr[-2000:]
    rows = json.loads(next(line[7:] for line in run.stdout.splitlines() if line.startswith("RESULT ")))
    assert len(rows) == 2 and _diff(rows, _ours("paper_case1", 1.0, fmu_dir)) <= 1e-9


TUNED = """
import json, sys
import numpy as np
from fmpy import simulate_fmu
kw = dict(stop_time=1.0, output_interval=0.001, output=["plant.x_E", "plant.y_E", "sensor.s_R"])
runs = [simulate_fmu(sys.argv[1], **kw), simulate_fmu(sys.argv[1], start_values={"manipulator_controller.k_1": 2.0}, **kw)]
# a change mid-run: fmpy sets the tunables before the step that starts at 0.5 s
sig = np.array([(0.0, 4.8, 0.0075), (0.5, 4.8, 0.0075), (0.5, 2.0, 0.015), (1.0, 2.0, 0.015)],
               dtype=[("time", float), ("manipulator_controller.k_1", float), ("sensor.v_weld", float)])
runs.append(simulate_fmu(sys.argv[1], input=sig, **kw))
print("RESULT " + json.dumps([[list(map(float, row)) for row in r] for r in runs]), flush=True)
"""


def test_a_tunable_is_set_at_start_and_mid_run_and_the_container_forwards_it(containers, fmu_dir):
    run = subprocess.run([sys.executable, "-c", TUNED, str(containers("paper_case1", 1.0))],
                         capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr[-2000:]
    default, start, mid = (np.array(r) for r in
                           json.loads(next(line[7:] for line in run.stdout.splitlines() if line.startswith("RESULT "))))
    assert abs(default[-1, 1] - start[-1, 1]) > 1e-6                   # the gain reached the manipulator controller
    t = default[:, 0]
    assert np.array_equal(mid[t <= 0.5], default[t <= 0.5])             # nothing changes before
    assert np.abs(mid[t > 0.6, 1:3] - default[t > 0.6, 1:3]).min() > 0.0
    assert np.diff(mid[t > 0.5, 3]) / 0.001 == pytest.approx(0.015, rel=1e-9)     # R at the new speed, no jump
    # the container forwards a tunable set between its steps to the embedded FMU before its next
    # step: our Jacobi run with the same sets before the step at 0.5 s
    sc = _scenario("paper_case1", 1.0)
    ours = Master(sc.system(fmu_dir), H, scheme="jacobi", fmi_c=True, output_interval=H).run(
        1.0, manipulators=[SetAt("manipulator_controller", "k_1", 2.0, 0.5), SetAt("sensor", "v_weld", 0.015, 0.5)]
    ).raise_for_status().data
    assert np.abs(ours[["plant.x_E", "plant.y_E", "sensor.s_R"]].to_numpy() - mid[:, 1:]).max() <= 1e-9


def test_cli_exports_one_fmu_and_refuses_a_wrong_name(tmp_path, capsys):
    case1 = str(scenario.SCENARIO_DIR / "paper_case1.toml")
    out = tmp_path / "WeldingSystem.fmu"
    assert main(["export", case1, "--format", "fmu", "-o", str(out), "--step", "0.01", "--stop", "1"]) == 0
    assert "-> " + str(out) in capsys.readouterr().out and zipfile.is_zipfile(out)
    assert main(["export", case1, "--format", "fmu", "-o", str(tmp_path / "x.zip")]) == 2
    assert "x.zip: the container is an FMU: expected a file name ending in .fmu" in capsys.readouterr().err


def test_a_string_the_container_cannot_carry_is_named(fmu_dir, tmp_path):
    ex = export_system(_scenario("paper_case1", 1.0, told=True), fmu_dir)
    ex.system.instances["platform_controller"].set_parameter("side", "left side")
    with pytest.raises(MasterError, match="platform_controller.side: the container cannot carry a String"):
        build_container(ex, tmp_path / "x.fmu")
    assert not (tmp_path / "x.fmu").exists()


@pytest.mark.slow
@pytest.mark.parametrize("case", ["paper_case1", "paper_case2", "circle_standoff"])
def test_fmpy_simulate_fmu_matches_our_jacobi(containers, fmu_dir, case):
    stop = 10.0
    got = _host("fmpy-fmu", containers(case, stop), stop)
    assert len(got["rows"]) == round(stop / SAMPLE)
    assert _diff(got["rows"], _ours(case, stop, fmu_dir)) <= 1e-9


@pytest.mark.slow
def test_fmpy_simulate_fmu_follows_our_jacobi_on_a_seam_standoff_seam(containers, fmu_dir):
    # corner_standoff, 20 s.  Exported and run with the controllers told the coupling (export --scheme
    # jacobi, as `weldcosim run --scheme jacobi` runs): one rounding step through the platform's start
    # transient.  Not told, the arm cancels the platform's twist a step late and the steering's near-switch
    # across the seam's normal (docs/model.md §6.5) closes a limit cycle at 4.5-5.4 s that amplifies
    # rounding to micrometres (docs/hosts.md, the seam_standoff table): checked to stay bounded
    stop = 20.0
    rows = np.asarray(_host("fmpy-fmu", containers("corner_standoff", stop, told=True), stop)["rows"])
    assert len(rows) == round(stop / SAMPLE)
    assert _diff(rows, _ours("corner_standoff", stop, fmu_dir, told=True)) <= 1e-12
    rows = np.asarray(_host("fmpy-fmu", containers("corner_standoff", stop), stop)["rows"])
    ours = _ours("corner_standoff", stop, fmu_dir)
    assert _diff(rows[rows[:, 0] <= 4.0], ours) <= 1e-12
    assert _diff(rows, ours) <= 1e-5
    assert _diff(rows[rows[:, 0] >= 15.0], ours) <= 1e-8


@pytest.mark.slow
@pytest.mark.parametrize("host", ["libcosim-fmu", "libcosim-ssp", "ecos"])
def test_ssp_hosts_run_the_container_as_one_component(containers, fmu_dir, host, tmp_path):
    stop = 3.0
    fmu = containers("paper_case2", stop)
    path = fmu if host == "libcosim-fmu" else one_component_ssp(fmu, tmp_path / "one.ssp", H, stop)
    got = _host(host, path, stop, "container")
    assert len(got["rows"]) == round(stop / SAMPLE)
    assert _diff(got["rows"], _ours("paper_case2", stop, fmu_dir)) <= 1e-9


@pytest.mark.slow
def test_ecos_command_line_runs_the_container_with_the_preload(containers, fmu_dir, tmp_path):
    import ecospy
    stop = 3.0
    ssp = one_component_ssp(containers("paper_case2", stop), tmp_path / "one.ssp", H, stop)
    shutil.copytree(Path(ecospy.__file__).parent / "binaries", tmp_path / "ecos-bin")
    exe = tmp_path / "ecos-bin" / "ecos"
    exe.chmod(exe.stat().st_mode | stat.S_IXUSR)       # the wheel may ship it without its exec bit
    env = {**os.environ, **host_environment()}         # what `weldcosim doctor` prints: libpython, PYTHONPATH
    run = subprocess.run([str(exe), "simulate", "--path", str(ssp), "--stepSize", str(H), "--stopTime", str(stop),
                          "--parameterSet", "initialValues", "-l", "warn"],
                         cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, (run.stdout + run.stderr)[-2000:]
    with (tmp_path / "one.csv").open() as f:
        rows = list(csv.reader(f))
    head = [h.strip() for h in rows[0]]
    last = dict(zip(head, (c.strip() for c in rows[-1])))
    ours = _ours("paper_case2", stop, fmu_dir).iloc[-1]
    assert float(last["time"]) == pytest.approx(stop)
    for col in COLUMNS:                                  # its CSV has 6 decimals
        assert float(last[f"welding::{col}[REAL]"]) == pytest.approx(ours[col], abs=1e-6), col


@pytest.fixture(scope="module")
def fmi3(fmu_dir, tmp_path_factory):
    """Case 2's container with an FMI 3.0 interface (the embedded FMUs stay FMI 2.0)."""
    return build_container(export_system(_scenario("paper_case2", 1.0), fmu_dir),
                           tmp_path_factory.mktemp("fmi3") / "WeldingSystem.fmu", fmi_version=3, any_coupling=True)


def test_an_fmi3_container_is_valid_and_matches_our_jacobi(fmi3, fmu_dir):
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu as fmpy_validate
    assert fmpy_validate(str(fmi3)) == [] and validate_fmu(fmi3) == []     # and the FMI 3.0 schema
    md = read_model_description(str(fmi3))
    assert md.fmiVersion == "3.0"
    outputs = {v.name for v in md.modelVariables if v.causality == "output"}
    # the toolbox cannot expose an FMI 2.0 Boolean through FMI 3.0: seam_end alone is left out
    assert outputs == {f"{r}.{v}" for r, names in OUTPUTS.items() for v in names} - {"sensor.seam_end"}
    got = _host("fmpy-fmu", fmi3, 1.0)
    assert _diff(got["rows"], _ours("paper_case2", 1.0, fmu_dir)) <= 1e-9


def test_our_master_runs_the_fmi3_container(fmi3, fmu_dir):
    # through fmpy's FMI 3.0 interface (weldcosim/running3.py), in its own process as every host
    run = subprocess.run([sys.executable, "-c", OUR_MASTER, str(fmi3)], capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr[-2000:]
    rows = json.loads(next(line[7:] for line in run.stdout.splitlines() if line.startswith("RESULT ")))
    assert len(rows) == 2 and _diff(rows, _ours("paper_case2", 1.0, fmu_dir)) <= 1e-9


def test_fmi3_is_refused_for_the_other_formats(tmp_path, capsys):
    # an SSP has an FMI 3.0 form (FMI 3.0 FMUs inside: tests/test_fmi3.py); OSP does not
    assert main(["export", str(scenario.SCENARIO_DIR / "paper_case1.toml"), "--fmi", "3", "--format", "osp",
                 "-o", str(tmp_path / "osp")]) == 2
    assert "--fmi 3: only --format fmu and ssp have an FMI 3.0 form" in capsys.readouterr().err


@pytest.mark.slow
def test_ecos_runs_the_fmi3_container(fmi3, fmu_dir, tmp_path):
    from weldcosim.export.standards import validate_ssp
    ssp = one_component_ssp(fmi3, tmp_path / "one3.ssp", H, 1.0)
    assert validate_ssp(ssp) == []
    got = _host("ecos", ssp, 1.0, "container")
    assert _diff(got["rows"], _ours("paper_case2", 1.0, fmu_dir)) <= 1e-9


def test_an_ssp_archive_becomes_one_fmu_with_its_bindings(fmu_dir, tmp_path, capsys):
    from weldcosim.export.ssp import write_ssp
    ssp = write_ssp(export_system(_scenario("paper_case2", 1.0, told=True), fmu_dir), tmp_path / "case2.ssp")
    fmu = tmp_path / "FromSsp.fmu"
    assert main(["export", str(ssp), "--format", "fmu", "-o", str(fmu)]) == 0
    assert f"{len(contract.DEFAULT_CONNECTIONS)} connections (all one step late: Jacobi)" in capsys.readouterr().out
    # Case 2's bindings (mode, schedule, seam, start pose) reach the FMUs: Case 2's trajectory
    got = _host("fmpy-fmu", fmu, 1.0)
    assert _diff(got["rows"], _ours("paper_case2", 1.0, fmu_dir, told=True)) <= 1e-9
    assert main(["export", str(ssp), "--format", "fmu", "-o", str(fmu), "--set", "run.step=0.01"]) == 2
    assert "an SSP archive has none" in capsys.readouterr().err


def test_cli_exports_the_one_fmu_with_the_controllers_told_jacobi(tmp_path, capsys):
    # the container steps its FMUs in parallel: the command line tells the controllers (docs/model.md §8.9)
    case1 = str(scenario.SCENARIO_DIR / "paper_case1.toml")
    out = tmp_path / "WeldingSystem.fmu"
    assert main(["export", case1, "--format", "fmu", "-o", str(out), "--step", "0.01", "--stop", "1"]) == 0
    with zipfile.ZipFile(out) as z:
        lines = z.read("resources/container.txt").decode().splitlines()
    # the String start values the container gives its FMUs: the coupling of both controllers
    strings = [ln for ln in lines if ln in ("jacobi", "gauss-seidel")]
    assert strings == ["jacobi", "jacobi"]
    assert main(["export", case1, "--format", "fmu", "-o", str(out), "--scheme", "gauss-seidel"]) == 2
    assert "--format fmu steps its FMUs in parallel, which is the Jacobi scheme" in capsys.readouterr().err


def test_the_api_refuses_a_container_whose_controllers_are_told_gauss_seidel(fmu_dir, tmp_path):
    # a Gauss-Seidel scenario exported through the API: its controllers would reconstruct the present
    # wrongly inside the container (docs/model.md §8.9); the message names both and the remedy
    ex = export_system(_scenario("paper_case1", 1.0), fmu_dir)
    with pytest.raises(MasterError) as err:
        build_container(ex, tmp_path / "x.fmu")
    msg = str(err.value)
    assert "manipulator_controller.coupling = 'gauss-seidel'" in msg
    assert "platform_controller.coupling = 'gauss-seidel'" in msg and "run.scheme = 'jacobi'" in msg
    assert not (tmp_path / "x.fmu").exists()
    # the same refusal for an SSP archive exported with Gauss-Seidel, through the command line
    ssp = tmp_path / "gs.ssp"
    case1 = str(scenario.SCENARIO_DIR / "paper_case1.toml")
    assert main(["export", case1, "-o", str(ssp), "--stop", "1"]) == 0
    assert main(["export", str(ssp), "--format", "fmu", "-o", str(tmp_path / "y.fmu")]) == 2
    assert not (tmp_path / "y.fmu").exists()

