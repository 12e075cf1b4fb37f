"""build_fmus.py: builds, skips what is up to date, validates, detects stale FMUs."""
import shutil
import subprocess
import sys
from pathlib import Path

from weldcosim.build import PACKAGE_DIR, is_up_to_date, source_hash
from weldcosim.contract import ROLES

ROOT = Path(__file__).resolve().parent.parent     # the checkout these tests belong to


def test_build_script_builds_validates_and_skips(tmp_path):
    cmd = [sys.executable, str(ROOT / "build_fmus.py"), "--out", str(tmp_path), "--check"]
    first = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert first.returncode == 0, first.stderr
    # every role's built-in component and the two shipped replacements
    names = sorted([f"{r.model_name}.fmu" for r in ROLES.values()] + ["KanayamaController.fmu", "RollerSensor.fmu"])
    assert first.stdout.count("built") == len(names) and first.stdout.count("valid ") == len(names)
    assert sorted(p.name for p in tmp_path.glob("*.fmu")) == names
    second = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert second.stdout.count("up to date") == len(names)


def test_a_changed_law_makes_the_fmus_stale(tmp_path, fmus):
    out = fmus["plant"].parent
    assert is_up_to_date("plant", out)
    laws = tmp_path / "laws"
    shutil.copytree(PACKAGE_DIR / "laws", laws)
    assert source_hash("plant", laws) == source_hash("plant")
    (laws / "platform.py").write_text((laws / "platform.py").read_text() + "\n# a change\n")
    assert source_hash("plant", laws) != source_hash("plant")
    assert not is_up_to_date("plant", out, laws_dir=laws)


def test_assemble_builds_only_the_shipped_components_a_scenario_plays(fmu_dir, fmus, tmp_path, monkeypatch):
    from weldcosim import assembly
    from weldcosim import scenario as sc
    asked = []
    real = assembly.build_all
    monkeypatch.setattr(assembly, "build_all",
                        lambda out, roles=None, **kw: asked.append(roles) or real(out, roles=roles, **kw))
    mine = shutil.copy(fmus["plant"], tmp_path / "MyPlant.fmu")      # a replacement file: not built
    s = sc.load(sc.DEFAULT_SCENARIO).with_overrides({"components.plant.fmu": str(mine),
                                                     "components.sensor.component": "roller_sensor"})
    system = assembly.assemble(s, fmu_dir)
    assert asked == [["roller_sensor" if r == "sensor" else r for r in ROLES if r != "plant"]]
    assert system.instances["plant"].path == Path(mine).resolve()
    assert system.instances["sensor"].path.name == "RollerSensor.fmu"
    assert set(system.instances) == set(s.components)
    assert assembly.build_shipped(fmu_dir, fmi=2) == fmu_dir and asked[-1] is None    # no scenario: every one
