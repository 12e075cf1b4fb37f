"""The exports against the official schemas of their standards (weldcosim/export/standards.py):
the SSD and its parameter sets against SSP 1.0, the OSP file against OspSystemStructure.xsd,
every built FMU's modelDescription.xml against FMI 2.0; and a bad value injected into each
document makes its check fail."""
import re
import zipfile

import pytest

from weldcosim import scenario
from weldcosim.export import export_system
from weldcosim.export.osp import write_osp
from weldcosim.export.ssp import write_ssp
from weldcosim.export.standards import (schema_path, validate_fmu, validate_model_description, validate_osp,
                                        validate_ssd, validate_ssp)


@pytest.fixture(scope="module")
def case2(fmu_dir, tmp_path_factory):
    s = scenario.load(scenario.SCENARIO_DIR / "paper_case2.toml").with_overrides({"run.step": 0.001, "run.stop": 1.0})
    ex = export_system(s, fmu_dir)
    d = tmp_path_factory.mktemp("std")
    return write_ssp(ex, d / "case2.ssp"), write_osp(ex, d / "osp")


def _ssd(ssp):
    with zipfile.ZipFile(ssp) as z:
        return z.read("SystemStructure.ssd")


def test_the_schemas_are_the_official_ones():
    assert 'targetNamespace="http://ssp-standard.org/SSP1/SystemStructureDescription"' in \
        schema_path("ssd").read_text(encoding="utf-8")
    osp = schema_path("osp").read_text(encoding="utf-8")
    assert 'version="0.1.1"' in osp and "Mozilla Public" in osp
    assert schema_path("fmi2").is_file() and schema_path("fmi3").is_file()


def test_the_ssd_and_its_parameter_values_are_valid_ssp_1_0(case2):
    ssp, _ = case2
    assert validate_ssp(ssp) == []
    # the check does look inside the inline parameter sets: the Strings and Reals are there
    assert b"<ssv:String" in _ssd(ssp) and b"<ssv:Real" in _ssd(ssp)


def test_a_bad_ssd_fails_its_check(case2):
    ssd = _ssd(case2[0])
    bad_kind = ssd.replace(b'kind="output"', b'kind="sideways"', 1)
    assert any("kind" in p for p in validate_ssd(bad_kind))
    # a Real parameter value that is not a number: only the SSV schema sees it
    bad_value = re.sub(rb'(<ssv:Real value=")[^"]+(")', rb"\g<1>fast\g<2>", ssd, count=1)
    problems = validate_ssd(bad_value)
    assert problems and "parameter set of" in problems[0] and "fast" in problems[0]
    assert validate_ssd(b"<ssd:System") != []          # not even XML


def test_the_osp_file_is_valid_and_a_bad_one_fails(case2, tmp_path):
    osp = case2[1]
    assert validate_osp(osp) == [] and validate_osp(osp.parent) == []
    bad = tmp_path / "OspSystemStructure.xml"
    bad.write_bytes(osp.read_bytes().replace(b"<BaseStepSize>", b"<BaseStepSize>fast", 1))
    problems = validate_osp(bad)
    assert problems and "BaseStepSize" in problems[0]


def test_every_built_fmu_is_valid_fmi_2_0(fmu_dir):
    from weldcosim.build import build_all, shipped_components
    fmus = build_all(fmu_dir, log=None)               # up to date already: the four roles, the replacements
    assert set(fmus) == set(shipped_components()) and len(fmus) >= 6
    for name, fmu in fmus.items():
        assert validate_fmu(fmu) == [], name


def test_a_bad_model_description_fails_its_check(fmus, tmp_path):
    with zipfile.ZipFile(fmus["plant"]) as z:
        md = z.read("modelDescription.xml")
    assert validate_model_description(md) == []
    bad = md.replace(b'causality="output"', b'causality="sideways"', 1)
    assert any("causality" in p for p in validate_model_description(bad))
    assert "fmiVersion" in validate_model_description(md.replace(b'fmiVersion="2.0"', b'fmiVersion="1.0"'))[0]
    # the same through the FMU file
    fmu = tmp_path / "Bad.fmu"
    with zipfile.ZipFile(fmus["plant"]) as src, zipfile.ZipFile(fmu, "w") as dst:
        for item in src.infolist():
            dst.writestr(item, bad if item.filename == "modelDescription.xml" else src.read(item))
    assert validate_fmu(fmu) != []
    assert "no readable modelDescription.xml" in validate_fmu(tmp_path / "missing.fmu")[0]
