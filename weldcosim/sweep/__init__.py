"""Sweeps: many runs of one scenario with overrides, each in a worker process of its own.

Three parts: the sweep file (:mod:`~weldcosim.sweep.format`, ``docs/scenarios.md`` "Sweeps"),
the engines that do the runs (:mod:`~weldcosim.sweep.engines`: worker processes here, or a
Dask cluster; :mod:`~weldcosim.sweep.worker` is a worker process's body) and the study
(:mod:`~weldcosim.sweep.study`: the runs not yet done, ``sweep.csv``, ``sweep.png``);
:mod:`~weldcosim.sweep.command` is ``weldcosim sweep``.

The names below load their module when first used: the command line (``weldcosim.commands.sweep``)
needs only the engines' names for ``--help``, and the study imports pandas and matplotlib (about 1 s).
"""
from __future__ import annotations

import importlib
from typing import Any

__all__ = ["Sweep", "SweepRun", "load_sweep", "run_sweep", "execute", "stop_runs", "compare_paths",
           "cmd_sweep", "ENGINES", "dask_security", "local_cluster"]

_WHERE = {"Sweep": "format", "SweepRun": "format", "load_sweep": "format",
          "run_sweep": "study", "compare_paths": "study",
          "execute": "engines", "stop_runs": "engines", "ENGINES": "engines", "dask_security": "engines",
          "local_cluster": "engines",
          "cmd_sweep": "command"}


def __getattr__(name: str) -> Any:
    if name in _WHERE:
        return getattr(importlib.import_module(f"{__name__}.{_WHERE[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
