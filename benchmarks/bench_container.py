#!/usr/bin/env python3
"""The whole system as one FMU (weldcosim export --format fmu) in every host beside our
master: the largest difference from our Jacobi run and the macro steps per second.

    python benchmarks/bench_container.py [--stop T] [--fmi 3] [--cases A,B] [--fmpy-only] [--told]

For Case 1, Case 2 and circle_standoff at H = 1 ms: builds the container, runs it in fmpy's
simulate_fmu (Python API, and its command line), libcosim (the bare FMU), ecos (a
one-component SSP, Python API, and its command line with the libpython preload) and our own
master (one component), each in its own process where it is a host, and our master on the
four FMUs with the Jacobi scheme (the reference; in-process fast path).  The difference is
the largest of |x_E|, |y_E|, |x_R|, |y_R| at every 1 s (the ecos command line: at the stop
time it reports, its CSV has 6 decimals: its clock adds H per step and may end one step short).  Steps/s are the host's loop, with its sampling.  Prints
figures; asserts nothing.  --fmi 3 builds the container with an FMI 3.0 interface and runs it
in fmpy and ecos (libcosimpy 0.0.6 crashes on it; our master also runs it, not measured here:
tests/test_container.py::test_our_master_runs_the_fmi3_container).
"""
import argparse
import csv
import json
import os
import platform
import shutil
import stat
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from weldcosim import scenario
from weldcosim.doctor import host_environment
from weldcosim.export import export_system
from weldcosim.export.container import build_container, one_component_ssp
from weldcosim.master import Master
from weldcosim.system import System

HOST_RUN = Path(__file__).resolve().parent.parent / "tests" / "host_run.py"
COLUMNS = ["plant.x_E", "plant.y_E", "sensor.x_R", "sensor.y_R"]
H, SAMPLE = 0.001, 1.0


def host(name, path, stop, *extra):
    run = subprocess.run([sys.executable, str(HOST_RUN), name, str(path), str(H), str(stop), str(SAMPLE), *extra],
                         capture_output=True, text=True, timeout=3600)
    if run.returncode != 0:
        return None, run.stderr.strip().splitlines()[-1:] or ["?"]
    return json.loads(next(line[7:] for line in run.stdout.splitlines() if line.startswith("RESULT "))), None


def diff(rows, ours):
    rows = np.array(rows)
    return np.abs(rows[:, 1:] - ours.loc[np.round(rows[:, 0], 6), COLUMNS].to_numpy()).max()


def diff_xy(rows, ours):
    rows = np.array(rows)
    return np.abs(rows[:, 1:3] - ours.loc[np.round(rows[:, 0], 6), COLUMNS[:2]].to_numpy()).max()


