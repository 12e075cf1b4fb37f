"""The compiled laws the FMUs carry (weldcosim/compiled.py): present, loaded, bit-identical to the
Python laws, and a fallback to those where they cannot be built or loaded."""
import logging
import os
import sys
import sysconfig

import numpy as np
import pytest

from weldcosim import compiled, scenario
from weldcosim.build import build_all, fmu_path
from weldcosim.contract import ROLES
from weldcosim.master import Master
from weldcosim.paths import PACKAGE_DIR

LAWS = PACKAGE_DIR / "laws"


def _require_compiler():
    """Skip where this machine cannot compile, naming why, except in CI (CI=true): there it fails."""
    why = compiled.unavailable()
    if why is None:
        return
    if os.environ.get("CI", "").lower() == "true":
        pytest.fail(f"CI=true and the compiled laws cannot be tested: {why}", pytrace=False)
    pytest.skip(f"compiled laws UNTESTED here: {why}")


def _run(name, fmu_dir, stop, fmi_c=False, scheme="gauss-seidel"):
    s = scenario.load(scenario.SCENARIO_DIR / f"{name}.toml").with_overrides({"run.scheme": scheme})
    res = Master(s.system(fmu_dir), s.step, output_interval=0.01, fmi_c=fmi_c, log=lambda *a: None).run(stop)
    res.raise_for_status()
    return res.data


@pytest.fixture(scope="module")
def pure_fmus(tmp_path_factory):
    d = tmp_path_factory.mktemp("pure_fmus")
    old = os.environ.get(compiled.PURE_ENV)
    os.environ[compiled.PURE_ENV] = "1"
    try:
        build_all(d, log=None)
    finally:
        if old is None:
            del os.environ[compiled.PURE_ENV]
        else:
            os.environ[compiled.PURE_ENV] = old
    return d


def test_the_fmus_carry_the_compiled_laws_and_run_them(fmu_dir):
    _require_compiler()
    names = {role: compiled.carried_by(fmu_path(role, fmu_dir)) for role in ROLES}
    assert set(names.values()) == {compiled.package_name(LAWS)}, names        # one copy, shared by all four
    _run("paper_case1", fmu_dir, 0.05)
    assert compiled.loaded(compiled.package_name(LAWS))
    # the FMUs' own laws modules are the compiled ones (all of them but the pure ones)
    ext = [m for k, m in sys.modules.items() if k.startswith("wcs_manipulator_controller_") and ".laws." in k
           and k.rpartition(".")[2] not in compiled.PURE_MODULES]
    assert ext and all(m.__name__.startswith("wcs_laws_") for m in ext)


def test_fmus_built_with_python_laws_say_so(pure_fmus):
    assert {compiled.carried_by(fmu_path(role, pure_fmus)) for role in ROLES} == {None}


@pytest.mark.parametrize("name, stop, fmi_c, scheme", [
    ("paper_case1", 20.0, False, "gauss-seidel"),
    ("paper_case2", 20.0, True, "gauss-seidel"),          # through the C interface too
    ("circle_standoff", 20.0, False, "jacobi"),
    ("box_standoff", 40.0, False, "gauss-seidel"),        # sharp corners: the dwell, the planned placement
])
def test_compiled_and_python_laws_give_bit_identical_runs(fmu_dir, pure_fmus, name, stop, fmi_c, scheme):
    _require_compiler()
    fast = _run(name, fmu_dir, stop, fmi_c, scheme)
    slow = _run(name, pure_fmus, stop, fmi_c, scheme)
    assert list(fast.columns) == list(slow.columns)
    a, b = fast.to_numpy(dtype=float), slow.to_numpy(dtype=float)
    assert a.shape == b.shape and np.array_equal(a, b, equal_nan=True), \
        f"largest difference {np.nanmax(np.abs(a - b)):.3e}"


