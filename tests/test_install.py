"""The package installs like one: a wheel in a fresh virtual environment runs from anywhere."""
import json
import os
import tomllib
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from weldcosim.contract import ROLES

ROOT = Path(__file__).resolve().parent.parent     # the checkout these tests belong to
# the shipped scenarios run from the installed wheel: a seam read from a CSV (measured, polyline), a
# component of their own (the roller sensor, the Kanayama controller), a planned platform (box_standoff)
RUN_FROM_WHEEL = {"measured", "polyline", "paper_case1_roller", "paper_case1_kanayama", "box_standoff"}
COPY_IGNORE = shutil.ignore_patterns(".git", ".venv", "fmus", "runs", "build", "dist", "*.egg-info",
                                     "__pycache__", ".pytest_cache")


def _snapshot(root):
    """Every file of the checkout (outside .git and caches) with its size and mtime."""
    out = {}
    for dirpath, dirnames, filenames in os.walk(root):
        dirnames[:] = [d for d in dirnames if d not in (".git", ".venv", "__pycache__", ".pytest_cache")]
        for f in filenames:
            p = Path(dirpath, f)
            st = p.stat()
            out[str(p.relative_to(root))] = (st.st_size, st.st_mtime_ns)
    return out


def _run(cmd, timeout=600, **kw):
    r = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, timeout=timeout, **kw)
    assert r.returncode == 0, f"{cmd}\nstdout:\n{r.stdout[-3000:]}\nstderr:\n{r.stderr[-3000:]}"
    return r