def fmpy_cli(fmu, stop, tmp):
    out = tmp / "fmpy.csv"
    t0 = time.perf_counter()
    run = subprocess.run([str(Path(sys.executable).with_name("fmpy")), "simulate", str(fmu), "--stop-time", str(stop),
                          "--output-interval", str(H), "--output-file", str(out)], capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if run.returncode != 0:
        return None, None
    with out.open() as f:
        rows = [[float(r["time"])] + [float(r[c]) for c in COLUMNS] for r in csv.DictReader(f)]
    every = int(round(SAMPLE / H))
    return rows[every::every], wall                 # wall: the whole process, load and CSV included


def ecos_cli(ssp, stop, tmp):
    import ecospy
    bindir = tmp / "ecos-bin"
    if not bindir.exists():
        shutil.copytree(Path(ecospy.__file__).parent / "binaries", bindir)
    exe = bindir / "ecos"
    exe.chmod(exe.stat().st_mode | stat.S_IXUSR)
    t0 = time.perf_counter()
    run = subprocess.run([str(exe), "simulate", "--path", str(ssp), "--stepSize", str(H), "--stopTime", str(stop),
                          "--parameterSet", "initialValues", "-l", "warn"], cwd=tmp,
                         env={**os.environ, **host_environment()}, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if run.returncode != 0:
        return None, None
    with (tmp / f"{ssp.stem}.csv").open() as f:
        rows = list(csv.reader(f))
    head = [h.strip() for h in rows[0]]
    last = dict(zip(head, (c.strip() for c in rows[-1])))
    return [[float(last["time"])] + [float(last[f"welding::{c}[REAL]"]) for c in COLUMNS]], wall


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], allow_abbrev=False)
    ap.add_argument("--stop", type=float, default=20.0, help="simulated time [s]")
    ap.add_argument("--fmi", type=int, choices=[2, 3], default=2, help="the container's FMI version")
    ap.add_argument("--cases", default="paper_case1,paper_case2,circle_standoff",
                    help="shipped scenarios, comma-separated (the seam_standoff ones: corner_standoff, "
                         "turn_right_standoff, zigzag_standoff, box_standoff)")
    ap.add_argument("--fmpy-only", action="store_true", help="run the container in fmpy's simulate_fmu only")
    ap.add_argument("--told", action="store_true",
                    help="export and run with run.scheme = jacobi: the controllers told the coupling (export "
                         "--scheme jacobi, as weldcosim run --scheme jacobi; docs/model.md §8.9); default: the "
                         "scenario's scheme, as weldcosim export --format fmu without --scheme")
    args = ap.parse_args()
    stop = args.stop
    print(f"Python {platform.python_version()}, {platform.machine()}, {os.cpu_count()} cores, "
          f"load {os.getloadavg()[0]:.2f}; H = 1 ms, {stop:g} s simulated ({int(round(stop / H))} macro steps), "
          f"FMI {args.fmi}.0 container, controllers {'told' if args.told else 'not told'} the coupling")
    tmp = Path(tempfile.mkdtemp(prefix="weldcosim-bench-container-"))
    for name in args.cases.split(","):
        s = scenario.load(scenario.SCENARIO_DIR / f"{name}.toml").with_overrides(
            {"run.step": H, "run.stop": stop, "run.output_interval": None,
             **({"run.scheme": "jacobi"} if args.told else {})})
        r = Master(s.system(), H, scheme="jacobi", output_interval=None).run(stop)
        if not r.completed:
            print(f"\n{name}\n  ours, four FMUs, Jacobi       stopped at t = {r.data['time'].iloc[-1]:g} s: {r.reason}")
            continue
        ours = r.data.set_index(r.data["time"].round(6))      # ecos's CSV has 6 decimals
        print(f"\n{name}\n  ours, four FMUs, Jacobi       {r.steps / r.timings.loop:8.0f} steps/s")
        fmu = build_container(export_system(s), tmp / name / "WeldingSystem.fmu", fmi_version=args.fmi,
                              any_coupling=not args.told)
        ssp = one_component_ssp(fmu, tmp / name / "welding.ssp", H, stop)
        if args.fmpy_only:
            got, err = host("fmpy-fmu", fmu, stop)
            print("  fmpy-fmu                      " + (f"FAILED: {err[0][:100]}" if got is None else
                  f"{got['steps'] / got['wall_s']:8.0f} steps/s; max |difference| {diff(got['rows'], ours):.1e} m "
                  f"(x_E, y_E: {diff_xy(got['rows'], ours):.1e} m)"))
            continue
        if args.fmi == 3:
            for hname, path, extra in (("fmpy-fmu", fmu, ()), ("ecos", ssp, ("container",))):
                got, err = host(hname, path, stop, *extra)
                print(f"  {hname:29s} " + (f"FAILED: {err[0][:100]}" if got is None else
                      f"{got['steps'] / got['wall_s']:8.0f} steps/s; max |difference| {diff(got['rows'], ours):.1e} m"))
            continue
        one = System()
        one.add("welding", fmu)
        t0 = time.perf_counter()
        rr = Master(one, H, output_interval=SAMPLE, log=lambda *a: None).run(stop)
        if rr.completed:
            rows = rr.data[rr.data["time"] > 0][["time"] + [f"welding.{c}" for c in COLUMNS]].to_numpy()
            print(f"  ours, the one FMU             {rr.steps / rr.timings.loop:8.0f} steps/s; "
                  f"max |difference| {diff(rows, ours):.1e} m")
        else:
            print(f"  ours, the one FMU             FAILED: {rr.reason}")
        for hname, path, extra in (("fmpy-fmu", fmu, ()), ("libcosim-fmu", fmu, ("container",)),
                                   ("libcosim-ssp", ssp, ("container",)), ("ecos", ssp, ("container",))):
            got, err = host(hname, path, stop, *extra)
            if got is None:
                print(f"  {hname:29s} FAILED: {err[0][:100]}")
                continue
            print(f"  {hname:29s} {got['steps'] / got['wall_s']:8.0f} steps/s; "
                  f"max |difference| {diff(got['rows'], ours):.1e} m")
        rows, wall = fmpy_cli(fmu, stop, tmp)
        print(f"  fmpy command line             " + ("FAILED" if rows is None else
              f"{int(round(stop / H)) / wall:8.0f} steps/s (whole process); max |difference| {diff(rows, ours):.1e} m"))
        rows, wall = ecos_cli(ssp, stop, tmp / name)
        print(f"  ecos command line (preload)   " + ("FAILED" if rows is None else
              f"{int(round(stop / H)) / wall:8.0f} steps/s (whole process); |difference| at {stop:g} s "
              f"{diff(rows, ours):.1e} m (6 decimals)"))
    shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
