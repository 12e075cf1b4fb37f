"""SSP and OSP export: the archive's content, the exact round trip, and one initial state
whatever the host's initialization (iterated, one pass in any order, inputs held at their
start values)."""
import json
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np
import pytest

from weldcosim import contract, scenario
from weldcosim.cli import main
from weldcosim.export import consistent_inputs, export_system
from weldcosim.export.osp import write_osp
from weldcosim.export.ssp import NAMESPACE, SSD, SSV, open_ssp, write_ssp
from weldcosim.master import Master
from weldcosim.schemes import Jacobi, start_value
from weldcosim.system import MasterError

H, T = 0.001, 0.5


def _case(name, **run):
    s = scenario.load(scenario.SCENARIO_DIR / f"{name}.toml")
    return s.with_overrides({f"run.{k}": v for k, v in {"step": H, "stop": T, **run}.items()})


@pytest.fixture(scope="module")
def case2_ssp(fmu_dir, tmp_path_factory):
    path = tmp_path_factory.mktemp("ssp") / "case2.ssp"
    return write_ssp(export_system(_case("paper_case2"), fmu_dir), path)


def test_ssd_holds_every_connection_parameter_string_and_the_start_pose(case2_ssp):
    s = _case("paper_case2")
    with zipfile.ZipFile(case2_ssp) as z:
        names = z.namelist()
        root = ET.fromstring(z.read("SystemStructure.ssd"))
    assert {f"resources/{r.model_name}.fmu" for r in contract.ROLES.values()} <= set(names)
    ns = {"ssd": SSD, "ssv": SSV, "wc": NAMESPACE}
    assert len(root.findall(".//ssd:Connection", ns)) == len(contract.DEFAULT_CONNECTIONS)
    delayed = root.findall(".//wc:DelayedConnection", ns)
    assert {(d.get("endElement"), d.get("endConnector")) for d in delayed} == \
        {(b, bv) for _, _, b, bv, late in contract.DEFAULT_CONNECTIONS if late}
    order = [c.get("name") for c in root.findall(".//wc:GaussSeidelOrder/wc:Component", ns)]
    assert order == ["plant", "sensor", "platform_controller", "manipulator_controller"]
    exp = root.find("ssd:DefaultExperiment", ns)
    assert float(exp.get("stopTime")) == T and float(root.find(".//wc:Coupling", ns).get("stepSize")) == H

    def value(comp, name):
        el = root.find(f".//ssd:Component[@name='{comp}']//ssv:Parameter[@name='{name}']", ns)
        return next(iter(el)).get("value")
    assert value("platform_controller", "mode") == "singularity_avoidance"
    assert value("sensor", "seam") == s.seam.to_json()
    assert float(value("plant", "x_P0")) == s.start["x_P"]          # the IK start pose, every bit
    assert float(value("plant", "theta_2_0")) == s.start["theta"][1]
    # inputs start at the consistent state: the sensor sees the torch where the plant puts it
    assert float(value("sensor", "x_E")) == pytest.approx(contract.E_0[0], abs=1e-15)
    assert float(value("platform_controller", "dtheta_1")) != 0.0


def test_fmpy_reads_and_schema_validates_the_ssd(case2_ssp):
    from fmpy.ssp.ssd import read_ssd
    ssd = read_ssd(str(case2_ssp))           # validates against the SSP 1.0 schema
    assert {c.name for c in ssd.system.elements} == set(contract.ROLES)
    assert len(ssd.system.connections) == len(contract.DEFAULT_CONNECTIONS)


@pytest.mark.parametrize("case,scheme", [("paper_case2", "gauss-seidel"), ("paper_case1", "jacobi")])
def test_scenario_to_ssp_to_run_is_bit_for_bit(case, scheme, fmu_dir, tmp_path):
    s = _case(case, scheme=scheme)
    direct = Master(s.system(fmu_dir), H, scheme=scheme).run(T).raise_for_status().data
    path = write_ssp(export_system(s, fmu_dir), tmp_path / "x.ssp")
    with open_ssp(path) as ex:
        assert (ex.step, ex.stop, ex.scheme) == (H, T, scheme)
        back = Master(ex.system, ex.step, scheme=ex.scheme).run(ex.stop).raise_for_status().data
    assert list(back.columns) == list(direct.columns)
    assert np.array_equal(back.to_numpy(), direct.to_numpy())


def test_fmu_input_defaults_are_the_consistent_state_of_case1(fmu_dir):
    s = scenario.load(scenario.SCENARIO_DIR / "paper_case1.toml")
    found = consistent_inputs(s.system(fmu_dir), s.step)
    assert len(found) == sum(len(r.by_causality("input")) for r in contract.ROLES.values())
    for (role, var), value in found.items():
        assert contract.ROLES[role].variable(var).start == pytest.approx(value, rel=1e-12, abs=1e-15), (role, var)


class _HoldStart(Jacobi):
    """A host that starts every input at its start value and propagates nothing in initialization."""

    def initialize(self, units):
        for u in units:
            for j, c in enumerate(u.in_conns):
                u.in_vals[j] = start_value(u, c.dst_var)
            u.push()
            u.pull()


class _OnePassReversed(Jacobi):
    """A host that initializes in one pass, in the reverse of the step order."""

    def initialize(self, units):
        done = set()
        for u in reversed(list(units)):
            for j, (src, i, _) in enumerate(u.in_src):
                u.in_vals[j] = src.out_vals[i] if src.name in done else start_value(u, u.in_conns[j].dst_var)
            u.push()
            u.pull()
            done.add(u.name)


