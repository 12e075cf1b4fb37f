"""Replacement components: the kit, check-fmu, --fmu, compare and the two shipped replacements."""
import json
import math
import random
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from weldcosim import scenario as sc
from weldcosim.build import BuildError, build_component, built_module, component_info, shipped_components
from weldcosim.checkfmu import check_fmu
from weldcosim.cli import main
from weldcosim.laws import parameters, roller, tracking
from weldcosim.master import Master
from weldcosim.results import tracking_distance

HERE = Path(__file__).resolve().parent / "replacements"


# --- laws ----------------------------------------------------------------------------------

def test_kanayama_twist_is_the_formula():
    v, w = tracking.kanayama_twist(0.001, 0.002, 0.1, 0.0075, 0.02, 4.8, 4444.0, 133.3)
    assert v == pytest.approx(0.0075 * math.cos(0.1) + 4.8 * 0.001)
    assert w == pytest.approx(0.02 + 0.0075 * (4444.0 * 0.002 + 133.3 * math.sin(0.1)))


def test_kanayama_lyapunov_derivative_by_chain_rule():
    # V = (e_1^2 + e_2^2)/2 + (1 - cos e_3)/k_2, dV/dt = -k_1 e_1^2 - v_R k_3 sin^2(e_3)/k_2 <= 0
    rng = random.Random(3)
    k_1, k_2, k_3 = 4.8, 4444.0, 133.3
    for _ in range(200):
        e = (rng.uniform(-0.01, 0.01), rng.uniform(-0.01, 0.01), rng.uniform(-3, 3))
        v_R, w_R = rng.uniform(0, 0.02), rng.uniform(-0.1, 0.1)
        v_E, w_E = tracking.kanayama_twist(*e, v_R, w_R, k_1, k_2, k_3)
        de = tracking.error_rates(*e, v_R, w_R, v_E, w_E)
        dV = e[0] * de[0] + e[1] * de[1] + math.sin(e[2]) * de[2] / k_2
        assert dV == pytest.approx(-k_1 * e[0] ** 2 - v_R * k_3 * math.sin(e[2]) ** 2 / k_2, abs=1e-15)
        assert dV <= 1e-18


def test_roller_readings_and_eq_26_are_inverse():
    rng = random.Random(1)
    for _ in range(100):
        e_2, e_3 = rng.uniform(-0.01, 0.01), rng.uniform(-0.7, 0.7)
        l, alpha = roller.readings(e_2, e_3, 0.025, 0.1)
        assert roller.errors_from_readings(l, alpha, 0.025, 0.1) == pytest.approx((e_2, e_3), abs=1e-15)
    assert roller.readings(0.0, 0.0, 0.025, 0.1) == (0.1, math.pi / 2)


def test_roller_noise_is_a_function_of_seed_time_and_channel_and_standard_normal():
    assert roller.noise(1, 0.5, 0) == roller.noise(1, 0.5, 0)
    assert roller.noise(1, 0.5, 0) != roller.noise(2, 0.5, 0) != roller.noise(1, 0.501, 0)
    assert roller.noise(1, 0.5, 0) != roller.noise(1, 0.5, 1)
    x = np.array([roller.noise(7, 1e-3 * i, 0) for i in range(4000)])
    assert abs(x.mean()) < 0.06 and abs(x.std() - 1.0) < 0.05
    assert roller.quantize(0.123456, 1e-3) == pytest.approx(0.123) and roller.quantize(0.1234, 0.0) == 0.1234


def test_roller_and_kanayama_parameter_checks_name_the_parameter():
    p = {"k_1": 4.8, "k_2": -1.0, "k_3": 133.3, "l_1": 0.25, "l_2": 0.15, "l_3": 0.07, "det_J_min": 1e-3,
         "lambda_max": 0.02}
    with pytest.raises(parameters.ParameterError, match="k_2"):
        parameters.check_kanayama_controller(p)
    from weldcosim.contract import ROLES
    q = {**ROLES["sensor"].defaults(), "r_s": 0.025, "l_s": 0.1, "l_stroke": 0.2, "alpha_range": 0.7,
         "sigma_l": 0.0, "sigma_alpha": 0.0, "q_l": 0.0, "q_alpha": 0.0, "seed": 1}
    with pytest.raises(parameters.ParameterError, match="l_stroke"):
        parameters.check_roller_sensor(q)


# --- the kit and the builder ---------------------------------------------------------------

def test_shipped_components_and_their_roles():
    found = shipped_components()
    assert found["roller_sensor"] == "sensor" and found["kanayama_controller"] == "manipulator_controller"
    assert list(found)[:4] == ["plant", "sensor", "manipulator_controller", "platform_controller"]


