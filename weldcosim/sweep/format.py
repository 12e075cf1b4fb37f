"""The sweep file: a TOML file read and expanded into runs (``docs/scenarios.md`` "Sweeps").

A sweep file names a base scenario, fixed overrides and what varies::

    base = "../paper_case1.toml"     # relative to the sweep file, or a shipped scenario's name
    [set]                            # applied to every run (dotted keys, as --set)
    "run.stop" = 20.0
    [grid]                           # every combination of these values
    "run.step" = [0.001, 0.002, 0.005]
    [[runs]]                         # and/or explicit runs (each combined with the grid)
    "components.platform_controller.parameters.k_phi" = 0.4
    [random]                         # and/or seeded random samples
    samples = 8
    seed = 1
    uniform = { "components.manipulator_controller.parameters.k_1" = [2.0, 8.0] }

Any key a scenario holds can vary, ``base`` too (to sweep several scenarios); the shipped
sweeps are in ``scenarios/sweeps/``. A ``[compare]`` table names the key whose smallest value is
each group's reference run (:mod:`weldcosim.sweep.study`), ``[expect_stop]`` the runs that may stop.
"""
from __future__ import annotations

import itertools
import random
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..scenario import ScenarioError, shipped_or_path
from ..scenario.errors import parse_toml

__all__ = ["Sweep", "SweepRun", "load_sweep", "flatten"]

_TOP_KEYS = {"name", "description", "base", "set", "grid", "runs", "random", "compare", "expect_stop"}


@dataclass
class SweepRun:
    """One run of a sweep.

    Attributes
    ----------
    id : str
        Its directory under ``DIR/runs/`` (``"007"``).
    base : Path
        The scenario file.
    overrides : dict
        Dotted keys and values, the fixed ones included.
    varied : dict
        The keys that vary across the sweep, with this run's values (``base`` among them if it varies).
    """
    id: str
    base: Path
    overrides: dict
    varied: dict


@dataclass
class Sweep:
    """A sweep file, read and expanded into runs.

    Attributes
    ----------
    name : str
    path : Path
        The sweep file.
    runs : list of SweepRun
    compare : dict or None
        The ``[compare]`` table (``by``: the key whose smallest value is the reference run).
    """
    name: str
    path: Path
    runs: list[SweepRun] = field(default_factory=list)
    compare: dict | None = None
    expect_stop: dict | None = None

    def stop_expected(self, row: dict) -> bool:
        """Whether a run that did not complete was declared to stop (``[expect_stop]``).

        Parameters
        ----------
        row : dict
            The run's row (its varied keys).

        Returns
        -------
        bool
            True when ``[expect_stop]`` says a run with this row's ``key`` above ``above`` may stop.
        """
        e = self.expect_stop
        if e is None:
            return False
        v = row.get(e["key"])
        return isinstance(v, (int, float)) and not isinstance(v, bool) and v > e["above"]


def _error(path: Path, key: str, expected: str, found: Any) -> Exception:
    return ScenarioError(f"{path}: {key}: expected {expected}, found {found!r}")


def flatten(table: dict, prefix: str = "") -> dict:
    """Nested tables to dotted keys (``run.step = 1`` and ``"run.step" = 1`` are the same).

    Parameters
    ----------
    table : dict
        A TOML table (or a summary: the sweep's table flattens it the same way).
    prefix : str
        Put before every key.

    Returns
    -------
    dict
        Dotted keys to values (an empty table stays a value).
    """
    out = {}
    for k, v in table.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict) and v and key != "base":
            out.update(flatten(v, key + "."))
        else:
            out[key] = v
    return out


def _base_path(value: Any, path: Path, key: str) -> Path:
    if not isinstance(value, str) or not value:
        raise _error(path, key, "a scenario file (relative to the sweep file) or a shipped scenario's name", value)
    p = (path.parent / value).resolve()
    if p.is_file():
        return p
    shipped = shipped_or_path(value)
    if shipped != Path(value):            # a shipped scenario's name (not a path relative to the cwd)
        return shipped.resolve()
    raise _error(path, key, "an existing scenario file (relative to the sweep file) or a shipped scenario's name",
                 value)


