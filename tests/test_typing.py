"""mypy finds nothing in the package (its settings: [tool.mypy] in pyproject.toml), so CI checks the types."""
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_mypy_finds_no_problem_in_the_package(tmp_path):
    pytest.importorskip("mypy", reason="mypy is in the test extra: pip install -e '.[test]'")
    # a cache of its own: a stale cache of another checkout cannot hide a finding
    run = subprocess.run([sys.executable, "-m", "mypy", "--cache-dir", str(tmp_path / "mypy-cache"), "weldcosim"],
                         cwd=ROOT, capture_output=True, text=True, timeout=900)
    out = run.stdout + run.stderr
    assert run.returncode == 0 and "Success: no issues found" in out, out
    assert "error:" not in out, out