def test_component_info_needs_one_class_with_a_known_role(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text("class Bad:\n    role = 'sensr'\n")
    with pytest.raises(BuildError, match="bad.py:1: Bad.role = 'sensr': expected one of plant, sensor"):
        component_info(bad)
    bad.write_text("x = 1\n")
    with pytest.raises(BuildError, match="found 0"):
        component_info(bad)


def test_two_versions_of_a_component_get_different_modules(tmp_path, fmu_dir):
    src = (HERE / "wrong_unit_sensor.py").read_text()
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    (tmp_path / "a" / "s.py").write_text(src)
    (tmp_path / "b" / "s.py").write_text(src + "\n# another version\n")
    fa, _ = build_component(tmp_path / "a" / "s.py", tmp_path / "a.fmu")
    fb, _ = build_component(tmp_path / "b" / "s.py", tmp_path / "b.fmu")
    assert built_module(fa) != built_module(fb) and built_module(fa).startswith("wcs_s_")
    assert build_component(tmp_path / "a" / "s.py", tmp_path / "a.fmu") == (fa, False)     # up to date


def test_a_template_written_outside_the_repository_builds_passes_check_fmu_and_runs(tmp_path, fmu_dir, capsys):
    folder = tmp_path / "elsewhere"
    assert main(["new-component", "manipulator_controller", str(folder), "--name", "my_law"]) == 0
    assert {p.name for p in folder.iterdir()} == {"my_law.py", "test_my_law.py", "README.md"}
    assert "class MyLaw(TrackingController)" in (folder / "my_law.py").read_text()   # the built-in's base
    assert main(["new-component", "manipulator_controller", str(folder), "--name", "my_law"]) == 2   # no overwrite
    fmu = tmp_path / "MyLaw.fmu"
    assert main(["build-component", str(folder / "my_law.py"), "-o", str(fmu)]) == 0
    assert main(["check-fmu", "manipulator_controller", str(fmu), "--closed-loop", "1"]) == 0
    out = capsys.readouterr().out
    assert "passed: 0 error(s)" in out and "max difference 0.0000 mm" in out   # the copy equals the built-in
    assert main(["run", "--fmu", f"manipulator_controller={fmu}", "--stop", "0.5", "--out", str(tmp_path / "r")]) == 0
    summary = json.loads((tmp_path / "r" / "summary.json").read_text())
    assert summary["completed"] and summary["distance_R_E_settled"] is None      # nothing after 10 s
    units = json.loads((tmp_path / "r" / "results.units.json").read_text())
    head = (tmp_path / "r" / "results.csv").read_text().splitlines()[0].split(",")
    assert list(units) == head                                                   # every column, in order
    assert units["time"] == "s" and units["plant.x_E"] == "m" and units["sensor.seam_end"] == ""
    assert units["manipulator_controller.dtheta_1"] == "rad/s"


@pytest.fixture(scope="module")
def bad_fmus(tmp_path_factory):
    out = tmp_path_factory.mktemp("bad_fmus")
    return {name: build_component(HERE / f"{name}.py", out)[0] for name in ("nodeps_sensor", "wrong_unit_sensor")}


def _errors(report):
    return [f"{f.check}: {f.message}" for f in report.findings if f.level == "error"]


def test_check_fmu_refuses_a_missing_dependency_naming_the_output(bad_fmus, fmu_dir):
    report = check_fmu("sensor", bad_fmus["nodeps_sensor"], fmu_dir, closed_loop_s=0)
    assert not report.ok
    assert any("output e_1 does not declare its dependency on input(s) x_E, y_E, phi_E" in e for e in _errors(report))
    assert any("output e_3 does not declare its dependency on input(s) phi_E" in e for e in _errors(report))


def test_run_refuses_a_missing_dependency_as_validate_does(bad_fmus, fmu_dir, capsys):
    s = sc.load(sc.DEFAULT_SCENARIO).with_overrides({"components.sensor.fmu": str(bad_fmus["nodeps_sensor"])})
    with pytest.raises(sc.ScenarioError, match="components.sensor: .*output e_1 does not declare its dependency"):
        s.system(fmu_dir)
    assert main(["run", "--fmu", f"sensor={bad_fmus['nodeps_sensor']}", "--stop", "0.1"]) == 2
    assert "output e_1 does not declare" in capsys.readouterr().err


def test_check_fmu_refuses_a_wrong_unit_naming_the_variable(bad_fmus, fmu_dir):
    report = check_fmu("sensor", bad_fmus["wrong_unit_sensor"], fmu_dir, closed_loop_s=0)
    assert _errors(report) == ["contract: e_2 has unit 'rad', the contract needs 'm'"]


def test_check_fmu_refuses_a_module_that_collides_with_another_fmu(tmp_path, fmu_dir, capsys):
    # the shipped Kanayama controller, repackaged under the module name of the built-in plant
    plant_module = built_module(fmu_dir / "Plant.fmu")
    src = fmu_dir / "KanayamaController.fmu"
    own = built_module(src)
    dest = tmp_path / "Colliding.fmu"
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dest, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item)
            name = item.filename
            if name == "resources/slavemodule.txt":
                data = plant_module.encode()
            elif name == f"resources/{own}.py":
                name = f"resources/{plant_module}.py"
            zout.writestr(name, data)
    report = check_fmu("manipulator_controller", dest, fmu_dir, closed_loop_s=0)
    assert any(f"modules: its Python module '{plant_module}' is also the one of the built-in plant FMU" in e
               for e in _errors(report))
    # validate finds it too (before instantiating anything)
    assert main(["validate", str(sc.DEFAULT_SCENARIO), "--fmu", f"manipulator_controller={dest}"]) == 1
    assert f"its Python module '{plant_module}' is also plant's" in capsys.readouterr().out


