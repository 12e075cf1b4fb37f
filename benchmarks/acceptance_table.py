#!/usr/bin/env python3
"""Issue 16's acceptance table: every shipped scenario in its platform mode x {Gauss-Seidel, Jacobi} x H.

    python benchmarks/acceptance_table.py [SCENARIO ...] [--steps 10,50] [--schemes gauss-seidel,jacobi]
                                          [--stop T] [--jobs N] [--fmu-dir DIR] [--json FILE]

Each run is the four FMUs through our master's in-process fast path (weldcosim.runner.run_scenario,
no files, no figures), recording every macro step, so the step metric is per macro step. One Markdown
row per run on stdout, in a fixed order (scenario, H, scheme); progress on stderr. Every figure but one
is the run's own summary.json or verdict: max |R-E| after 10 s, the theta_2 range, the least wheel
clearance to the whole seam on the platform's side, max |e_3| after 10 s (marked "over" with the
verdict's worst where its item torch_angle_error_deg fails), the largest wheel-speed step per macro
step over the whole weld.
The other is the deviation from the exact continuous closed loop
(weldcosim.monolithic.deviation_from_continuous), left out (n/a) where a shipped replacement plays
the plant, the sensor or the manipulator controller, whose continuous loop is not that one.
The figures are deterministic; the wall times on stderr are not. Asserts nothing.
"""
from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from weldcosim import monolithic, scenario
from weldcosim.assembly import build_shipped
from weldcosim.runner import run_scenario

SCHEMES = ("gauss-seidel", "jacobi")
STEPS_MS = (10.0, 50.0)
LATERAL_FROM_S = 1.0
"""From when the lateral error |e_2| counts as "after the start" [s]: a start on the seam has none to decay."""
PATH_ROLES = ("plant", "sensor", "manipulator_controller")      # the continuous loop is theirs (§8.8)
HEADER = ("| scenario | mode | scheme | H [ms] | run | verdict | max \\|R−E\\| after 10 s [mm] | θ2 [deg] | "
          "least wheel clearance [mm] | deviation from the exact loop [mm] | max \\|e_3\\| after 10 s [deg] | "
          "max wheel-speed step [rad/s per step] |\n" + "|---" * 12 + "|")


def load(name: str, scheme: str, h: float, stop: float | None = None) -> scenario.Scenario:
    """The shipped scenario ``name`` at step ``h`` [s] under ``scheme``, recording every step."""
    changes = {"run.step": h, "run.scheme": scheme, "run.output_interval": h}
    if stop is not None:
        changes["run.stop"] = stop
    return scenario.load(scenario.SCENARIO_DIR / f"{name}.toml").with_overrides(changes)


def measure(name: str, scheme: str, h: float, stop: float | None = None, fmu_dir: str | None = None) -> dict:
    """Run one cell of the table and collect its figures (SI units, as the summary has them).

    Returns
    -------
    dict
        ``scenario``, ``mode``, ``scheme``, ``step_s``, ``completed``, ``stopped`` (the summary's, or None),
        ``verdict``, ``expected``, ``R_E_after_10s_max_m`` (None: the run is shorter than 11 s),
        ``theta_2_deg`` (min, max), ``clearance`` (``min_m``, ``wheel``, ``time_s``), ``deviation``
        (``max_m``, ``time_s``; or ``{"n/a": why}``), ``torch_angle_after_10s_max_deg`` (the summary's),
        ``torch_angle_verdict`` (the verdict's item ``torch_angle_error_deg``),
        ``wheel_step_rad_s``, ``wall_s``, ``macro_steps``.
    """
    return measure_scenario(load(name, scheme, h, stop), name, fmu_dir)


