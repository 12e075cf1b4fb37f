"""The exported paper cases in other hosts — libcosim (from the SSP and from the OSP file),
ecos (Python API and its command-line program), fmpy's SSP runner — each compared with our
master under the matching scheme.  The hosts run in subprocesses (tests/host_run.py): their
native code steps the FMUs on worker threads and is fragile at exit."""
import csv
import json
import os
import shutil
import stat
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from weldcosim import scenario
from weldcosim.doctor import host_environment
from weldcosim.export import export_system
from weldcosim.export.osp import write_osp
from weldcosim.export.ssp import write_ssp
from weldcosim.master import Master

H, T, SAMPLE = 0.001, 3.0, 0.5
HOST_RUN = Path(__file__).with_name("host_run.py")
COLUMNS = ["plant.x_E", "plant.y_E", "sensor.x_R", "sensor.y_R"]


_ECOS: list = []


def ecos_missing():
    """None when ecospy loads here, else why not (ecos links Debian's libtbb12)."""
    if not _ECOS:
        r = subprocess.run([sys.executable, "-c", "from ecospy import EcosSimulation"], capture_output=True,
                           text=True, timeout=300)
        tail = (r.stderr.strip().splitlines() or ["?"])[-1]
        _ECOS.append(None if r.returncode == 0 else
                     f"ecospy does not load ({tail[:200]}); ecos needs Debian's libtbb12: apt-get install libtbb12")
    return _ECOS[0]


def require_ecos():
    """Skip an ecos test where ecos cannot load, naming why, except in CI (CI=true): there it fails."""
    why = ecos_missing()
    if why is None:
        return
    if os.environ.get("CI", "").lower() == "true":
        pytest.fail(f"CI=true and the ecos host cannot be tested: {why}", pytrace=False)
    pytest.skip(f"ecos host UNTESTED here: {why}")


@pytest.fixture(scope="module")
def exports(fmu_dir, tmp_path_factory):
    out = {}
    for case in ("paper_case1", "paper_case2"):
        s = scenario.load(scenario.SCENARIO_DIR / f"{case}.toml").with_overrides({"run.step": H, "run.stop": T})
        ex = export_system(s, fmu_dir)
        d = tmp_path_factory.mktemp(case)
        out[case] = {"ssp": write_ssp(ex, d / f"{case}.ssp"), "osp": write_osp(ex, d / "osp").parent,
                     "ours": Master(s.system(fmu_dir), H, scheme="jacobi", output_interval=SAMPLE)
                     .run(T).raise_for_status().data}
    return out


def _host(host, path):
    run = subprocess.run([sys.executable, str(HOST_RUN), host, str(path), str(H), str(T), str(SAMPLE)],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-2000:]
    return json.loads(next(line[7:] for line in run.stdout.splitlines() if line.startswith("RESULT ")))


def _diff(got, ours):
    """Largest difference [m] of the torch and reference positions at the sample times."""
    rows = np.array(got["rows"])
    ref = ours.set_index(ours["time"].round(9)).loc[np.round(rows[:, 0], 9), COLUMNS].to_numpy()
    return np.abs(rows[:, 1:] - ref).max()


@pytest.mark.slow
@pytest.mark.parametrize("case", ["paper_case1", "paper_case2"])
@pytest.mark.parametrize("host,kind", [("libcosim-ssp", "ssp"), ("libcosim-osp", "osp"), ("ecos", "ssp")])
def test_host_runs_the_export_like_our_jacobi_master(exports, case, host, kind):
    if host == "ecos":
        require_ecos()
    got = _host(host, exports[case][kind])
    assert len(got["rows"]) == round(T / SAMPLE)
    # every host steps all FMUs on the previous step's values (Jacobi) and iterates its
    # initialization; with the consistent start they agree with ours to round-off
    assert _diff(got, exports[case]["ours"]) <= 1e-9


def _ecos_cli(tmp_path):
    """ecos's command-line program, copied with its exec bit (the wheel may ship it without)."""
    import ecospy
    src = Path(ecospy.__file__).parent / "binaries"
    dst = tmp_path / "ecos-bin"
    shutil.copytree(src, dst)
    exe = dst / "ecos"
    exe.chmod(exe.stat().st_mode | stat.S_IXUSR)
    return exe