def test_check_fmu_measures_a_dependency_the_contract_does_not_declare(tmp_path, fmu_dir):
    # v_R made to depend on x_E: nothing static can see it, the perturbation does
    src = (HERE / "wrong_unit_sensor.py").read_text().replace("WrongUnitSensor", "LeakySensor")
    src = src.split("    def to_xml")[0] + "        self.v_R += 1e-3 * self.x_E\n"
    (tmp_path / "leaky.py").write_text(src)
    fmu, _ = build_component(tmp_path / "leaky.py", tmp_path)
    report = check_fmu("sensor", fmu, fmu_dir, closed_loop_s=0)
    assert any("output v_R changes when input(s) x_E change, but does not declare it" in e for e in _errors(report))


def test_a_plain_pythonfmu_fmu_written_as_the_docs_say_passes_and_runs(tmp_path, fmu_dir):
    from pythonfmu.builder import FmuBuilder
    FmuBuilder.build_FMU(HERE / "plain_sensor.py", dest=tmp_path)
    fmu = tmp_path / "PlainSensor.fmu"
    report = check_fmu("sensor", fmu, fmu_dir, closed_loop_s=2.0)
    assert report.ok, report.format()
    assert report.difference["|R-E|"] < 1e-12           # the first 150 mm of Case 1 are straight
    from weldcosim.runner import run_scenario
    s = sc.load(sc.DEFAULT_SCENARIO).with_overrides({"components.sensor.fmu": str(fmu), "run.stop": 1.0})
    assert run_scenario(s, tmp_path / "r", fmu_dir, figures=False).completed


def test_shipped_replacements_pass_check_fmu(fmu_dir):
    for role, name in (("sensor", "RollerSensor"), ("manipulator_controller", "KanayamaController")):
        report = check_fmu(role, fmu_dir / f"{name}.fmu", fmu_dir, closed_loop_s=0.5)
        assert report.ok, report.format()


# --- the command line -------------------------------------------------------------------------

@pytest.mark.slow
def test_overridden_runs_get_their_own_output_directory(tmp_path, monkeypatch, fmu_dir):
    monkeypatch.chdir(tmp_path)
    for k_phi in ("0.4", "0.45"):
        assert main(["run", "--stop", "0.2", "--set", f"components.platform_controller.parameters.k_phi={k_phi}"]) == 0
    dirs = sorted(p.name for p in (tmp_path / "runs").iterdir())
    assert len(dirs) == 2 and all(d.startswith("paper_case1-") for d in dirs)     # never runs/paper_case1


def test_fmu_option_is_checked_like_the_file(capsys):
    assert main(["run", "--fmu", "sensr=x.fmu"]) == 2
    assert "components" in capsys.readouterr().err
    assert main(["run", "--fmu", "sensor"]) == 2
    assert "expected ROLE=PATH" in capsys.readouterr().err
    assert main(["run", "--fmu", "sensor=/nonexistent/X.fmu"]) == 2
    assert "X.fmu not found" in capsys.readouterr().err


@pytest.mark.slow
def test_compare_prints_one_table_and_writes_the_overlay(tmp_path, fmu_dir, capsys):
    for name in ("paper_case1", "paper_case1_kanayama"):
        assert main(["run", str(sc.SCENARIO_DIR / f"{name}.toml"), "--stop", "3", "--out", str(tmp_path / name)]) == 0
    capsys.readouterr()
    assert main(["compare", str(tmp_path / "paper_case1"), str(tmp_path / "paper_case1_kanayama"),
                 "--out", str(tmp_path / "cmp")]) == 0
    out = capsys.readouterr().out
    header, *rows = out.splitlines()
    assert "paper_case1" in header and "paper_case1_kanayama" in header
    assert any(r.startswith("distance_R_E_m.2s") for r in rows)
    assert (tmp_path / "cmp" / "compare.png").stat().st_size > 20000
    assert main(["compare", str(tmp_path)]) == 2


