"""Issue 17, security and resource limits: files and services we refuse.

A table of hostile or oversized inputs, as tests/test_bad_inputs.py has one:
each gives its exit status, one message naming the file, key or variable and
the limit, no traceback, and keeps (or does not touch) what it should.  Then
the attacks themselves, shown failing: an evil checkpoint that would write a
marker file, a symlinked lock, an unauthenticated Dask client, an SSP whose
component lies outside it (docs/errors.md, "Files and services we refuse").
"""
import hashlib
import hmac
import io
import json
import math
import os
import re
import zipfile
from pathlib import Path

import numpy as np
import pytest

from test_bad_inputs import BASE, LINE, _csv, edit, measured
from weldcosim import safeio
from weldcosim.checkpoint import FORMAT, user_key
from weldcosim.cli import main

ROOT = Path(__file__).resolve().parents[1]
STRAIGHT = ROOT / "scenarios" / "straight.toml"
VICTIM_TEXT = "precious: must not change\n"


@pytest.fixture(autouse=True)
def _own_key(tmp_path, monkeypatch):
    # every test has a cache directory (and so a checkpoint key) of its own
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))


@pytest.fixture(scope="module")
def real_checkpoint(tmp_path_factory, fmu_dir):
    """The payload (npz bytes) of a real checkpoint of a 2 s run, saved at 1 s."""
    d = tmp_path_factory.mktemp("cp")
    old = os.environ.get("XDG_CACHE_HOME")
    os.environ["XDG_CACHE_HOME"] = str(d / "cache")
    try:
        rc = main(["run", str(STRAIGHT), "--stop", "2", "--out", str(d / "run"), "--checkpoint-every", "1",
                   "--fmu-dir", str(fmu_dir)])
    finally:
        if old is None:
            del os.environ["XDG_CACHE_HOME"]
        else:
            os.environ["XDG_CACHE_HOME"] = old
    assert rc in (0, 3)
    raw = (d / "run" / "checkpoint.wcp").read_bytes()
    return raw.split(b"\n", 2)[2]


def _signed(payload: bytes) -> bytes:
    """A checkpoint file of ``payload``, authenticated with this test's key (as the Checkpointer does)."""
    mac = hmac.new(user_key(), payload, hashlib.sha256).hexdigest()
    return f"{FORMAT}\nhmac-sha256 {mac}\n".encode() + payload


def _edited(payload: bytes, meta_change=None, drop=(), add=None) -> bytes:
    """The npz payload with its meta JSON changed, members dropped or added."""
    with np.load(io.BytesIO(payload), allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    meta = json.loads(arrays["meta"].tobytes())
    if meta_change:
        meta_change(meta)
    arrays["meta"] = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)
    for k in drop:
        arrays.pop(k, None)
    arrays.update(add or {})
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    return buf.getvalue()


class _Marker:
    """Unpickling this writes a marker file: what an evil pickle checkpoint did."""

    def __init__(self, path):
        self.path = str(path)

    def __reduce__(self):
        return (Path.write_text, (Path(self.path), "pwned"))


def _evil_pickle(tmp):
    import pickle
    return pickle.dumps({"format": "weldcosim-checkpoint-1", "x": _Marker(tmp / "MARKER")})


# --- the cases: each builds its input in tmp and returns the argv -------------------------------
def c_evil_pickle_checkpoint(tmp, fmu_dir, cp):
    (tmp / "EVIL.pkl").write_bytes(_evil_pickle(tmp))
    return ["resume", str(tmp / "EVIL.pkl"), "--out", str(tmp / "o")]


def c_evil_pickle_checkpoint_trusted(tmp, fmu_dir, cp):
    (tmp / "EVIL.pkl").write_bytes(_evil_pickle(tmp))
    return ["resume", str(tmp / "EVIL.pkl"), "--trust", "--out", str(tmp / "o")]


def c_unsigned_checkpoint(tmp, fmu_dir, cp):
    (tmp / "c.wcp").write_bytes(f"{FORMAT}\nhmac-sha256 {'0' * 64}\n".encode() + cp)
    return ["resume", str(tmp / "c.wcp"), "--out", str(tmp / "o")]


def c_pickled_object_inside_trusted(tmp, fmu_dir, cp):
    buf = io.BytesIO()
    np.savez(buf, meta=np.array([_Marker(tmp / "MARKER")], dtype=object))   # an object array: a pickle
    (tmp / "c.wcp").write_bytes(_signed(buf.getvalue()))
    return ["resume", str(tmp / "c.wcp"), "--trust", "--out", str(tmp / "o")]