@pytest.mark.parametrize("case", ["paper_case1", "paper_case2"])
def test_every_way_of_initializing_gives_the_jacobi_start(case, fmu_dir, tmp_path):
    path = write_ssp(export_system(_case(case, stop=0.2), fmu_dir), tmp_path / "x.ssp")
    with open_ssp(path) as ex:
        runs = {type(sch).__name__: Master(ex.system, H, scheme=sch).run(0.2).raise_for_status().data
                for sch in (Jacobi(), _HoldStart(), _OnePassReversed())}
    ref = runs.pop("Jacobi")
    for name, data in runs.items():
        assert np.abs(data.to_numpy() - ref.to_numpy()).max() <= 1e-15, name


def test_osp_file_has_initial_values_step_and_connections(fmu_dir, tmp_path):
    path = write_osp(export_system(_case("paper_case2"), fmu_dir), tmp_path / "osp")
    root = ET.parse(path).getroot()
    ns = {"o": "http://opensimulationplatform.com/MSMI/OSPSystemStructure"}
    assert float(root.find("o:BaseStepSize", ns).text) == H
    assert len(root.findall(".//o:VariableConnection", ns)) == len(contract.DEFAULT_CONNECTIONS)
    mode = root.find(".//o:Simulator[@name='platform_controller']//o:InitialValue[@variable='mode']/o:String", ns)
    assert mode.get("value") == "singularity_avoidance"
    assert {f.name for f in path.parent.glob("*.fmu")} == {f"{r.model_name}.fmu" for r in contract.ROLES.values()}


def test_cli_exports_and_runs_an_archive(tmp_path, capsys):
    ssp = tmp_path / "c1.ssp"
    assert main(["export", str(scenario.SCENARIO_DIR / "paper_case1.toml"), "-o", str(ssp), "--step", "0.01",
                 "--stop", "2"]) == 0
    assert f"{len(contract.DEFAULT_CONNECTIONS)} connections (3 delayed)" in capsys.readouterr().out
    assert main(["run", str(ssp), "--out", str(tmp_path / "run")]) == 0
    out = capsys.readouterr().out
    assert "== paper_case1 ==" in out and "(gauss-seidel)" in out and "verdict" in out
    head = (tmp_path / "run" / "results.csv").read_text().splitlines()
    assert head[0].startswith("time,") and len(head) == 202
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["completed"] and "verdict" in summary      # the archive carries its scenario: judged
    assert (tmp_path / "run" / "results.units.json").is_file() and (tmp_path / "run" / "path.png").is_file()
    assert main(["export", str(scenario.SCENARIO_DIR / "paper_case1.toml"), "--format", "osp",
                 "-o", str(tmp_path / "osp")]) == 0
    assert (tmp_path / "osp" / "OspSystemStructure.xml").is_file()


def test_a_wrong_archive_is_named(tmp_path, capsys):
    bad = tmp_path / "bad.ssp"
    bad.write_text("not a zip")
    with pytest.raises(MasterError, match="bad.ssp: not an SSP archive"):
        with open_ssp(bad):
            pass
    assert main(["run", str(bad)]) == 2
    assert "bad.ssp" in capsys.readouterr().err
    empty = tmp_path / "empty.ssp"
    with zipfile.ZipFile(empty, "w") as z:
        z.writestr("x.txt", "")
    with pytest.raises(MasterError, match="no SystemStructure.ssd"):
        with open_ssp(empty):
            pass


def test_doctor_loads_the_fmus_and_prints_the_host_environment(capsys):
    assert main(["doctor"]) == 0
    out = capsys.readouterr().out
    assert out.count(" ok") == 2 * len(contract.ROLES)    # every FMU, here and in a subprocess
    preload = next(line for line in out.splitlines() if "LD_PRELOAD=" in line).split("=", 1)[1]
    assert "libpython" in preload and Path(preload).is_file()
    assert "PYTHONPATH=" in out and "pythonfmu 0.7.0" in out


def test_a_replacement_fmu_is_exported_as_it_is(fmus, tmp_path):
    mine = tmp_path / "MySensor.fmu"
    mine.write_bytes(fmus["sensor"].read_bytes())
    s = _case("paper_case1").with_overrides({"components.sensor.fmu": str(mine)})
    path = write_ssp(export_system(s), tmp_path / "x.ssp")
    with zipfile.ZipFile(path) as z:
        assert z.read("resources/MySensor.fmu") == mine.read_bytes()
        root = ET.fromstring(z.read("SystemStructure.ssd"))
    comp = root.find(f".//{{{SSD}}}Component[@name='sensor']")
    assert comp.get("source") == "resources/MySensor.fmu"


def test_initialization_has_no_loop_the_platform_controller_ignores_the_joint_rates(fmus, single):
    from fmpy import read_model_description
    md = read_model_description(str(fmus["platform_controller"]))
    for unknown in md.initialUnknowns:
        names = {d.name for d in unknown.dependencies}
        assert {"theta_1", "theta_2", "v_P", "omega_P"} <= names and not names & {"dtheta_1", "dtheta_2"}
        assert {d.name for d in next(o for o in md.outputs if o.variable is unknown.variable).dependencies} \
            >= {"dtheta_1", "dtheta_2"}                     # within a step they matter
    case2 = {"mode": "singularity_avoidance"}
    a = single("platform_controller", parameters=case2).init(dtheta_1=0.0, dtheta_2=0.0)
    b = single("platform_controller", parameters=case2).init(dtheta_1=0.3, dtheta_2=-0.2)
    assert a.outputs() == b.outputs()                     # before the first step: the arm at rest
    a.step(0.01, dtheta_1=0.0, dtheta_2=0.0)
    b.step(0.01, dtheta_1=0.3, dtheta_2=-0.2)
    assert a.get("omega_P_cmd") != b.get("omega_P_cmd")   # then the law reads them