def load_sweep(path: str | Path) -> Sweep:
    """Read a sweep file and expand it into its runs (the scenarios are checked when they run).

    Parameters
    ----------
    path : str or Path
        The sweep TOML file.

    Returns
    -------
    Sweep

    Raises
    ------
    ScenarioError
        Naming the file and key: not TOML, an unknown table, no base, a grid
        value that is not a non-empty list, random samples without ranges.
    """
    path = Path(path)
    try:
        data = parse_toml(path.read_text(encoding="utf-8-sig"), path)
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read the sweep file ({exc.strerror or exc})") from None
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"{path}: not a UTF-8 text file ({exc.reason} at byte {exc.start}); "
                            f"expected a TOML sweep") from None
    unknown = sorted(set(data) - _TOP_KEYS)
    if unknown:
        raise _error(path, unknown[0], f"one of {', '.join(sorted(_TOP_KEYS))}", unknown[0])
    name = data.get("name", path.stem)
    fixed = flatten(_subtable(data, "set", path))
    lists: list[list[dict]] = []
    grid = flatten(_subtable(data, "grid", path))
    for key, values in grid.items():
        if not isinstance(values, list) or not values:
            raise _error(path, f"grid.{key}", "a non-empty list of values", values)
    if grid:
        lists.append([dict(zip(grid, combo)) for combo in itertools.product(*grid.values())])
    if "runs" in data:
        runs = data["runs"]
        if not isinstance(runs, list) or not runs or not all(isinstance(r, dict) for r in runs):
            raise _error(path, "runs", "a list of tables ([[runs]])", runs)
        lists.append([flatten(r) for r in runs])
    if "random" in data:
        lists.append(_samples(_subtable(data, "random", path), path))
    combos = [{}] if not lists else [
        {k: v for part in parts for k, v in part.items()} for parts in itertools.product(*lists)]
    varying = list(dict.fromkeys(k for c in combos for k in c))
    if "base" not in data and not all("base" in c for c in combos):
        raise _error(path, "base", "the scenario the runs start from (at the top, or in every run)", None)
    sweep = Sweep(str(name), path)
    compare = data.get("compare")
    if compare is not None:
        if not isinstance(compare, dict) or not isinstance(compare.get("by"), str) or compare["by"] not in varying:
            raise _error(path, "compare.by", f"one of the keys that vary ({', '.join(varying) or 'none'})",
                         None if not isinstance(compare, dict) else compare.get("by"))
        group = compare.get("group", [k for k in varying if k != compare["by"]])
        if not isinstance(group, list) or not all(isinstance(k, str) and k in varying and k != compare["by"]
                                                  for k in group):
            raise _error(path, "compare.group", "a list of the other keys that vary", group)
        extra = sorted(set(compare) - {"by", "group"})
        if extra:
            raise _error(path, f"compare.{extra[0]}", "by or group", extra[0])
        sweep.compare = {"by": compare["by"], "group": group}
    expect = data.get("expect_stop")
    if expect is not None:
        if not isinstance(expect, dict) or set(expect) != {"key", "above"}:
            raise _error(path, "expect_stop", "a table with key (a key that varies) and above (a number)", expect)
        if expect["key"] not in varying:
            raise _error(path, "expect_stop.key", f"one of the keys that vary ({', '.join(varying) or 'none'})",
                         expect["key"])
        if not isinstance(expect["above"], (int, float)) or isinstance(expect["above"], bool):
            raise _error(path, "expect_stop.above", "a number", expect["above"])
        sweep.expect_stop = {"key": expect["key"], "above": float(expect["above"])}
    width = max(3, len(str(len(combos) - 1)))
    for i, combo in enumerate(combos):
        over = {**fixed, **combo}
        base = _base_path(over.pop("base", data.get("base")), path, "base")
        sweep.runs.append(SweepRun(f"{i:0{width}d}", base, over, {k: combo.get(k) for k in varying}))
    return sweep


def _subtable(data: dict, key: str, path: Path) -> dict:
    value = data.get(key, {})
    if not isinstance(value, dict):
        raise _error(path, key, "a table", value)
    return value


def _samples(table: dict, path: Path) -> list[dict]:
    """``samples`` seeded draws: ``uniform`` keys from [lo, hi], ``choice`` keys from a list."""
    n, seed = table.get("samples"), table.get("seed", 0)
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise _error(path, "random.samples", "a positive whole number of samples", n)
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise _error(path, "random.seed", "a whole number", seed)
    uniform, choice = flatten(table.get("uniform", {})), flatten(table.get("choice", {}))
    extra = sorted(set(table) - {"samples", "seed", "uniform", "choice"})
    if extra:
        raise _error(path, f"random.{extra[0]}", "samples, seed, uniform or choice", extra[0])
    if not uniform and not choice:
        raise _error(path, "random", "a uniform or choice table of keys to draw", table)
    for key, r in uniform.items():
        if not (isinstance(r, list) and len(r) == 2 and all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                                             for x in r) and r[0] <= r[1]):
            raise _error(path, f"random.uniform.{key}", "[low, high] numbers", r)
    for key, r in choice.items():
        if not isinstance(r, list) or not r:
            raise _error(path, f"random.choice.{key}", "a non-empty list", r)
    rng = random.Random(seed)
    out = []
    for _ in range(n):
        draw = {k: rng.uniform(*r) for k, r in uniform.items()}
        draw.update({k: rng.choice(r) for k, r in choice.items()})
        out.append(draw)
    return out