def test_an_fmu_whose_compiled_copy_does_not_load_runs_all_its_python_laws():
    namespace = {"__name__": "wcs_fake_0.laws"}
    exec(compiled.alias_code("wcs_laws_not_there", LAWS), namespace)
    assert not [k for k in sys.modules if k.startswith("wcs_fake_0.")]
    assert "tracking" not in namespace


def test_an_fmu_whose_compiled_copy_loads_takes_every_module_from_it():
    _require_compiler()
    carried = compiled.compiled_laws(LAWS)
    name = carried[0].name
    sys.path.insert(0, str(carried[0].parent))
    namespace = {"__name__": "wcs_fake_1.laws"}
    try:
        exec(compiled.alias_code(name, LAWS), namespace)
        modules = [p.stem for p in LAWS.glob("*.py") if p.stem != "__init__"]
        assert all(sys.modules[f"wcs_fake_1.laws.{m}"] is sys.modules[f"{name}.{m}"] for m in modules)
        assert namespace["tracking"].__file__.endswith(".so") or namespace["tracking"].__file__.endswith(".pyd")
    finally:
        sys.path.remove(str(carried[0].parent))
        for k in [k for k in sys.modules if k.startswith("wcs_fake_1.")]:
            del sys.modules[k]


def test_a_failed_compile_leaves_the_python_laws_with_a_warning_naming_why(monkeypatch, tmp_path, caplog):
    if compiled.unavailable() is not None:
        pytest.skip("nothing is compiled here, so nothing can fail")      # the fallback is then the rule
    monkeypatch.setenv(compiled.CACHE_ENV, str(tmp_path / "cache"))

    def fail(*args):
        raise RuntimeError("mypyc exited with 1: a planted failure")
    monkeypatch.setattr(compiled, "_compile", fail)
    monkeypatch.setattr(compiled, "_failed", {})
    monkeypatch.setattr(compiled, "_told", set())
    with caplog.at_level(logging.WARNING, logger="weldcosim"):
        assert compiled.compiled_laws(LAWS) == []
    assert "Python only (the compile failed: mypyc exited with 1: a planted failure)" in caplog.text
    assert compiled.tag(LAWS) == "pure"           # so the FMU's hash says what it carries


def test_a_compile_cleans_up_what_a_killed_one_left(monkeypatch, tmp_path):
    if compiled.unavailable() is not None:
        pytest.skip("nothing is compiled here, so no cache is used")
    monkeypatch.setenv(compiled.CACHE_ENV, str(tmp_path / "cache"))
    monkeypatch.setattr(compiled, "_failed", {})
    monkeypatch.setattr(compiled, "_told", set())
    name = compiled.package_name(LAWS)
    stale = tmp_path / "cache" / f".{name}.99999999"            # a killed compile's staging directory
    (stale / name).mkdir(parents=True)
    (tmp_path / "cache" / name).mkdir()                           # and its copy, never marked BUILT

    def fail(*args):
        raise RuntimeError("stopped here")
    monkeypatch.setattr(compiled, "_compile", fail)
    assert compiled.compiled_laws(LAWS) == []
    assert not stale.exists() and not (tmp_path / "cache" / name).exists()


def test_a_cache_that_cannot_be_written_leaves_the_python_laws_with_a_warning(monkeypatch, tmp_path, caplog):
    if compiled.unavailable() is not None:
        pytest.skip("nothing is compiled here, so no cache is used")
    (tmp_path / "file").write_text("not a directory")
    monkeypatch.setenv(compiled.CACHE_ENV, str(tmp_path / "file" / "cache"))
    monkeypatch.setattr(compiled, "_failed", {})
    monkeypatch.setattr(compiled, "_told", set())
    with caplog.at_level(logging.WARNING, logger="weldcosim"):
        assert compiled.compiled_laws(LAWS) == []          # the build goes on, with the Python laws
    assert f"the cache {tmp_path / 'file' / 'cache'} cannot be used" in caplog.text
    assert compiled.CACHE_ENV in caplog.text