@pytest.mark.slow
def test_ecos_command_line_runs_the_ssp_with_the_preload(exports, tmp_path):
    require_ecos()
    exe = _ecos_cli(tmp_path)
    env = {**os.environ, **host_environment()}         # what `weldcosim doctor` prints
    run = subprocess.run([str(exe), "simulate", "--path", str(exports["paper_case1"]["ssp"]), "--stepSize", str(H),
                          "--stopTime", str(T), "--parameterSet", "initialValues", "-l", "warn"],
                         cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, (run.stdout + run.stderr)[-2000:]
    (result,) = tmp_path.glob("*.csv")
    rows = list(csv.reader(result.open()))
    head = [h.strip() for h in rows[0]]
    # String columns (the seam's JSON) hold unquoted commas: read the columns before the first one
    cut = next(i for i, h in enumerate(head) if h.endswith("[STR]"))
    last = dict(zip(head[:cut], (c.strip() for c in rows[-1][:cut])))
    ours = exports["paper_case1"]["ours"].iloc[-1]
    assert float(last["time"]) == pytest.approx(T)
    # the sensor's inputs x_E, y_E are the plant's outputs after the last transfer; 6 decimals in the CSV
    for col, mine in (("sensor::x_E[REAL]", "plant.x_E"), ("sensor::y_E[REAL]", "plant.y_E"),
                      ("sensor::x_R[REAL]", "sensor.x_R")):
        assert float(last[col]) == pytest.approx(ours[mine], abs=1e-6), col


FMPY_SSP = """
import sys
from fmpy.ssp.simulation import simulate_ssp
from fmpy.ssp.ssd import Parameter, ParameterSet
from weldcosim.export.ssp import format_value, open_ssp, parameter_values
params = []
with open_ssp(sys.argv[1]) as ex:
    for name in ex.system.instances:
        for var, (kind, value) in parameter_values(ex, name).items():
            if kind != "String":          # fmpy's runner cannot set String parameters
                params.append(Parameter(name=f"{name}.{var}", type=kind, value=format_value(kind, value)))
try:
    simulate_ssp(sys.argv[1], stop_time=0.01, step_size=0.001, parameter_set=ParameterSet(parameters=params))
    print("RESULT completed", flush=True)
except Exception as exc:
    print(f"RESULT {type(exc).__name__}: {exc}", flush=True)
"""


@pytest.mark.slow
def test_fmpy_ssp_runner_as_far_as_it_goes(exports):
    run = subprocess.run([sys.executable, "-c", FMPY_SSP, str(exports["paper_case1"]["ssp"])],
                         capture_output=True, text=True, timeout=300)
    result = next(line[7:] for line in run.stdout.splitlines() if line.startswith("RESULT "))
    # fmpy 0.3.32's simulate_ssp reads and schema-validates the archive, instantiates the four FMUs
    # with its non-String parameters, then overwrites every input with 0.0 before the first step
    # (whatever the start values): the sensor sees the torch at the origin and refuses that step.
    # docs/hosts.md says so; this test fails (and the docs must change) when fmpy stops doing that.
    assert result == "FMICallException: fmi2DoStep failed with status 2 (discard).", run.stderr[-1500:]


def test_a_missing_ecos_is_skipped_with_the_reason_or_fails_in_ci(monkeypatch):
    monkeypatch.setattr(sys.modules[__name__], "_ECOS", ["ecospy does not load (OSError: libtbb.so.12); ecos "
                                                         "needs Debian's libtbb12: apt-get install libtbb12"])
    monkeypatch.setenv("CI", "false")
    with pytest.raises(pytest.skip.Exception, match="ecos host UNTESTED here: .*libtbb12"):
        require_ecos()
    monkeypatch.setenv("CI", "true")
    with pytest.raises(pytest.fail.Exception, match="CI=true and the ecos host cannot be tested: .*libtbb12"):
        require_ecos()


STANDOFF, H_STANDOFF, SAMPLE_STANDOFF = "corner_standoff", 0.01, 0.1
# measured (libcosimpy 0.0.6, SSP and OSP, the whole seam, 7,295 steps, 730 samples): 6.5e-15 m from our Jacobi
# (docs/hosts.md); the limit leaves 150x that for rounding
STANDOFF_MAX_DIFF = 1e-12


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["ssp", "osp"])
def test_libcosim_welds_a_standoff_seam_at_10_ms_like_our_jacobi_master(fmu_dir, tmp_path, kind):
    """issue 16: libcosim on a seam_standoff scenario at H = 10 ms, from our export with --scheme jacobi (the
    controllers told the coupling, docs/model.md §8.9), the whole seam against our master's Jacobi."""
    s = scenario.load(scenario.SCENARIO_DIR / f"{STANDOFF}.toml")
    stop = round(s.stop / H_STANDOFF) * H_STANDOFF          # host_run takes whole steps
    s = s.with_overrides({"run.step": H_STANDOFF, "run.stop": stop, "run.scheme": "jacobi",
                          "run.output_interval": None})
    ex = export_system(s, fmu_dir)
    assert {ex.system.instances[r].parameters["coupling"] for r in ("manipulator_controller", "platform_controller")} == {"jacobi"}
    path = write_ssp(ex, tmp_path / "s.ssp") if kind == "ssp" else write_osp(ex, tmp_path / "osp").parent
    ours = Master(s.system(fmu_dir), H_STANDOFF, scheme="jacobi", output_interval=H_STANDOFF).run(stop)
    assert ours.completed, ours.reason
    run = subprocess.run([sys.executable, str(HOST_RUN), f"libcosim-{kind}", str(path), str(H_STANDOFF), str(stop),
                          str(SAMPLE_STANDOFF)], capture_output=True, text=True, timeout=1800)
    assert run.returncode == 0, run.stderr[-2000:]
    got = json.loads(next(line[7:] for line in run.stdout.splitlines() if line.startswith("RESULT ")))
    every = round(SAMPLE_STANDOFF / H_STANDOFF)
    assert len(got["rows"]) == -(-round(stop / H_STANDOFF) // every) and got["rows"][-1][0] == pytest.approx(stop)
    diff = _diff(got, ours.data)
    print(f"{STANDOFF} H = {1e3 * H_STANDOFF:g} ms, libcosim-{kind}: max |difference| {diff:.2e} m over "
          f"{len(got['rows'])} samples, {stop:g} s")
    assert diff <= STANDOFF_MAX_DIFF
