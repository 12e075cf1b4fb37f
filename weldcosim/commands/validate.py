"""``weldcosim validate SCENARIO``: check a scenario and its FMUs, step them once side by side."""
from __future__ import annotations

import argparse
import math
from typing import TYPE_CHECKING

from .common import fmu_help, load_scenario

if TYPE_CHECKING:
    from ..scenario import Scenario

__all__ = ["cmd_validate", "add_validate_arguments"]


def add_validate_arguments(v: argparse.ArgumentParser) -> None:
    """The options of ``weldcosim validate``.

    Parameters
    ----------
    v : argparse.ArgumentParser
    """
    v.add_argument("scenario", help="scenario TOML file, or a shipped scenario's name (weldcosim scenarios)")
    v.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a key of the scenario, as for run")
    v.add_argument("--fmu", action="append", metavar="ROLE=PATH", help="play ROLE with the FMU at PATH, as for run")
    v.add_argument("--fmu-dir", metavar="DIR", help=fmu_help())


def cmd_validate(args: argparse.Namespace) -> int:
    """``weldcosim validate``: check a scenario and validate its FMUs without running.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed ``validate`` options.

    Returns
    -------
    int
        0 valid, 1 an FMU has FMI problems.

    Raises
    ------
    ScenarioError, MasterError
        For a wrong scenario or FMU (:func:`weldcosim.cli.main` prints them).
    """
    from ..assembly import assemble  # fmpy via the system: 0.3 s CPU, not for --help
    from ..build import validate
    from ..scenario.wiring import contract_problems
    s = load_scenario(args.scenario, args)
    system = assemble(s, args.fmu_dir)
    problems = 0
    for name, inst in system.instances.items():
        found = validate(inst.path)
        if not s.components[name].builtin:
            for w in contract_problems(inst, name)[1]:
                print(f"warning: {name}: {w}")
        problems += len(found)
        print(f"{name:24s} {inst.path}  {'ok' if not found else 'FMI problems:'}")
        for p in found:
            print(f"    {p}")
    problems += _validate_live(system, s)
    print(f"order: {' -> '.join(system.order())}; {len(system.connections)} connections, "
          f"{sum(c.delayed for c in system.connections)} delayed")
    print(f"seam: {s.seam.length:.4f} m in {len(s.seam.segments)} segments; stop {s.stop:g} s; step {s.step:g} s")
    th = s.start["theta"]
    print(f"start: platform ({s.start['x_P']:.4f}, {s.start['y_P']:.4f}) m, heading "
          f"{math.degrees(s.start['phi_P']):.2f} deg; joints "
          + ", ".join(f"{math.degrees(a):.2f}" for a in th) + " deg")
    print("valid" if not problems else f"{problems} problem(s)")
    return 0 if not problems else 1


def _validate_live(system, s: "Scenario") -> int:
    """Module collisions between the FMUs, then instantiate them side by side for one step."""
    from ..build import built_module  # the master: 0.7 s CPU (benchmarks/bench_imports.py), not for --help
    from ..master import Master
    modules: dict[str, str] = {}
    problems = 0
    for name, inst in system.instances.items():
        m = built_module(inst.path)
        if m is not None and m in modules:
            print(f"{name}: its Python module '{m}' is also {modules[m]}'s: in one process the second FMU "
                  f"silently runs the first one's code (docs/replacing.md)")
            problems += 1
        if m is not None:
            modules.setdefault(m, name)
    if problems:
        return problems
    res = Master(system, s.step, scheme=s.scheme).run(s.step)
    if not res.completed:
        print(f"the FMUs do not take one step side by side: {res.reason}")
        return 1
    print(f"instantiated, initialized and stepped once side by side: ok")
    return 0