def test_the_environment_variable_asks_for_python_laws(monkeypatch):
    monkeypatch.setenv(compiled.PURE_ENV, "1")
    assert compiled.unavailable() == f"{compiled.PURE_ENV} is set"
    assert compiled.compiled_laws(LAWS) == [] and compiled.tag(LAWS) == "pure"


@pytest.mark.parametrize("name,scheme", [("box_standoff", "jacobi"), ("paper_case2", "gauss-seidel")])
def test_the_monolithic_loop_runs_the_compiled_laws_bit_identical_to_the_python_ones(monkeypatch, name, scheme):
    from weldcosim import monolithic
    _require_compiler()
    s = scenario.load(scenario.SCENARIO_DIR / f"{name}.toml")
    loop, seam, derived = monolithic._laws(s, monolithic._params(s, "platform_controller"))
    assert loop.__name__ == compiled.package_name(LAWS) + ".closed_loop" and loop.__file__.endswith(".so")
    assert compiled.loaded(compiled.package_name(LAWS))
    assert type(seam).__module__.startswith("wcs_laws_")
    if "plan" in derived:         # the loader's plan, in the class the compiled step reads
        assert type(derived["plan"]).__module__.startswith("wcs_laws_")
    fast = monolithic.simulate(s, 0.01, stop=30.0, scheme=scheme)
    monkeypatch.setenv(compiled.PURE_ENV, "1")
    assert monolithic._laws(s, monolithic._params(s, "platform_controller"))[1] is s.seam     # the Python laws
    python = monolithic.simulate(s, 0.01, stop=30.0, scheme=scheme)
    assert list(fast.columns) == list(python.columns) and len(fast) == 3001
    np.testing.assert_array_equal(fast.to_numpy(), python.to_numpy())



@pytest.mark.parametrize("name", ["box_standoff", "paper_case2"])
def test_the_loaders_prediction_runs_the_compiled_laws_as_the_python_ones(monkeypatch, name):
    """The pre-run prediction (docs/model.md §6.9) through the compiled copy: the same figures, field for field."""
    from weldcosim.scenario import case2_check
    _require_compiler()
    s = scenario.load(scenario.SCENARIO_DIR / f"{name}.toml")
    p = {**ROLES["platform_controller"].defaults(), **s.parameters("platform_controller")}
    case2_check._predicted.cache_clear()
    fast = case2_check._prediction(s, p)
    assert type(fast).__module__ == compiled.package_name(LAWS) + ".case2_path"
    monkeypatch.setenv(compiled.PURE_ENV, "1")
    case2_check._predicted.cache_clear()
    python = case2_check._prediction(s, p)
    case2_check._predicted.cache_clear()
    assert type(python).__module__ == "weldcosim.laws.case2_path"
    names = [f for f in vars(python) if not f.startswith("_")]
    assert names and [getattr(fast, f) for f in names] == [getattr(python, f) for f in names]


def test_a_compiled_copy_that_does_not_load_leaves_the_loop_on_the_python_laws(monkeypatch, tmp_path, caplog):
    from weldcosim import monolithic
    name = "wcs_laws_000000000bad"
    package = tmp_path / name / name
    package.mkdir(parents=True)
    (package / "__init__.py").write_text("")
    group = tmp_path / name / f"{name}__mypyc{sysconfig.get_config_var('EXT_SUFFIX')}"
    group.write_bytes(b"not a shared object")       # a damaged copy
    monkeypatch.setattr(compiled, "compiled_laws", lambda laws_dir: [package, group])
    with caplog.at_level(logging.WARNING, logger="weldcosim.compiled"):
        assert compiled.laws() is None
    assert f"the compiled laws in {package} do not load here" in caplog.text and name not in sys.modules
    s = scenario.load(scenario.SCENARIO_DIR / "paper_case1.toml")
    loop, seam, _ = monolithic._laws(s, monolithic._params(s, "platform_controller"))
    assert loop.__name__ == "weldcosim.laws.closed_loop" and seam is s.seam