def c_huge_claim(tmp, fmu_dir, cp):
    npy = io.BytesIO()
    np.lib.format.write_array_header_1_0(npy, {"descr": "<f8", "fortran_order": False, "shape": (10**12,)})
    npy.write(b"\0" * 16)                           # numpy would allocate 8 TB before reading these
    buf = io.BytesIO()
    with zipfile.ZipFile(io.BytesIO(cp)) as src, zipfile.ZipFile(buf, "w") as z:
        for info in src.infolist():
            if info.filename != "rows.npy":
                z.writestr(info, src.read(info))
        z.writestr("rows.npy", npy.getvalue())
    (tmp / "c.wcp").write_bytes(_signed(buf.getvalue()))
    return ["resume", str(tmp / "c.wcp"), "--out", str(tmp / "o"), "--fmu-dir", str(fmu_dir)]


def c_missing_key(tmp, fmu_dir, cp):
    (tmp / "c.wcp").write_bytes(_signed(_edited(cp, lambda m: m.pop("step"))))
    return ["resume", str(tmp / "c.wcp"), "--out", str(tmp / "o"), "--fmu-dir", str(fmu_dir)]


def c_wrong_type(tmp, fmu_dir, cp):
    (tmp / "c.wcp").write_bytes(_signed(_edited(cp, lambda m: m.update(step="100"))))
    return ["resume", str(tmp / "c.wcp"), "--out", str(tmp / "o"), "--fmu-dir", str(fmu_dir)]


def c_missing_state(tmp, fmu_dir, cp):
    (tmp / "c.wcp").write_bytes(_signed(_edited(cp, drop=["state__sensor"])))
    return ["resume", str(tmp / "c.wcp"), "--out", str(tmp / "o"), "--fmu-dir", str(fmu_dir)]


def c_nan_output(tmp, fmu_dir, cp):
    # a signed file with a NaN among the saved outputs: the in-process host would pass it on unchecked
    with np.load(io.BytesIO(cp), allow_pickle=False) as z:
        out = z["out__plant"].copy()
    out[1] = np.nan
    (tmp / "c.wcp").write_bytes(_signed(_edited(cp, add={"out__plant": out})))
    return ["resume", str(tmp / "c.wcp"), "--out", str(tmp / "o"), "--fmu-dir", str(fmu_dir)]


def c_step_past_the_end(tmp, fmu_dir, cp):
    (tmp / "c.wcp").write_bytes(_signed(_edited(cp, lambda m: m.update(step=m["n_steps"] + 5))))
    return ["resume", str(tmp / "c.wcp"), "--out", str(tmp / "o"), "--fmu-dir", str(fmu_dir)]