def measure_scenario(s: scenario.Scenario, name: str, fmu_dir: str | None = None, deviation: bool = True) -> dict:
    """:func:`measure` of a loaded scenario ``s`` (any seam, not only a shipped one), named ``name``.

    Also returns ``verdict_failed`` (each failed verdict item's worst), ``lateral_after_start_max_m`` (max |e_2| from :data:`LATERAL_FROM_S`, None without rows)
    and ``torch_to_measured_max_m`` (the summary's, measured seams only); ``deviation=False`` leaves out
    the exact continuous loop's (``{"n/a": "not computed"}``).
    """
    pc = s.parameters("platform_controller")
    scheme, h = s.scheme, s.step
    t0 = time.perf_counter()
    res = run_scenario(s, fmu_dir=fmu_dir, figures=False, log=lambda *a: None)
    wall = time.perf_counter() - t0
    sm = res.summary
    late = sm.get("distance_R_E_after_10s_m")
    clear = sm.get("wheel_clearance_to_seam") or {}
    wheel = min(clear, key=lambda w: clear[w]["min_m"]) if clear else None
    replaced = [f"{r}: {c.component or c.fmu}" for r, c in s.components.items() if r in PATH_ROLES and (c.component or c.fmu)]
    deviation = ({"n/a": ", ".join(replaced)} if replaced else {"n/a": "not computed"} if not deviation else
                 monolithic.deviation_from_continuous(s, res.data) if res.data is not None and len(res.data) else
                 {"n/a": "no rows"})
    data = res.data
    lateral = (float(data["sensor.e_2"][data["time"] >= LATERAL_FROM_S].abs().max())
               if data is not None and len(data) and data["time"].iloc[-1] >= LATERAL_FROM_S else None)
    verdict = sm.get("verdict") or {}
    torch = next((it for it in verdict.get("items", ()) if it["name"] == "torch_angle_error_deg"), None)
    return {"scenario": name, "mode": pc.get("mode", "schedule"), "side": pc.get("side", "right"),
            "scheme": scheme, "step_s": h, "completed": sm["completed"], "stopped": sm.get("stopped"),
            "verdict": verdict.get("status"), "expected": verdict.get("expected"),
            "verdict_failed": {it["name"]: it["worst"] for it in verdict.get("items", ()) if not it["ok"]},
            "R_E_after_10s_max_m": late["max"] if late else None,
            "theta_2_deg": (sm["theta_2_deg"]["min"], sm["theta_2_deg"]["max"]) if "theta_2_deg" in sm else None,
            "clearance": {"min_m": clear[wheel]["min_m"], "wheel": wheel, "time_s": clear[wheel]["time_s"]}
            if wheel else None,
            "deviation": deviation,
            "torch_angle_after_10s_max_deg": (sm.get("torch_angle_error_after_10s_deg") or {}).get("max"),
            "torch_angle_verdict": {k: torch[k] for k in ("worst", "time_s", "ok", "limit")} if torch else None,
            "wheel_step_rad_s": sm.get("wheel_speed_max_change_per_step_rad_s"),
            "wall_s": wall, "macro_steps": sm.get("macro_steps"),
            "lateral_after_start_max_m": lateral, "torch_to_measured_max_m": sm.get("torch_to_measured_max_m")}


def _cell(text: str) -> str:
    return " ".join(str(text).split()).replace("|", "\\|")


