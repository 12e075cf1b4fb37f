"""``weldcosim``: run and check scenarios of the welding mobile manipulator.

    weldcosim run [SCENARIO] [--out DIR] [--fmu-dir DIR] [--step H] [--scheme S] [--stop T]
    weldcosim validate SCENARIO [--fmu-dir DIR]
    weldcosim build [--out DIR] [--force]

Where the FMUs go by default: :func:`weldcosim.paths.default_fmu_dir`.
"""
from __future__ import annotations

import argparse
import math
import dataclasses
import sys
from pathlib import Path

from . import paths
from . import scenario as sc
from .master import MasterError, SimulationError


def _load(path, args=None):
    s = sc.load(path)
    if args is not None:
        changes = {}
        if args.step is not None:
            if not math.isfinite(args.step) or args.step <= 0:
                raise sc.ScenarioError(f"--step: expected a positive number of seconds, found {args.step}")
            changes["step"] = args.step
            if s.output_interval is not None and s.output_interval < args.step:
                changes["output_interval"] = None
            elif s.output_interval is not None:
                every = max(1, round(s.output_interval / args.step))
                changes["output_interval"] = every * args.step
        if args.scheme is not None:
            changes["scheme"] = args.scheme
        if args.stop is not None:
            if not math.isfinite(args.stop) or args.stop <= 0:
                raise sc.ScenarioError(f"--stop: expected a positive number of seconds, found {args.stop}")
            changes["stop"] = args.stop
        s = dataclasses.replace(s, **changes)
    return s


def cmd_run(args):
    from .results import format_summary
    from .runner import ProgressBar, run_scenario
    s = _load(args.scenario, args)
    out = Path(args.out) if args.out else Path.cwd() / "runs" / s.name
    print(f"{s.name}: {s.stop:g} s at H = {1e3 * s.step:g} ms ({s.scheme}), seam {s.seam.length:.3f} m -> {out}")
    bar = ProgressBar(s.name)
    try:
        _, summary = run_scenario(s, out, fmu_dir=args.fmu_dir, progress=bar)
    except SimulationError as exc:
        bar.close()
        print(f"error: the run stopped early: {exc}", file=sys.stderr)
        print(f"results until then are in {out}", file=sys.stderr)
        return 1
    bar.close()
    print(format_summary(s.name, summary))
    print(f"results, summary and figures: {out}")
    return 0


def cmd_validate(args):
    from .build import build_all, validate
    s = _load(args.scenario)
    fmu_dir = Path(args.fmu_dir or paths.default_fmu_dir())
    roles = [r for r, c in s.components.items() if c.fmu is None]
    build_all(fmu_dir, roles=roles, log=None)
    system = s.system(fmu_dir)
    problems = 0
    for name, inst in system.instances.items():
        found = validate(inst.path)
        problems += len(found)
        print(f"{name:24s} {inst.path}  {'ok' if not found else 'FMI problems:'}")
        for p in found:
            print(f"    {p}")
    print(f"order: {' -> '.join(system.order())}; {len(system.connections)} connections, "
          f"{sum(c.delayed for c in system.connections)} delayed")
    print(f"seam: {s.seam.length:.4f} m in {len(s.seam.segments)} segments; stop {s.stop:g} s; step {s.step:g} s")
    th = s.start["theta"]
    print(f"start: platform ({s.start['x_P']:.4f}, {s.start['y_P']:.4f}) m, heading "
          f"{math.degrees(s.start['phi_P']):.2f} deg; joints "
          + ", ".join(f"{math.degrees(a):.2f}" for a in th) + " deg")
    print("valid" if not problems else f"{problems} FMI problem(s)")
    return 0 if not problems else 1


def cmd_build(args):
    from .build import build_all
    build_all(args.out or paths.default_fmu_dir(), force=args.force)
    return 0


def main(argv=None):
    ap = argparse.ArgumentParser(prog="weldcosim", description="Co-simulation of the decentralized control of a "
                                 "welding mobile manipulator (four FMI 2.0 FMUs).")
    sub = ap.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="run a scenario (default: the paper's Case 1)")
    default_fmus = (f"(default: ${paths.FMU_DIR_ENV} if set, else the checkout's fmus/ when running from a "
                    f"source checkout, else $XDG_CACHE_HOME/weldcosim/fmus-<version>, ~/.cache if unset; "
                    f"here: {paths.default_fmu_dir()})").replace("%", "%%")
    fmu_help = f"directory of the built-in FMUs: missing or stale ones are built there first {default_fmus}"
    r.add_argument("scenario", nargs="?", default=str(sc.DEFAULT_SCENARIO),
                   help="scenario TOML file (default: the shipped paper_case1.toml)")
    r.add_argument("--out", help="output directory (default: runs/<scenario name>/ under the current directory)")
    r.add_argument("--fmu-dir", metavar="DIR", help=fmu_help)
    r.add_argument("--step", type=float, help="communication step H [s]")
    r.add_argument("--scheme", choices=["gauss-seidel", "jacobi"], help="coupling scheme")
    r.add_argument("--stop", type=float, help="stop time [s] (default: seam length / welding speed)")
    r.set_defaults(func=cmd_run)
    v = sub.add_parser("validate", help="check a scenario and its FMUs without running")
    v.add_argument("scenario", help="scenario TOML file")
    v.add_argument("--fmu-dir", metavar="DIR", help=fmu_help)
    v.set_defaults(func=cmd_validate)
    b = sub.add_parser("build", help="build the four component FMUs (those missing or stale)")
    b.add_argument("--out", metavar="DIR", help=f"output directory {default_fmus}")
    b.add_argument("--force", action="store_true", help="rebuild even if up to date")
    b.set_defaults(func=cmd_build)
    args = ap.parse_args(argv)
    try:
        return args.func(args)
    except (sc.ScenarioError, MasterError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