@pytest.mark.parametrize("key,value,match", [
    ("components.sensor.parameters.l_stroke", 0.5, "components.sensor.parameters.l_stroke: parameter l_stroke = 0.5: "
                                                    "expected less than l_s"),
    ("components.sensor.parameters.sigma_x", 0.5, "components.sensor.parameters.sigma_x: unknown parameter "
                                                  "\\(did you mean 'sigma_l'\\?\\)"),
    ("components.sensor.parameters.seed", 1.5, "components.sensor.parameters.seed: "),
])
def test_a_shipped_replacements_parameters_are_checked_before_it_runs(key, value, match):
    with pytest.raises(sc.ScenarioError, match=match):
        sc.load(sc.SCENARIO_DIR / "paper_case1_roller.toml").with_overrides({key: value})


def test_a_scenario_names_a_shipped_component_and_is_checked():
    s = sc.load(sc.SCENARIO_DIR / "paper_case1_kanayama.toml")
    assert s.components["manipulator_controller"].shipped == "kanayama_controller"
    with pytest.raises(sc.ScenarioError, match="'roller_sensor' plays the role 'sensor'; shipped for "
                                               "'manipulator_controller': manipulator_controller, kanayama_controller"):
        s.with_overrides({"components.manipulator_controller.component": "roller_sensor"})


# --- the shipped replacements in closed loop ------------------------------------------------------

def _run(name, fmu_dir, **overrides):
    s = sc.load(sc.SCENARIO_DIR / f"{name}.toml").with_overrides(overrides)
    res = Master(s.system(fmu_dir), s.step, scheme=s.scheme).run(s.stop)
    assert res.completed, res.reason
    return res.data


def test_roller_sensor_is_reproducible_bit_for_bit_and_the_seed_matters(fmu_dir):
    a = _run("paper_case1_roller", fmu_dir, **{"run.stop": 3.0})
    b = _run("paper_case1_roller", fmu_dir, **{"run.stop": 3.0})
    c = _run("paper_case1_roller", fmu_dir, **{"run.stop": 3.0, "components.sensor.parameters.seed": 2})
    pd.testing.assert_frame_equal(a, b, check_exact=True)
    assert not np.array_equal(a["sensor.e_2"].to_numpy(), c["sensor.e_2"].to_numpy())
    true_e2 = np.array([tracking.errors(*r)[1] for r in a[["sensor.x_R", "sensor.y_R", "sensor.phi_R",
                                                         "plant.x_E", "plant.y_E", "plant.phi_E"]].to_numpy()])
    noise = a["sensor.e_2"].to_numpy() - true_e2          # what the potentiometers add
    assert 5e-6 < noise.std() < 1e-4


@pytest.mark.slow
def test_kanayama_removes_the_lateral_offset_of_case1(fmu_dir):
    df = _run("paper_case1_kanayama", fmu_dir)
    d = tracking_distance(df)
    late = df["time"].to_numpy() > 30.0
    assert d[late].max() <= 1e-5                 # 0.01 mm; the built-in law leaves 0.07 mm
    assert d[df["time"].to_numpy() >= 139.99][0] < 1e-5


# --- summary and figures ------------------------------------------------------------------

def test_settled_value_and_time():
    t = np.linspace(0.0, 100.0, 10001)
    d = 0.07e-3 + 7e-3 * np.exp(-t)                # settles at 0.07 mm
    st = __import__("weldcosim.results", fromlist=["settled"]).settled(t, d)
    assert st["value_m"] == pytest.approx(0.07e-3, rel=1e-6)
    # within 10 % + 1 um: 7 mm e^-t < 8 um from t = ln(7/0.008) = 6.77 s on
    assert st["settling_time_s"] == pytest.approx(math.log(7e-3 / 8e-6), abs=0.011)


def test_every_panel_has_its_own_legend(tmp_path, monkeypatch):
    from weldcosim import plots
    figs = []
    monkeypatch.setattr(plots, "_save", lambda fig, path: figs.append(fig) or path)
    df = pd.DataFrame({"time": np.linspace(0, 10, 50), "sensor.e_1": np.zeros(50), "sensor.e_2": np.ones(50),
                       "sensor.e_3": np.ones(50)})
    plots.stacked(df, tmp_path / "e.png", "errors", "", [plots.Panel("e1", (plots.col("sensor.e_1", "e1"),)),
                                                        plots.Panel("e2", (plots.col("sensor.e_2", "e2"),)),
                                                        plots.Panel("e3", (plots.col("sensor.e_3", "e3"),))],
                  marks=(5.0,))
    legends = [[t.get_text() for t in ax.get_legend().get_texts()] for ax in figs[0].axes]
    assert legends == [["e1", "seam segment joint"], ["e2", "seam segment joint"], ["e3", "seam segment joint"]]
