#!/usr/bin/env python3
"""Other hosts beside our master: macro steps per second, the difference to our master, and
the largest stable step of each coupling scheme for the paper's Case 1 and Case 2.

    python benchmarks/bench_hosts.py [--stop T] [--stability]

Exports both cases (weldcosim.export), runs them in libcosim (SSP and OSP) and ecos through
tests/host_run.py in subprocesses, and our master with the matching scheme (Jacobi; our
Gauss-Seidel for comparison).  --stability runs 30 s of each case at growing H with each
scheme and prints the largest H whose run completes with max |R-E| after 10 s below 1 mm
with our master (libcosim and ecos step as our Jacobi does and agree with it to round-off, so
their limit is our Jacobi's; docs/hosts.md says how that was checked).  Jacobi is measured with
the controllers told the coupling (run.scheme = jacobi: what `weldcosim export --scheme jacobi`
writes, docs/model.md §8.9) and not told (an export without --scheme).  --no-speed leaves out
the speed runs.  Prints figures; asserts nothing.
"""
import argparse
import json
import math
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from weldcosim import scenario
from weldcosim.export import export_system
from weldcosim.export.osp import write_osp
from weldcosim.export.ssp import write_ssp
from weldcosim.master import Master

HOST_RUN = Path(__file__).resolve().parent.parent / "tests" / "host_run.py"
COLUMNS = ["plant.x_E", "plant.y_E", "sensor.x_R", "sensor.y_R"]


def _case(name, h, stop, scheme=None):
    # with scheme, run.scheme: the controllers are told the coupling (docs/model.md §8.9)
    return scenario.load(scenario.SCENARIO_DIR / f"{name}.toml").with_overrides(
        {"run.step": h, "run.stop": stop, "run.output_interval": None, **({"run.scheme": scheme} if scheme else {})})


def host(name, path, h, stop, sample):
    run = subprocess.run([sys.executable, str(HOST_RUN), name, str(path), str(h), str(stop), str(sample)],
                         capture_output=True, text=True, timeout=3600)
    if run.returncode != 0:
        return None
    return json.loads(next(line[7:] for line in run.stdout.splitlines() if line.startswith("RESULT ")))


def tracking(name, h, scheme, stop=30.0, told=True):
    """(max |R-E| after 10 s [m], None), or (None, where and why) when the run stops early (``told``: the
    controllers know the scheme)."""
    s = _case(name, h, stop, scheme if told else None)
    r = Master(s.system(), h, scheme=scheme, output_interval=None, log=lambda *a: None).run(stop)
    if not r.completed:
        return None, f"stopped at {r.time:.3g} s: {r.instance}: {(r.reason or '')[:100]}"
    d = r.data[r.data["time"] >= 10.0]
    return float(np.hypot(d["sensor.x_R"] - d["plant.x_E"], d["sensor.y_R"] - d["plant.y_E"]).max()), None


def speed(stop):
    h = 0.001
    tmp = Path(tempfile.mkdtemp(prefix="weldcosim-bench-hosts-"))
    for name in ("paper_case1", "paper_case2"):
        s = _case(name, h, stop)
        ex = export_system(s)
        ssp, osp = write_ssp(ex, tmp / f"{name}.ssp"), write_osp(ex, tmp / name).parent
        print(f"\n{name}, H = 1 ms, {stop:g} s simulated ({int(round(stop / h))} macro steps)")
        for scheme in ("jacobi", "gauss-seidel"):
            t0 = time.perf_counter()
            r = Master(s.system(), h, scheme=scheme, output_interval=1.0).run(stop).raise_for_status()
            print(f"  ours ({scheme:12s}) {r.steps / r.timings.loop:8.0f} steps/s (loop {r.timings.loop:.2f} s, "
                  f"whole run {time.perf_counter() - t0:.2f} s)")
            if scheme == "jacobi":
                ours = r.data.set_index(r.data["time"].round(9))
        for hname, path in (("libcosim-ssp", ssp), ("libcosim-osp", osp), ("ecos", ssp)):
            got = host(hname, path, h, stop, 1.0)
            if got is None:
                print(f"  {hname:19s} FAILED")
                continue
            rows = np.array(got["rows"])
            diff = np.abs(rows[:, 1:] - ours.loc[np.round(rows[:, 0], 9), COLUMNS].to_numpy()).max()
            print(f"  {hname:19s} {got['steps'] / got['wall_s']:8.0f} steps/s (loop {got['wall_s']:.2f} s, with "
                  f"its sampling every 1 s); max |difference| to our Jacobi {diff:.2e} m")


def stability():
    steps = [0.001, 0.002, 0.005, 0.008, 0.01, 0.02, 0.05, 0.1, 0.13, 0.15, 0.2, 0.3, 0.5, 1.0]
    print("\nlargest stable H (30 s; completes and max |R-E| after 10 s < 1 mm):")
    for name in ("paper_case1", "paper_case2"):
        for scheme, told in (("gauss-seidel", True), ("jacobi", True), ("jacobi", False)):
            label = f"{scheme}{'' if told else ' (not told)'}"
            ok, last = None, None
            t0 = time.perf_counter()
            for h in steps:
                e, why = tracking(name, h, scheme, told=told)
                if e is None or e > 1e-3:
                    shown = "-" if last is None else f"{last * 1e3:.3f} mm"
                    print(f"  {name} {label:23s}: stable up to H = {ok} s (max |R-E| {shown}), "
                          f"not at {h} s ({why if e is None else f'{e * 1e3:.2f} mm'}) "
                          f"[{time.perf_counter() - t0:.0f} s]", flush=True)
                    break
                ok, last = h, e
            else:
                print(f"  {name} {label:23s}: stable at every H tried, up to {ok} s (max |R-E| {last * 1e3:.3f} mm) "
                      f"[{time.perf_counter() - t0:.0f} s]", flush=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], allow_abbrev=False)
    ap.add_argument("--stop", type=float, default=20.0, help="simulated time of the speed runs [s]")
    ap.add_argument("--stability", action="store_true", help="also search the largest stable step")
    ap.add_argument("--no-speed", action="store_true", help="leave out the speed runs")
    args = ap.parse_args()
    print(f"Python {platform.python_version()}, {platform.machine()}, {os.cpu_count()} cores, "
          f"load {os.getloadavg()[0]:.2f}")
    if not args.no_speed:
        speed(args.stop)
    if args.stability:
        stability()


if __name__ == "__main__":
    main()