@pytest.mark.slow
def test_wheel_installs_in_a_fresh_venv_and_runs_from_an_empty_directory(tmp_path):
    """Build the wheel, install it into a fresh virtual environment, run and validate from an empty cwd.

    The virtual environment is a real one (no ``--system-site-packages``): the wheel's
    dependencies come from the package index, so a dependency missing from
    pyproject.toml fails here. Measured on the development machine (pip's cache warm, the
    machine loaded): building the wheel 3.9 s, creating the venv and installing 22.6 s, the
    validations and runs 59.2 s, the whole test 85.6 s; fast enough not to need
    ``--system-site-packages``.

    The checkout is copied first (pip builds a local directory in place, writing
    build/ and *.egg-info into it); HOME and XDG_CACHE_HOME point into tmp_path, so
    the FMUs go to the per-user cache there, neither into site-packages nor the home
    directory, and the checkout stays untouched.
    """
    t0 = time.perf_counter()
    before = _snapshot(ROOT)
    src = tmp_path / "src"
    shutil.copytree(ROOT, src, ignore=COPY_IGNORE)
    dist = tmp_path / "dist"
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--disable-pip-version-check", "-q",
          "-w", dist, src])
    wheel, = dist.glob("weldcosim-*.whl")
    t_wheel = time.perf_counter()

    venv = tmp_path / "venv"
    _run([sys.executable, "-m", "venv", venv])
    py = venv / ("Scripts/python.exe" if os.name == "nt" else "bin/python")
    exe = venv / ("Scripts/weldcosim.exe" if os.name == "nt" else "bin/weldcosim")
    # --no-compile: pip byte-compiles every module of the dependencies (scipy, pandas, matplotlib: ~15 s of
    # CPU); the runs below compile the ones they import, which is what a user's first run does
    _run([py, "-m", "pip", "install", "--disable-pip-version-check", "--no-compile", "-q", wheel])
    t_install = time.perf_counter()

    home, cache, empty = tmp_path / "home", tmp_path / "cache", tmp_path / "empty"
    for d in (home, cache, empty):
        d.mkdir()
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV", "WELDCOSIM_FMU_DIR")}
    env.update(HOME=str(home), XDG_CACHE_HOME=str(cache), MPLBACKEND="Agg")

    # where the installed package finds its files: inside its own site-packages
    where = _run([py, "-c", "import sys, weldcosim, weldcosim.components.plant as p; from weldcosim import paths; "
                  "print(weldcosim.__file__); print(paths.CHECKOUT); print(paths.SCENARIO_DIR); "
                  "print(paths.COMPONENTS_DIR); print(paths.default_fmu_dir()); "
                  "print(*sorted(f.name for f in paths.SCENARIO_DIR.glob('*.toml')))"],
                 cwd=empty, env=env).stdout.splitlines()
    pkg = Path(where[0]).parent
    assert venv.resolve() in pkg.resolve().parents, where
    assert where[1] == "None"
    assert Path(where[2]) == pkg / "scenarios" and Path(where[3]) == pkg / "components"
    fmu_dir = cache / "weldcosim" / f"fmus-{_version()}"
    assert Path(where[4]) == fmu_dir
    shipped = where[5].split()
    assert shipped == sorted(p.name for p in (ROOT / "scenarios").glob("*.toml")) and "paper_case1.toml" in shipped

    # the default scenario, briefly, from an empty directory
    run = _run([exe, "run", "--stop", "1", "--step", "0.01"], cwd=empty, env=env)
    summary = empty / "runs" / "paper_case1" / "summary.json"
    assert summary.is_file(), run.stdout
    assert '"completed": true' in summary.read_text()
    assert sorted(p.name for p in fmu_dir.glob("*.fmu")) == [
        "ManipulatorController.fmu", "Plant.fmu", "PlatformController.fmu", "Sensor.fmu"]
    assert not list(venv.rglob("*.fmu")), "FMUs were built into the virtual environment"

    # every shipped scenario validates (seams/*.csv came along: measured.toml reads one), and those that
    # read a file or play a component of their own also run (their FMUs built from the wheel); the others'
    # runs are the in-tree tests' (each here cost ~2 s of CPU for nothing the wheel changes); the installed
    # CLI's main in one interpreter for all of them (a process each cost ~2 s of start-up)
    ran = sorted(n for n in shipped if n.removesuffix(".toml") in RUN_FROM_WHEEL)
    assert len(ran) == len(RUN_FROM_WHEEL), ran
    each = ("import sys\nfrom pathlib import Path\nfrom weldcosim.cli import main\n"
            "for f in sorted(Path(sys.argv[1]).glob('*.toml')):\n"
            "    run = f.stem in sys.argv[2].split(',')\n"
            "    print('STATUS', f.name, main(['validate', str(f)]), main(['-q', 'run', str(f), '--stop', '1', "
            "'--step', '0.01']) if run else '-', flush=True)\n")
    out = _run([py, "-c", each, pkg / "scenarios", ",".join(sorted(RUN_FROM_WHEEL))], cwd=empty, env=env).stdout
    statuses = {line.split()[1]: line.split()[2:] for line in out.splitlines() if line.startswith("STATUS ")}
    assert statuses == {name: ["0", "0" if name in ran else "-"] for name in shipped}, out[-3000:]
    for name in ran:
        scenario_name = tomllib.loads((pkg / "scenarios" / name).read_text()).get("name", Path(name).stem)
        summary = json.loads((empty / "runs" / scenario_name / "summary.json").read_text())
        assert summary["completed"] and summary["stop_s"] == 1, (name, summary)
        assert (empty / "runs" / scenario_name / "path.png").is_file(), name
    # a shipped scenario by name, the list of them, and the documents the messages cite
    _run([exe, "run", "paper_case2", "--stop", "1", "--step", "0.01"], cwd=empty, env=env)
    assert json.loads((empty / "runs" / "paper_case2" / "summary.json").read_text())["completed"]
    listed = _run([exe, "scenarios"], cwd=empty, env=env).stdout
    assert all(Path(n).stem in listed for n in shipped), listed
    errors_doc = _run([exe, "docs", "errors"], cwd=empty, env=env).stdout
    assert errors_doc == (src / "docs" / "errors.md").read_text()        # the copy the wheel was built from
    # --fmu-dir chooses another directory
    other = tmp_path / "other_fmus"
    _run([exe, "validate", pkg / "scenarios" / "corner.toml", "--fmu-dir", other], cwd=empty, env=env)
    assert len(list(other.glob("*.fmu"))) == len(ROLES)          # corner.toml plays every built-in one

    assert sorted(os.listdir(empty)) == ["runs"]
    assert _snapshot(ROOT) == before, "the test wrote into the checkout"
    t_end = time.perf_counter()
    print(f"wheel {t_wheel - t0:.1f} s, venv + install {t_install - t_wheel:.1f} s, "
          f"runs {t_end - t_install:.1f} s, total {t_end - t0:.1f} s")


def _version():
    import weldcosim
    return weldcosim.__version__