def c_truncated_checkpoint(tmp, fmu_dir, cp):
    (tmp / "c.wcp").write_bytes(_signed(cp)[: len(cp) // 2])
    return ["resume", str(tmp / "c.wcp"), "--trust", "--out", str(tmp / "o"), "--fmu-dir", str(fmu_dir)]


def c_fmu_changed_since(tmp, fmu_dir, cp):
    def other(m):
        m["fmus"]["sensor"]["sha256"] = "ab" * 32
    (tmp / "c.wcp").write_bytes(_signed(_edited(cp, other)))
    return ["resume", str(tmp / "c.wcp"), "--out", str(tmp / "o"), "--fmu-dir", str(fmu_dir)]


def _victim(tmp):
    v = tmp / "victim.txt"
    v.write_text(VICTIM_TEXT)
    return v


def c_symlinked_lock(tmp, fmu_dir, cp):
    (tmp / "o").mkdir()
    (tmp / "o" / ".weldcosim.lock").symlink_to(_victim(tmp))
    return ["run", str(STRAIGHT), "--stop", "0.5", "--out", str(tmp / "o"), "--fmu-dir", str(fmu_dir)]


def c_symlinked_results(tmp, fmu_dir, cp):
    (tmp / "o").mkdir()
    (tmp / "o" / "results.csv").symlink_to(_victim(tmp))
    return ["run", str(STRAIGHT), "--stop", "0.5", "--out", str(tmp / "o"), "--fmu-dir", str(fmu_dir)]


def c_symlinked_output_dir(tmp, fmu_dir, cp):
    (tmp / "elsewhere").mkdir()
    (tmp / "o").symlink_to(tmp / "elsewhere")
    return ["run", str(STRAIGHT), "--stop", "0.5", "--out", str(tmp / "o"), "--fmu-dir", str(fmu_dir)]


SWEEP = 'name = "sw"\nbase = "{base}"\n[set]\n"run.stop" = 0.5\n[grid]\n"run.step" = [0.01, 0.02]\n'


def c_symlinked_sweep_spec(tmp, fmu_dir, cp):
    (tmp / "sw.toml").write_text(SWEEP.format(base=STRAIGHT))
    (tmp / "o" / "runs" / "000").mkdir(parents=True)
    (tmp / "o" / "runs" / "000" / "spec.json").symlink_to(_victim(tmp))
    return ["sweep", str(tmp / "sw.toml"), "--out", str(tmp / "o"), "--workers", "1", "--fmu-dir", str(fmu_dir)]


def c_new_component_dangling_link(tmp, fmu_dir, cp):
    (tmp / "mine").mkdir()
    (tmp / "mine" / "README.md").symlink_to(tmp / "outside.md")            # dangling
    return ["new-component", "sensor", str(tmp / "mine")]


def c_build_through_a_link(tmp, fmu_dir, cp):
    (tmp / "b").mkdir()
    (tmp / "b" / "Sensor.fmu").symlink_to(_victim(tmp))
    return ["build", "--out", str(tmp / "b"), "--force"]


def c_export_through_a_link(tmp, fmu_dir, cp):
    (tmp / "x.ssp").symlink_to(_victim(tmp))
    return ["export", str(STRAIGHT), "-o", str(tmp / "x.ssp"), "--stop", "0.5", "--fmu-dir", str(fmu_dir)]


def _ssp(tmp, fmu_dir, change=None, extra=None, compression=zipfile.ZIP_DEFLATED):
    """An exported SSP of straight (0.5 s), its SystemStructure.ssd changed by ``change``."""
    good = tmp / "good.ssp"
    assert main(["export", str(STRAIGHT), "-o", str(good), "--stop", "0.5", "--fmu-dir", str(fmu_dir)]) == 0
    out = tmp / "x.ssp"
    with zipfile.ZipFile(good) as z, zipfile.ZipFile(out, "w", compression) as w:
        for i in z.infolist():
            data = z.read(i)
            if i.filename == "SystemStructure.ssd" and change:
                data = change(data.decode()).encode()
            w.writestr(i.filename, data)
        for name, data in (extra or {}).items():
            w.writestr(name, data)
    return out


def c_ssp_source_outside(tmp, fmu_dir, cp):
    p = _ssp(tmp, fmu_dir, lambda t: t.replace('source="resources/Sensor.fmu"', 'source="../x.fmu"'))
    (tmp / "x.fmu").write_bytes((fmu_dir / "Sensor.fmu").read_bytes())
    return ["run", str(p), "--out", str(tmp / "o")]


def c_ssp_absolute_source(tmp, fmu_dir, cp):
    p = _ssp(tmp, fmu_dir, lambda t: t.replace('source="resources/Sensor.fmu"',
                                                f'source="{fmu_dir / "Sensor.fmu"}"'))
    return ["run", str(p), "--out", str(tmp / "o")]


def c_ssp_zip_bomb(tmp, fmu_dir, cp):
    p = tmp / "bomb.ssp"
    with zipfile.ZipFile(p, "w", zipfile.ZIP_DEFLATED) as w:
        w.writestr("SystemStructure.ssd", "<x/>")
        with w.open("resources/zeros.bin", "w", force_zip64=True) as fh:
            block = b"\0" * (1 << 20)
            for _ in range(600):                 # 600 MiB of zeros in about 0.6 MB
                fh.write(block)
    return ["run", str(p), "--out", str(tmp / "o")]


def c_ssp_corrupt_member(tmp, fmu_dir, cp):
    p = tmp / "c.ssp"
    with zipfile.ZipFile(p, "w", zipfile.ZIP_DEFLATED) as w:
        w.writestr("SystemStructure.ssd", "<ssd:SystemStructureDescription/>" * 2000)
    raw = bytearray(p.read_bytes())
    start = 30 + len("SystemStructure.ssd")     # the compressed data after the local header
    for k in range(start + 10, start + 40):
        raw[k] ^= 0x5A
    p.write_bytes(bytes(raw))
    return ["run", str(p), "--out", str(tmp / "o")]


def c_ssp_encrypted_member(tmp, fmu_dir, cp):
    p = tmp / "e.ssp"
    with zipfile.ZipFile(p, "w") as w:
        w.writestr("SystemStructure.ssd", b"<x/>" * 100)
    _patch_headers(p, 6, 8, 0x1)             # "encrypted": zipfile raises RuntimeError on reading it
    return ["run", str(p), "--out", str(tmp / "o")]


def _patch_headers(path, local_at, central_at, value):
    """Set a 2-byte field in every local and central header of a zip (flags at 6/8, method at 8/10)."""
    raw = bytearray(path.read_bytes())
    for sig, at in ((b"PK\x03\x04", local_at), (b"PK\x01\x02", central_at)):
        k = raw.find(sig)
        while k >= 0:
            raw[k + at:k + at + 2] = value.to_bytes(2, "little")
            k = raw.find(sig, k + 4)
    path.write_bytes(bytes(raw))


def c_fmu_unknown_compression(tmp, fmu_dir, cp):
    with zipfile.ZipFile(fmu_dir / "Sensor.fmu") as z, zipfile.ZipFile(tmp / "Odd.fmu", "w") as w:
        for i in z.infolist():
            w.writestr(i.filename, z.read(i))
    _patch_headers(tmp / "Odd.fmu", 8, 10, 99)   # compression method 99: NotImplementedError
    return ["run", str(STRAIGHT), "--stop", "0.5", "--fmu", f"sensor={tmp / 'Odd.fmu'}", "--out", str(tmp / "o"),
            "--fmu-dir", str(fmu_dir)]


def _no_slave(tmp, fmu_dir):
    src, dst = fmu_dir / "Sensor.fmu", tmp / "NoSlave.fmu"
    with zipfile.ZipFile(src) as z, zipfile.ZipFile(dst, "w") as w:
        module = z.read("resources/slavemodule.txt").decode().strip()
        for i in z.infolist():
            if i.filename != f"resources/{module}.py":
                w.writestr(i, z.read(i))
    return dst


def c_fmu_without_slave_module_run(tmp, fmu_dir, cp):
    return ["run", str(STRAIGHT), "--stop", "0.5", "--fmu", f"sensor={_no_slave(tmp, fmu_dir)}", "--out",
            str(tmp / "o"), "--fmu-dir", str(fmu_dir)]


def c_fmu_without_slave_module_validate(tmp, fmu_dir, cp):
    return ["validate", str(STRAIGHT), "--fmu", f"sensor={_no_slave(tmp, fmu_dir)}", "--fmu-dir", str(fmu_dir)]


def c_fmu_without_slave_module_check(tmp, fmu_dir, cp):
    return ["check-fmu", "sensor", str(_no_slave(tmp, fmu_dir)), "--fmu-dir", str(fmu_dir)]


def c_fmu_corrupt_zip(tmp, fmu_dir, cp):
    raw = bytearray((fmu_dir / "Sensor.fmu").read_bytes())
    for k in range(3000, 3100):
        raw[k] ^= 0xFF
    (tmp / "Bad.fmu").write_bytes(bytes(raw))
    return ["run", str(STRAIGHT), "--stop", "0.5", "--fmu", f"sensor={tmp / 'Bad.fmu'}", "--out", str(tmp / "o"),
            "--fmu-dir", str(fmu_dir)]


def _scenario(tmp, text, files=None):
    (tmp / "s.toml").write_text(text)
    for name, body in (files or {}).items():
        (tmp / name).write_text(body)
    return ["run", str(tmp / "s.toml"), "--out", str(tmp / "o")]


def c_long_clothoid(tmp, fmu_dir, cp):
    return _scenario(tmp, edit('segments = [{ type = "line", length = 0.2 }]',
                               'segments = [{ type = "clothoid", length = 90.0, kappa_start = 0.0, '
                               'kappa_end = 1000.0 }]')["s.toml"]) + ["--fmu-dir", str(fmu_dir)]


def c_seam_too_long(tmp, fmu_dir, cp):
    return _scenario(tmp, edit("length = 0.2", "length = 200.0")["s.toml"]) + ["--fmu-dir", str(fmu_dir)]


def c_nested_seam_files(tmp, fmu_dir, cp):
    files = {"d.toml": '[seam]\nx0 = 0.0\ny0 = 0.0\nphi0 = 0.0\nsegments = [{ type = "line", length = 0.001 }]\n'}
    for name, nxt in (("c", "d"), ("b", "c"), ("a", "b")):
        files[f"{name}.toml"] = "[seam]\npieces = [\n" + f'  {{ file = "{nxt}.toml" }},\n' * 20 + "]\n"
    text = BASE.replace('[seam]\nx0 = 0.0\ny0 = 0.0\nphi0_deg = 0.0\nsegments = [{ type = "line", length = 0.2 }]',
                        '[seam]\nfile = "a.toml"')
    return _scenario(tmp, text, files) + ["--fmu-dir", str(fmu_dir)]


def c_too_many_points(tmp, fmu_dir, cp):
    from weldcosim.limits import MAX_MEASURED_POINTS
    n = MAX_MEASURED_POINTS + 1
    files = measured(_csv([(1e-5 * i, 0.0) for i in range(n)]))
    return _scenario(tmp, files["s.toml"], {"p.csv": files["p.csv"]}) + ["--fmu-dir", str(fmu_dir)]


def c_spacing_too_fine(tmp, fmu_dir, cp):
    pts = [(0.005 * i, 0.001 * math.sin(0.5 * i)) for i in range(2001)]      # 10 m of points
    files = measured(_csv(pts), "\nspacing = 0.00001")
    return _scenario(tmp, files["s.toml"], {"p.csv": files["p.csv"]}) + ["--fmu-dir", str(fmu_dir)]


def _untouched(tmp):
    return (tmp / "victim.txt").read_text() == VICTIM_TEXT


def _no_marker(tmp):
    return not (tmp / "MARKER").exists()


def _nothing_written(tmp):
    return not (tmp / "o" / "results.csv").exists()


# id, case, exit status, message (regex), what must hold on disk afterwards
CASES = [
    ("evil pickle checkpoint", c_evil_pickle_checkpoint, 2, r"EVIL\.pkl: not a weldcosim checkpoint", _no_marker),
    ("evil pickle checkpoint, --trust", c_evil_pickle_checkpoint_trusted, 2, r"EVIL\.pkl: not a weldcosim checkpoint",
     _no_marker),
    ("checkpoint not signed with our key", c_unsigned_checkpoint, 2, r"c\.wcp: the checkpoint does not verify.*--trust",
     _nothing_written),
    ("pickled object in a checkpoint, --trust", c_pickled_object_inside_trusted, 2,
     r"c\.wcp: meta\.npy: an array of Python objects \(a pickle\): refused", _no_marker),
    ("checkpoint array claiming 10^12 values", c_huge_claim, 2, r"c\.wcp: rows\.npy: claims 1000000000000 values",
     _nothing_written),
    ("checkpoint without its step", c_missing_key, 2, r"c\.wcp: meta\.step: expected a whole number.*missing",
     _nothing_written),
    ("checkpoint step as a string", c_wrong_type, 2, r"c\.wcp: meta\.step: expected a whole number.*'100'",
     _nothing_written),
    ("checkpoint without a state", c_missing_state, 2, r"c\.wcp: state__sensor: expected an array.*missing",
     _nothing_written),
    ("checkpoint with a NaN output", c_nan_output, 2,
     r"c\.wcp: out__plant: expected finite outputs, found '1 NaN or infinite'", _nothing_written),
    ("checkpoint step past the end", c_step_past_the_end, 2, r"c\.wcp: meta\.step: expected a step from 0 to 199",
     _nothing_written),
    ("truncated checkpoint, --trust", c_truncated_checkpoint, 2, r"c\.wcp: cannot read the checkpoint \(truncated",
     _nothing_written),
    ("an FMU changed since the checkpoint", c_fmu_changed_since, 2,
     r"c\.wcp: sensor: the FMU .*Sensor\.fmu has SHA-256 [0-9a-f]{64}, the checkpoint recorded (ab){32}",
     _nothing_written),
    ("symlinked lock file", c_symlinked_lock, 2, r"o/\.weldcosim\.lock: is a symbolic link .*refusing", _untouched),
    ("symlinked results.csv", c_symlinked_results, 2, r"o/results\.csv: is a symbolic link", _untouched),
    ("symlinked output directory", c_symlinked_output_dir, 2, r"output directory .*/o: is a symbolic link",
     lambda tmp: not any((tmp / "elsewhere").iterdir())),
    ("symlinked spec.json in a sweep", c_symlinked_sweep_spec, 2, r"runs/000/spec\.json: is a symbolic link",
     _untouched),
    ("new-component through a dangling link", c_new_component_dangling_link, 2, r"mine/README\.md: is a symbolic link",
     lambda tmp: not (tmp / "outside.md").exists() and not (tmp / "mine" / "my_sensor.py").exists()),
    ("build through a link", c_build_through_a_link, 2, r"b/Sensor\.fmu: is a symbolic link", _untouched),
    ("export through a link", c_export_through_a_link, 2, r"x\.ssp: is a symbolic link", _untouched),
    ("SSP component ../x.fmu", c_ssp_source_outside, 2,
     r"x\.ssp: component 'sensor': FMU source '\.\./x\.fmu' lies outside the archive.*--allow-external-fmus",
     _nothing_written),
    ("SSP component at an absolute path", c_ssp_absolute_source, 2, r"component 'sensor': FMU source '/.*' lies outside",
     _nothing_written),
    ("SSP zip bomb", c_ssp_zip_bomb, 2, r"bomb\.ssp: SSP archive of 600 MiB uncompressed.*at most 512 MiB",
     _nothing_written),
    ("SSP with a corrupt member", c_ssp_corrupt_member, 2, r"c\.ssp: not a readable SSP archive \(a corrupt zip",
     _nothing_written),
    ("SSP with an encrypted member", c_ssp_encrypted_member, 2,
     r"e\.ssp: not a readable SSP archive \(a corrupt zip: RuntimeError", _nothing_written),
    ("FMU with an unknown compression", c_fmu_unknown_compression, 2,
     r"Odd\.fmu: not a readable FMU \(a corrupt zip: NotImplementedError", _nothing_written),
    ("FMU without its slave module: run", c_fmu_without_slave_module_run, 2,
     r"NoSlave\.fmu: resources/slavemodule\.txt names the Python module '\w+', but resources/ has no", _nothing_written),
    ("FMU without its slave module: validate", c_fmu_without_slave_module_validate, 2,
     r"NoSlave\.fmu: resources/slavemodule\.txt names", None),
    ("FMU without its slave module: check-fmu", c_fmu_without_slave_module_check, 2,
     r"NoSlave\.fmu: resources/slavemodule\.txt names", None),
    ("FMU that is a corrupt zip", c_fmu_corrupt_zip, 2, r"Bad\.fmu: (FMU: member .* is corrupt|not a readable FMU)",
     _nothing_written),
    ("a clothoid of 900,000 pieces", c_long_clothoid, 2, r"segments\[0\]: this clothoid .*MAX_PIECES = 100000",
     _nothing_written),
    ("a 200 m seam", c_seam_too_long, 2, r"segments\[0\]: the seam is 200 m long.*MAX_LENGTH = 100 m",
     _nothing_written),
    ("seam files that multiply", c_nested_seam_files, 2, r"\.toml: seam\.pieces\[\d+\]\.file: more than "
     r"MAX_SEAM_FILE_READS = 256", _nothing_written),
    ("100,001 measured points", c_too_many_points, 2, r"p\.csv: 100001 points: expected at most "
     r"MAX_MEASURED_POINTS = 100000", _nothing_written),
    ("a 10 m measured seam at 0.01 mm", c_spacing_too_fine, 2, r"seam\.spacing: .*MAX_SEAM_PIECES = 100000",
     _nothing_written),
]


@pytest.mark.parametrize("name, case, code, message, kept", [pytest.param(*c, id=c[0]) for c in CASES])
def test_refused_input(tmp_path, capsys, fmu_dir, real_checkpoint, name, case, code, message, kept):
    argv = case(tmp_path, fmu_dir, real_checkpoint)
    capsys.readouterr()
    rc = main(argv)
    cap = capsys.readouterr()
    assert rc == code, cap.err + cap.out
    assert "Traceback" not in cap.err + cap.out
    errors = [ln for ln in cap.err.splitlines() if ln.startswith("error:")]
    assert len(errors) == 1, cap.err                      # one message
    assert re.search(message, errors[0]), errors[0]
    assert str(tmp_path) in errors[0]                     # naming the file
    if kept is not None:
        assert kept(tmp_path), errors[0]


def test_the_security_table_is_counted_and_documented():
    assert len(CASES) == 34
    doc = (ROOT / "docs" / "errors.md").read_text()
    assert "## Files and services we refuse (exit status 2)" in doc
    for phrase in ("does not verify", "--trust", "SHA-256", "symbolic link", "--allow-external-fmus", "zip bomb",
                   "slavemodule.txt", "MAX_PIECES", "MAX_LENGTH", "MAX_SEAM_FILE_READS", "MAX_MEASURED_POINTS",
                   "MAX_SEAM_PIECES", "MAX_ARCHIVE_BYTES", "corrupt zip", "meta.step", "weldcosim-tmp-"):
        assert phrase in doc, phrase


# --- the attacks, shown failing -----------------------------------------------------------------------
def test_an_evil_checkpoint_writes_no_marker_even_with_trust(tmp_path, capsys):
    evil = tmp_path / "EVIL.pkl"
    evil.write_bytes(_evil_pickle(tmp_path))
    for extra in ([], ["--trust"]):
        assert main(["resume", str(evil), *extra]) == 2
        assert not (tmp_path / "MARKER").exists()
    # the same pickle behind a valid header and a valid HMAC: still data only
    evil.write_bytes(_signed(_evil_pickle(tmp_path)))
    assert main(["resume", str(evil)]) == 2
    assert not (tmp_path / "MARKER").exists()
    assert "Traceback" not in capsys.readouterr().err


def test_no_pickle_load_anywhere_in_the_package():
    for p in (ROOT / "weldcosim").rglob("*.py"):
        text = p.read_text()
        assert "pickle.load" not in text and "import pickle" not in text, p


def test_the_key_is_private_and_a_resume_of_our_own_verifies(tmp_path, fmu_dir, real_checkpoint):
    key = user_key()
    path = tmp_path / "cache" / "weldcosim" / "checkpoint.key"
    assert path.is_file() and (path.stat().st_mode & 0o777) == 0o600 and len(key) == 32
    from weldcosim.checkpoint import load_checkpoint
    (tmp_path / "c.wcp").write_bytes(_signed(real_checkpoint))
    cp = load_checkpoint(tmp_path / "c.wcp")
    assert cp["verified"] and cp["step"] == 100 and cp["n_steps"] == 200
    path.chmod(0o644)                                  # readable by others: refused, not used
    from weldcosim.scenario import ScenarioError
    with pytest.raises(ScenarioError, match="mode 0600"):
        load_checkpoint(tmp_path / "c.wcp")


def test_a_symlinked_lock_leaves_its_target_untouched(tmp_path, fmu_dir, capsys):
    victim = _victim(tmp_path)
    (tmp_path / "o").mkdir()
    (tmp_path / "o" / ".weldcosim.lock").symlink_to(victim)
    assert main(["run", str(STRAIGHT), "--stop", "0.5", "--out", str(tmp_path / "o"), "--fmu-dir", str(fmu_dir)]) == 2
    assert victim.read_text() == VICTIM_TEXT
    assert "symbolic link" in capsys.readouterr().err


def test_atomic_writes_refuse_links_and_leave_no_temporary_file(tmp_path):
    victim = _victim(tmp_path)
    link = tmp_path / "summary.json"
    link.symlink_to(victim)
    for write in (lambda: safeio.write_json(link, {"a": 1}), lambda: safeio.write_text(link, "x"),
                  lambda: safeio.write_new(link, "x")):
        with pytest.raises(safeio.UnsafePathError, match="summary.json: is a symbolic link"):
            write()
    assert victim.read_text() == VICTIM_TEXT
    with pytest.raises(safeio.UnsafePathError):
        safeio.open_nofollow(link, os.O_WRONLY | os.O_TRUNC)
    assert victim.read_text() == VICTIM_TEXT
    safeio.write_json(tmp_path / "ok.json", {"a": 1})
    assert json.loads((tmp_path / "ok.json").read_text()) == {"a": 1}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ok.json", "summary.json", "victim.txt"]


def test_stale_temporary_directories_are_removed_once_their_process_is_gone(tmp_path):
    import subprocess
    import sys
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True,
                          text=True).stdout.strip()
    stale = tmp_path / f"{safeio.TEMP_PREFIX}{dead}-ssp-abc"
    live = tmp_path / f"{safeio.TEMP_PREFIX}{os.getppid()}-ssp-def"
    other = tmp_path / "someone-elses"
    for d in (stale, live, other):
        d.mkdir()
        (d / "big.bin").write_bytes(b"x" * 1000)
    removed = safeio.clean_stale_temp_dirs(tmp_path)
    assert removed == [stale] and not stale.exists() and live.exists() and other.exists()


def test_a_killed_ssp_run_leaves_nothing_after_the_next_start(tmp_path, fmu_dir):
    import signal
    import subprocess
    import sys
    import time
    ssp = tmp_path / "s.ssp"
    assert main(["export", str(STRAIGHT), "-o", str(ssp), "--fmu-dir", str(fmu_dir)]) == 0   # 80 s simulated
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    env = dict(os.environ, TMPDIR=str(tmp), PYTHONPATH=str(ROOT))
    proc = subprocess.Popen([sys.executable, "-m", "weldcosim", "run", str(ssp), "--out", str(tmp_path / "o")],
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        for _ in range(600):                   # until it has extracted the archive
            if any(p.name.startswith(safeio.TEMP_PREFIX) for p in tmp.iterdir()) or proc.poll() is not None:
                break
            time.sleep(0.05)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    left = [p for p in tmp.iterdir() if p.name.startswith(safeio.TEMP_PREFIX)]
    assert left, "the run ended before it extracted anything"
    subprocess.run([sys.executable, "-m", "weldcosim", "--version"], env=env, capture_output=True)
    subprocess.run([sys.executable, "-m", "weldcosim", "run", str(tmp_path / "missing.toml")], env=env,
                   capture_output=True)
    assert not [p for p in tmp.iterdir() if p.name.startswith(safeio.TEMP_PREFIX)]


def test_an_ssp_with_a_component_outside_runs_only_when_allowed(tmp_path, fmu_dir, capsys):
    p = _ssp(tmp_path, fmu_dir, lambda t: t.replace('source="resources/Sensor.fmu"', 'source="../x.fmu"'))
    (tmp_path / "x.fmu").write_bytes((fmu_dir / "Sensor.fmu").read_bytes())
    assert main(["run", str(p), "--out", str(tmp_path / "o")]) == 2
    assert not (tmp_path / "o" / "results.csv").exists()
    assert main(["run", str(p), "--out", str(tmp_path / "o"), "--allow-external-fmus"]) == 0
    assert (tmp_path / "o" / "results.csv").is_file()


def test_an_unauthenticated_client_is_refused_by_the_sweeps_local_cluster():
    pytest.importorskip("distributed", reason="the test extra installs dask[distributed]")
    pytest.importorskip("cryptography", reason="the dask extra installs cryptography")
    import asyncio
    import socket
    from distributed import Client
    from distributed.security import Security
    from weldcosim.sweep import local_cluster
    with local_cluster(1) as cluster:
        address = cluster.scheduler_address
        assert address.startswith("tls://127.0.0.1:")
        assert cluster.dashboard_link.startswith("http://127.0.0.1:")
        with Client(cluster, security=cluster.security) as ours:          # the sweep's own client works
            assert ours.submit(sum, [1, 2]).result() == 3
            workers = list(ours.scheduler_info()["workers"])
        assert workers and all(w.startswith("tls://127.0.0.1:") for w in workers)
        host, port = address[len("tls://"):].rsplit(":", 1)
        for attempt in ({"address": address.replace("tls://", "tcp://")},        # plain TCP
                        {"address": address, "security": Security.temporary()}):  # a certificate of its own
            with pytest.raises(Exception):
                c = Client(**attempt, timeout=5)
                c.close()
        # a raw connection gets nothing from the scheduler but a closed TLS handshake
        with socket.create_connection((host, int(port)), timeout=5) as s:
            s.sendall(b"\x00" * 64)
            s.settimeout(5)
            try:
                data = s.recv(1024)
            except (ConnectionResetError, socket.timeout):
                data = b""
            assert b"distributed" not in data


@pytest.mark.slow
def test_a_10_m_measured_seam_at_1_mm_loads_without_gigabytes(tmp_path):
    import resource
    from weldcosim import scenario as sc
    pts = [(0.001 * i, 0.002 * math.sin(0.001 * i)) for i in range(10001)]
    files = measured(_csv(pts), "\nspacing = 0.001")
    (tmp_path / "s.toml").write_text(files["s.toml"])
    (tmp_path / "p.csv").write_text(files["p.csv"])
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    s = sc.load(tmp_path / "s.toml")
    grown = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before        # KiB on Linux
    assert len(s.seam.segments) == 10000 and s.seam.length == pytest.approx(10.0, rel=1e-3)
    assert grown < 1024 * 1024, grown                  # under 1 GiB (a points x samples matrix took 15 GiB)


def test_an_external_tls_scheduler_takes_the_certificates_on_the_command_line(tmp_path, fmu_dir, capsys):
    pytest.importorskip("distributed", reason="the test extra installs dask[distributed]")
    pytest.importorskip("cryptography", reason="the dask extra installs cryptography")
    from distributed import LocalCluster
    from distributed.security import Security
    sec = Security.temporary()          # holds the PEM texts: written out as a cluster's files would be
    pem = {}
    for name, text in (("ca", sec.tls_ca_file), ("cert", sec.tls_client_cert), ("key", sec.tls_client_key)):
        pem[name] = tmp_path / f"{name}.pem"
        pem[name].write_text(text)
    (tmp_path / "sw.toml").write_text(SWEEP.format(base=STRAIGHT))
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, protocol="tls", host="127.0.0.1",
                      dashboard_address=None, security=sec) as cluster:
        argv = ["sweep", str(tmp_path / "sw.toml"), "--engine", "dask", "--scheduler", cluster.scheduler_address,
                "--fmu-dir", str(fmu_dir)]
        capsys.readouterr()
        assert main([*argv, "--out", str(tmp_path / "no")]) == 2           # without them: one message
        err = capsys.readouterr().err
        assert "cannot connect" in err and "--tls-ca-file" in err and "Traceback" not in err
        assert not (tmp_path / "no" / "sweep.csv").exists()
        assert main([*argv, "--out", str(tmp_path / "yes"), "--tls-ca-file", str(pem["ca"]), "--tls-cert",
                     str(pem["cert"]), "--tls-key", str(pem["key"])]) == 0
    assert len((tmp_path / "yes" / "sweep.csv").read_text().splitlines()) == 3
    assert main(["sweep", str(tmp_path / "sw.toml"), "--tls-cert", str(pem["cert"])]) == 2   # only with --scheduler