def format_row(m: dict) -> str:
    """One Markdown table row of :func:`measure`'s figures (lengths in mm, angles in deg)."""
    dash = "—"
    st = m["stopped"]
    run = "completed" if m["completed"] else (
        f"stopped at {st['time_s']:.2f} s ({st['instance'] or st['status']}: {(st['reason'] or '')[:120]})")
    verdict = (m["verdict"] or dash) + (" (expected: fail)" if m["expected"] == "fail" else "")
    late = dash if m["R_E_after_10s_max_m"] is None else f"{1e3 * m['R_E_after_10s_max_m']:.4f}"
    th2 = dash if m["theta_2_deg"] is None else f"{m['theta_2_deg'][0]:.2f} … {m['theta_2_deg'][1]:.2f}"
    c = m["clearance"]
    clear = dash if c is None else f"{1e3 * c['min_m']:.1f} ({c['wheel']}, {c['time_s']:.1f} s)"
    d = m["deviation"]
    dev = f"n/a ({d['n/a']})" if "n/a" in d else f"{1e3 * d['max_m']:.3g} ({d['time_s']:.1f} s)"
    ta, tv = m["torch_angle_after_10s_max_deg"], m["torch_angle_verdict"]
    torch = (dash if ta is None else f"{ta:.3f}") + ("" if tv is None or tv["ok"] else
                                                      f" (verdict: {tv['worst']:.2f} at {tv['time_s']:.1f} s, over)")
    step = dash if m["wheel_step_rad_s"] is None else f"{m['wheel_step_rad_s']:.3f}"
    mode = m["mode"] + (f", {m['side']}" if m["side"] != "right" else "")
    cells = (m["scenario"], mode, m["scheme"], f"{1e3 * m['step_s']:g}", run, verdict, late, th2, clear, dev,
             torch, step)
    return "| " + " | ".join(_cell(x) for x in cells) + " |"


def _measure(args: tuple) -> dict:
    return measure(*args)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], allow_abbrev=False)
    ap.add_argument("scenarios", nargs="*", help="shipped scenario names (default: all)")
    ap.add_argument("--steps", default=",".join(f"{h:g}" for h in STEPS_MS), help="steps H [ms], comma-separated")
    ap.add_argument("--schemes", default=",".join(SCHEMES), help="coupling schemes, comma-separated")
    ap.add_argument("--stop", type=float, help="stop time [s] (default: each scenario's)")
    ap.add_argument("--jobs", type=int, default=1, help="runs at once, each in its own process")
    ap.add_argument("--fmu-dir", help="where the FMUs are built and looked up")
    ap.add_argument("--json", metavar="FILE", help="also write every run's figures as JSON")
    args = ap.parse_args(argv)
    names = args.scenarios or scenario.shipped_names()
    unknown = sorted(set(names) - set(scenario.shipped_names()))
    if unknown:
        ap.error(f"no shipped scenario {', '.join(unknown)}; shipped: {', '.join(scenario.shipped_names())}")
    schemes = [x.strip() for x in args.schemes.split(",") if x.strip()]
    if not set(schemes) <= set(SCHEMES):
        ap.error(f"--schemes {args.schemes}: expected some of {', '.join(SCHEMES)}")
    steps = [float(x) * 1e-3 for x in args.steps.split(",") if x.strip()]
    fmu_dir = args.fmu_dir
    build_shipped(fmu_dir)        # once, before the workers, so that they never build at the same time
    cells = [(n, sc, h, args.stop, fmu_dir) for n in names for h in steps for sc in schemes]
    print(f"{len(cells)} runs on {args.jobs} process(es); Python {platform.python_version()}, "
          f"{os.cpu_count()} cores, load {os.getloadavg()[0]:.2f}", file=sys.stderr, flush=True)
    print(HEADER, flush=True)
    t0 = time.perf_counter()
    rows = []
    with ProcessPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        for i, m in enumerate(pool.map(_measure, cells)):      # in order, each as soon as it and those before are done
            rows.append(m)
            print(format_row(m), flush=True)
            print(f"[{i + 1}/{len(cells)}] {m['scenario']} {m['scheme']} H = {1e3 * m['step_s']:g} ms: "
                  f"{'completed' if m['completed'] else 'stopped'}, {m['macro_steps']} steps in {m['wall_s']:.1f} s "
                  f"(elapsed {time.perf_counter() - t0:.0f} s)", file=sys.stderr, flush=True)
    print(f"done: {len(rows)} runs in {time.perf_counter() - t0:.0f} s wall; load {os.getloadavg()[0]:.2f}",
          file=sys.stderr, flush=True)
    if args.json:
        from weldcosim.safeio import write_json
        write_json(Path(args.json), {"rows": rows})
    return 0


if __name__ == "__main__":
    sys.exit(main())
