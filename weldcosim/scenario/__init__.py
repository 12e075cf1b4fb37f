"""Scenario files: one TOML file says everything about a run.

A scenario names the seam, the welding speed, the start of the robot, which
FMU plays each role and with which parameters, extra connections, and the
run settings.  :func:`load` checks it all and returns a :class:`Scenario`;
every error names the file, the key, what was expected and what was found.
See ``docs/scenarios.md`` for the format.

The package is split along its jobs: :mod:`.errors` (messages and typed
access), :mod:`.seams` (the seam description), :mod:`.start` (start
placement), :mod:`.wiring` (components, parameters, connections) and
:mod:`.loading` (the file, overrides, the :class:`Scenario`).
"""
from __future__ import annotations

from ..paths import DEFAULT_SCENARIO, SCENARIO_DIR
from .errors import ScenarioError
from .loading import ROBOT_KEYS, Scenario, from_data, load, shipped_names, shipped_or_path
from .seams import measured_seam, placed
from .wiring import Component, check_contract

__all__ = ["Scenario", "ScenarioError", "Component", "load", "from_data", "shipped_names", "shipped_or_path",
           "measured_seam", "placed", "check_contract",
           "ROBOT_KEYS", "SCENARIO_DIR", "DEFAULT_SCENARIO"]
