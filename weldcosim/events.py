"""Faults and events during a run: at a time, set, bias, scale or ramp a connected input.

A scenario's ``[[events]]`` (or a list of :class:`Event`) change what an
FMU's Real input receives from its connection, from the macro step that
starts at ``at`` on (for ``duration`` seconds, else to the end): a lateral
disturbance of what the sensor measures (``bias`` on ``sensor.y_E``), a
sensor dropout (``set`` the controller's ``e_1``, ``e_2``, ``e_3`` to 0
for a while), a wheel slip (``scale`` on ``plant.omega_rW``).  The
:class:`Events` observer decides, between macro steps, which events act on
the coming step and hands each unit its adjustments; the unit applies them
when it gathers its inputs (:meth:`weldcosim.running.RunningFMU.gather`), so
the scheme and the loop do not change.  FMU parameters are fixed during a
run (none of the built-in FMUs has a tunable one), so events act on inputs.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING, Sequence

from .observers import Observer
from .scenario.tables import ACTIONS, Event
from .system import MasterError, split_ref

if TYPE_CHECKING:
    from .master import Execution

__all__ = ["Event", "Events", "ACTIONS"]     # Event and ACTIONS: the [[events]] table's (weldcosim/scenario/tables.py)


class Events(Observer):
    """Applies events to the units' inputs, step by step; keeps when each one acted.

    Parameters
    ----------
    events : sequence of Event
        The events.

    Attributes
    ----------
    applied : dict of int to list of int
        Event index -> the macro steps (0-based: the step from ``t0 + k h``) it acted on.
    """

    def __init__(self, events: Sequence[Event]) -> None:
        self.events = list(events)
        self.applied: dict[int, list[int]] = {i: [] for i in range(len(self.events))}

    def prepare(self, execution: "Execution") -> None:
        """Check every event's input (a connected Real input of an instance of the run).

        Parameters
        ----------
        execution : Execution
            The run.

        Raises
        ------
        MasterError
            Naming the event and its input.
        """
        system = execution.system
        self._targets = []
        for i, ev in enumerate(self.events):
            inst, var = split_ref(ev.input)
            where = f"events[{i}].input = '{ev.input}'"
            if inst not in system.instances:
                raise MasterError(f"{where}: no instance '{inst}' (instances: {', '.join(system.instances)})")
            v = system.instances[inst].variables.get(var)
            if v is None or v.causality != "input" or v.type != "Real":
                found = "no such variable" if v is None else f"a {v.type} {v.causality}"
                raise MasterError(f"{where}: expected a Real input of {inst}, found {found} (FMU parameters "
                                  f"are fixed during a run: events act on inputs)")
            self._targets.append((inst, var))

    def started(self, execution: "Execution") -> None:
        """Wire the events to the units and set them up for the first step.

        Parameters
        ----------
        execution : Execution
            The run.

        Raises
        ------
        MasterError
            When an event's input has no connection (nothing to adjust).
        """
        from .running import RunningFMU
        units = {u.name: u for u in execution.units}
        hosted = [n for n, u in units.items() if not isinstance(u, RunningFMU)]
        if hosted:             # never silently ignored: the in-process path has no event hook yet
            raise MasterError(f"events: {', '.join(hosted)} run in-process; events need the C interface "
                              f"(Master(..., fmi_c=True), weldcosim run --fmi-c)")
        self._slots = []
        for i, (inst, var) in enumerate(self._targets):
            u = units[inst]
            js = [j for j, c in enumerate(u.in_conns) if c.dst_var == var]
            if not js:
                raise MasterError(f"events[{i}].input = '{self.events[i].input}': the input is not connected")
            self._slots.append((u, js[0]))
        k = execution.first_step       # 0, or a resumed run's step
        self._arm(execution, k, execution.start_time + k * execution.step)

    def stepped(self, execution: "Execution", step: int, time: float) -> None:
        """Set up the adjustments of the step that starts now.

        Parameters
        ----------
        execution : Execution
            The run.
        step : int
            Macro steps completed.
        time : float
            Simulated time reached [s]: the start of the next step.
        """
        if step < execution.n_steps:
            self._arm(execution, step, execution.start_time + step * execution.step)

    def finished(self, execution: "Execution", result: object) -> None:
        """Detach the adjustments from the units.

        Parameters
        ----------
        execution : Execution
            The run.
        result : RunResult
            Not used.
        """
        for u, _ in getattr(self, "_slots", []):
            u.adjust = None

    def _arm(self, execution: "Execution", k: int, t: float) -> None:
        per_unit: dict[str, list] = {}
        for i, (ev, (u, j)) in enumerate(zip(self.events, self._slots)):
            f = ev.factor(t, execution.step)
            per_unit.setdefault(u.name, [])
            if f is not None and math.isfinite(f):
                per_unit[u.name].append((j, "bias" if ev.action == "ramp" else ev.action, f))
                self.applied[i].append(k)
        for u, _ in self._slots:
            u.adjust = per_unit[u.name] or None
