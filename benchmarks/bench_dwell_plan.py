#!/usr/bin/env python3
"""seam_standoff through dwells: the planned placement on seams where the reference stops or slows.

    python benchmarks/bench_dwell_plan.py [--cases box_standoff,arcs_1mm] [--steps 0.01,0.02,0.05]
                                          [--schemes gauss-seidel,jacobi] [--plan default|local|arc]

Runs the monolithic oracle (``monolithic.simulate``, bit-identical to the FMUs) in mode
``seam_standoff`` on the seams of docs/model.md §6.7 (the shipped box, corner, zig-zag and
polyline seams, 1 mm arcs, 30/90 deg kinks) and prints per run: completed (watchdog), theta_2
range [deg], the least wheel clearance to the whole seam [mm], max |e_2| and max |e_3| after the
start [mm, deg], the largest wheel speed [rad/s], and whether the plan was followed.
``--plan local`` forces §6.5's local law (``plan_ahead = false``); ``--plan arc`` is only
meaningful on a tree where the arc-length plan exists.  Asserts nothing.
"""
import argparse
import platform
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

EXTRA = {
    "arcs_1mm": ('x0 = 0.0\ny0 = 0.0\nphi0 = 0.0\nsegments = [{ type = "line", length = 0.08 }, '
                 '{ type = "arc", radius = 0.001, angle_deg = 90 }, { type = "line", length = 0.06 }, '
                 '{ type = "arc", radius = 0.001, angle_deg = -90 }, { type = "line", length = 0.06 }]'),
    "arcs_5mm": ('x0 = 0.0\ny0 = 0.0\nphi0 = 0.0\nsegments = [{ type = "line", length = 0.08 }, '
                 '{ type = "arc", radius = 0.005, angle_deg = 90 }, { type = "line", length = 0.06 }, '
                 '{ type = "arc", radius = 0.005, angle_deg = -90 }, { type = "line", length = 0.06 }]'),
    "kinks_30_90": 'points = [[0.0, 0.0], [0.08, 0.0], [0.15, 0.04], [0.15, 0.12], [0.25, 0.12]]',
}
SHIPPED = ("box_standoff", "corner_standoff", "zigzag_standoff", "polyline")


def load(name, tmp):
    from weldcosim import scenario
    if name in EXTRA:
        p = Path(tmp) / f"{name}.toml"
        p.write_text(f'name = "{name}"\n[seam]\n{EXTRA[name]}\n[start.on_seam]\n'
                     '[components.platform_controller.parameters]\nmode = "seam_standoff"\n[run]\nstep = 0.01\n')
        return scenario.load(p)
    return scenario.load(scenario.SCENARIO_DIR / f"{name}.toml").with_overrides(
        {"components.platform_controller.parameters.mode": "seam_standoff"})


def figures(s, scheme, h, plan):
    import numpy as np
    from weldcosim import contract, monolithic, results
    over = {"run.scheme": scheme, "run.step": h}
    if plan == "local":
        over["components.platform_controller.parameters.plan_ahead"] = False
    s = s.with_overrides(over)
    from weldcosim.scenario.wiring import role_parameters
    spec = contract.ROLES["platform_controller"]
    p = {**{v.name: v.start for v in spec.by_causality("parameter")}, **role_parameters(s, "platform_controller")}
    planned = "plan" in spec.check(p)
    try:
        df = monolithic.simulate(s, h, record_interval=h, scheme=scheme)
        stopped = ""
    except Exception as exc:          # the watchdog's stop, as the master reports it
        return {"planned": planned, "stopped": f"{type(exc).__name__}: {str(exc)[:60]}"}
    t = df["time"].to_numpy()
    late = t > 0.0
    side = p.get("side", "right")
    clear = min(results.seam_distance(w, s.seam, side=side)[0].min() for w in results.wheel_contacts(df, p["b"]))
    th2 = np.degrees(df["plant.theta_2"].to_numpy())
    e2 = np.abs(df["sensor.e_2"].to_numpy())[late].max()
    e3 = np.degrees(np.abs(df["sensor.e_3"].to_numpy()))[late].max()
    w = np.abs(df[["platform_controller.omega_rW", "platform_controller.omega_lW"]].to_numpy()).max()
    return {"planned": planned, "stopped": stopped, "done": t[-1] >= s.stop - h, "th2": (th2.min(), th2.max()),
            "clear": clear, "e2": e2, "e3": e3, "w": w}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], allow_abbrev=False)
    ap.add_argument("--cases", default=",".join(SHIPPED + tuple(EXTRA)))
    ap.add_argument("--steps", default="0.01,0.02,0.05")
    ap.add_argument("--schemes", default="gauss-seidel,jacobi")
    ap.add_argument("--plan", default="default", choices=("default", "local"))
    args = ap.parse_args()
    print(f"# {platform.processor() or platform.machine()}, Python {platform.python_version()}; plan = {args.plan}")
    print("| seam | scheme | H [ms] | plan | completed | theta_2 [deg] | wheel clearance [mm] | "
          "max e_2 [mm] | max e_3 [deg] | max wheel [rad/s] |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.cases.split(","):
            s = load(name, tmp)
            for scheme in args.schemes.split(","):
                for h in (float(x) for x in args.steps.split(",")):
                    f = figures(s, scheme, h, args.plan)
                    if f.get("stopped"):
                        print(f"| {name} | {scheme} | {1e3 * h:g} | {f['planned']} | no: {f['stopped']} |||||| ")
                        continue
                    print(f"| {name} | {scheme} | {1e3 * h:g} | {'plan' if f['planned'] else 'local'} | "
                          f"{'yes' if f['done'] else 'no'} | {f['th2'][0]:.1f}–{f['th2'][1]:.1f} | "
                          f"{1e3 * f['clear']:.0f} | {1e3 * f['e2']:.3f} | {f['e3']:.2f} | {f['w']:.2f} |",
                          flush=True)


if __name__ == "__main__":
    main()
