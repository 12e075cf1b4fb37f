"""A sweep's worker extracts each FMU once for all its runs, by content; elsewhere each unit extracts its own."""
import io
import json
import os
import shutil
import zipfile

import pytest

from weldcosim import extraction
from weldcosim.contract import ROLES
from weldcosim.extraction import extract_fmu, forget_extracted, keep_extracted, release_fmu
from weldcosim.sweep import worker


@pytest.fixture
def counted(monkeypatch):
    """The directories fmpy extracted into, in order."""
    made = []
    real = extraction.extract

    def extract(*args, **kwargs):
        made.append(str(real(*args, **kwargs)))
        return made[-1]
    monkeypatch.setattr(extraction, "extract", extract)
    yield made
    forget_extracted()


@pytest.fixture
def parsed(monkeypatch):
    """The FMUs whose modelDescription.xml fmpy parsed, in order."""
    seen = []
    real = extraction.read_model_description

    def read(source, *args, **kwargs):
        md = real(source, *args, **kwargs)
        seen.append(md.modelName)
        return md
    monkeypatch.setattr(extraction, "read_model_description", read)
    yield seen
    forget_extracted()


def _spec(tmp_path, fmu_dir, run_id):
    out = tmp_path / "runs" / run_id
    out.mkdir(parents=True)
    spec = {"id": run_id, "base": "paper_case2", "overrides": {"run.stop": 0.05}, "varied": {},
            "out": str(out), "fmu_dir": str(fmu_dir), "fmi_c": False}
    (out / "spec.json").write_text(json.dumps(spec))
    return out


def test_a_second_run_in_the_same_worker_does_not_extract_again(tmp_path, fmu_dir, counted):
    outs = [_spec(tmp_path, fmu_dir, i) for i in ("000", "001")]
    answers = io.StringIO()
    assert worker.serve(io.StringIO("".join(f"{o / 'spec.json'}\n" for o in outs)), answers) == 0
    assert answers.getvalue() == "done\n" * 2
    rows = [json.loads((o / "run.json").read_text()) for o in outs]
    assert [r["status"] for r in rows] == ["completed", "completed"]
    assert len(counted) == len(ROLES) == len(set(counted))     # each FMU once, in the first run only
    assert (outs[0] / "results.csv").read_bytes() == (outs[1] / "results.csv").read_bytes()
    assert not any(os.path.exists(d) for d in counted)     # the worker's end removed them
    assert extraction._kept is None


def test_a_second_run_in_the_same_worker_parses_no_model_description(tmp_path, fmu_dir, parsed):
    outs = [_spec(tmp_path, fmu_dir, i) for i in ("000", "001", "002")]
    answers = io.StringIO()
    assert worker.serve(io.StringIO(f"{outs[0] / 'spec.json'}\n"), answers) == 0      # a worker of its own
    alone = list(parsed)
    assert len(alone) == len(ROLES) == len(set(alone))
    parsed.clear()
    assert worker.serve(io.StringIO("".join(f"{o / 'spec.json'}\n" for o in outs[1:])), answers) == 0
    assert answers.getvalue() == "done\n" * 3
    assert sorted(parsed) == sorted(alone)                   # each FMU once, in the worker's first run only
    rows = [json.loads((o / "run.json").read_text()) for o in outs]
    assert [r["status"] for r in rows] == ["completed"] * 3
    first = (outs[0] / "results.csv").read_bytes()
    assert all((o / "results.csv").read_bytes() == first for o in outs[1:])
    assert extraction._described == {}                      # the worker's end dropped them


def test_a_kept_model_description_is_by_content(tmp_path, fmu_dir, parsed):
    first, other = sorted(fmu_dir.glob("*.fmu"))[:2]
    fmu = tmp_path / "x.fmu"
    shutil.copyfile(first, fmu)
    assert extraction.model_description(fmu) is not extraction.model_description(fmu)    # nothing kept
    keep_extracted()
    a = extraction.model_description(fmu)
    assert extraction.model_description(fmu) is a and len(parsed) == 3
    shutil.copyfile(other, fmu)                             # another FMU under the same name
    b = extraction.model_description(fmu)
    assert b is not a and b.modelName != a.modelName and len(parsed) == 4
    forget_extracted()
    assert extraction._described == {}


def test_each_unit_extracts_its_own_copy_outside_a_worker(fmu_dir, counted):
    fmu = next(fmu_dir.glob("*.fmu"))
    a, b = extract_fmu(fmu), extract_fmu(fmu)
    assert a != b and counted == [a, b]
    release_fmu(a)
    assert not os.path.exists(a) and os.path.isdir(b)
    release_fmu(b)


def test_a_kept_extraction_is_by_content_a_changed_file_is_extracted_again(tmp_path, fmu_dir, counted):
    first, other = sorted(fmu_dir.glob("*.fmu"))[:2]
    fmu = tmp_path / "x.fmu"
    shutil.copyfile(first, fmu)
    keep_extracted()
    a = extract_fmu(fmu)
    assert extract_fmu(fmu) == a and len(counted) == 1
    release_fmu(a)                                          # kept: still there for the next run
    assert os.path.isdir(a)
    shutil.copyfile(other, fmu)                             # another FMU under the same name
    b = extract_fmu(fmu)
    assert b != a and len(counted) == 2
    with open(os.path.join(b, "modelDescription.xml"), "rb") as f, \
            zipfile.ZipFile(other) as z:
        assert f.read() == z.read("modelDescription.xml")
    shutil.rmtree(a)                                        # a kept copy removed behind our back
    shutil.copyfile(first, fmu)
    c = extract_fmu(fmu)
    assert c != a and os.path.isdir(c) and len(counted) == 3
    forget_extracted()
    assert not os.path.exists(b) and not os.path.exists(c) and extraction._kept is None
