"""The component FMUs in another FMI host: libcosim (Open Simulation Platform)."""
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from weldcosim import scenario
from weldcosim.master import Master


@pytest.mark.slow
def test_libcosim_runs_the_four_fmus_like_our_jacobi_master(fmus):
    H, T = 0.001, 4.0
    fmu_dir = fmus["plant"].parent
    # libcosimpy is a test dependency (pip install -e ".[test]"); a missing one fails here
    run = subprocess.run([sys.executable, str(Path(__file__).with_name("libcosim_case1.py")), str(fmu_dir),
                          str(H), str(T)], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-2000:]
    got = json.loads(next(line[7:] for line in run.stdout.splitlines() if line.startswith("RESULT ")))
    assert got["ok"]
    theirs = math.hypot(got["sensor"]["x_R"] - got["plant"]["x_E"], got["sensor"]["y_R"] - got["plant"]["y_E"])
    # libcosim steps every FMU on the previous step's values: our Jacobi scheme
    s = scenario.load(scenario.SCENARIO_DIR / "paper_case1.toml")
    r = Master(s.system(fmu_dir), H, scheme="jacobi").run(T).raise_for_status().data.iloc[-1]
    ours = math.hypot(r["sensor.x_R"] - r["plant.x_E"], r["sensor.y_R"] - r["plant.y_E"])
    assert theirs == pytest.approx(0.40e-3, abs=0.1e-3)        # the paper's 0.4 mm at 4 s
    # libcosim iterates its initialization; ours (Jacobi) reaches the same consistent state
    assert abs(theirs - ours) < 1e-12
