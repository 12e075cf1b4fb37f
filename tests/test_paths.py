"""weldcosim.paths: where the shipped files are and where FMUs go; the builder's import rewriting."""
from pathlib import Path

import pytest

from weldcosim import __version__, paths
from weldcosim.build import BuildError, rewrite_imports

ROOT = Path(__file__).resolve().parent.parent


def test_shipped_files_are_found():
    assert (paths.COMPONENTS_DIR / "plant.py").is_file()
    assert paths.DEFAULT_SCENARIO == paths.SCENARIO_DIR / "paper_case1.toml" and paths.DEFAULT_SCENARIO.is_file()
    assert (paths.SCENARIO_DIR / "seams" / "measured_wave.csv").is_file()
    if paths.CHECKOUT is not None:       # the tests run from this checkout: its own files
        assert paths.CHECKOUT == ROOT and paths.SCENARIO_DIR == ROOT / "scenarios"


def test_components_import_as_a_package():
    plant = pytest.importorskip("weldcosim.components.plant",
                                reason="weldcosim.components exists once installed (pip install -e .)")
    from weldcosim.fmu import Component
    assert issubclass(plant.Plant, Component) and plant.Plant.role == "plant"


def test_default_fmu_dir(monkeypatch, tmp_path):
    monkeypatch.setenv("WELDCOSIM_FMU_DIR", str(tmp_path / "mine"))
    assert paths.default_fmu_dir() == tmp_path / "mine"
    monkeypatch.delenv("WELDCOSIM_FMU_DIR")
    if paths.CHECKOUT is not None:
        assert paths.default_fmu_dir() == paths.CHECKOUT / "fmus"
    monkeypatch.setattr(paths, "CHECKOUT", None)          # as installed from a wheel
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    assert paths.default_fmu_dir() == tmp_path / "cache" / "weldcosim" / f"fmus-{__version__}"
    monkeypatch.setenv("XDG_CACHE_HOME", "relative")       # ignored, as the XDG spec says
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert paths.default_fmu_dir() == tmp_path / "home" / ".cache" / "weldcosim" / f"fmus-{__version__}"


def test_component_imports_point_into_the_fmu_package(tmp_path):
    src = tmp_path / "c.py"
    src.write_text('"""from weldcosim.fmu import nothing (a docstring)"""\nimport math\n'
                   "from weldcosim.fmu import Component\nfrom weldcosim.laws import (arm,\n    platform)\n"
                   "from weldcosim import contract\n\ndef f():\n    from weldcosim.laws.seam import Seam\n")
    code = rewrite_imports(src, "wcs_x_123")
    assert "weldcosim.fmu import nothing" in code       # text is not rewritten, imports are
    assert "from wcs_x_123.fmu import Component" in code and "from wcs_x_123.laws import (arm," in code
    assert "from wcs_x_123 import contract" in code and "    from wcs_x_123.laws.seam import Seam" in code


@pytest.mark.parametrize("line, message", [
    ("from .fmi import Component", "relative import"),
    ("import weldcosim.laws.arm", "'import weldcosim.laws.arm'"),
    ("from weldcosim.scenario import load", "weldcosim.scenario, which an FMU does not carry"),
    ("from weldcosim import master", "weldcosim.master, which an FMU does not carry"),
])
def test_imports_an_fmu_cannot_satisfy_are_refused(tmp_path, line, message):
    src = tmp_path / "c.py"
    src.write_text(f"{line}\n")
    with pytest.raises(BuildError, match=message):
        rewrite_imports(src, "wcs_x_123")
