"""Faults and events during a run: at a time, set, bias, scale or ramp a connected input.

A scenario's ``[[events]]`` (or a list of :class:`Event`) change what an
FMU's Real input receives from its connection, from the macro step that
starts at ``at`` on (for ``duration`` seconds, else to the end): a lateral
disturbance of what the sensor measures (``bias`` on ``sensor.y_E``), a
sensor dropout (``set`` the controller's ``e_1``, ``e_2``, ``e_3`` to 0
for a while), a wheel slip (``scale`` on ``plant.omega_rW``).  The
:class:`Events` manipulator decides, before every macro step, which events
act on it and gives each unit its input modifiers
(:meth:`weldcosim.unit.Unit.set_input_modifiers`); the unit applies them
when it gathers its inputs, on the fast path as through the C interface, so
the scheme and the loop do not change.  FMU parameters are fixed during a
run (none of the built-in FMUs has a tunable one), so events act on inputs.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING, Sequence

from .observers import Manipulator
from .scenario.tables import ACTIONS, Event
from .system import MasterError, split_ref

if TYPE_CHECKING:
    from .master import Execution
    from .unit import InputModifier, Unit

__all__ = ["Event", "Events", "ACTIONS", "modifier"]     # Event and ACTIONS: the [[events]] table's (weldcosim/scenario/tables.py)


def modifier(action: str, value: float) -> "InputModifier":
    """The input modifier of an action with its value for one step (``ramp``: its bias then).

    Parameters
    ----------
    action : str
        One of :data:`ACTIONS`.
    value : float
        From :meth:`Event.factor`.

    Returns
    -------
    callable(float) -> float
    """
    if action == "set":
        return lambda x: value
    if action == "scale":
        return lambda x: x * value
    return lambda x: x + value          # bias, and ramp's growing bias


class Events(Manipulator):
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
        self._slots: list[tuple[Unit, int]] = []

    def prepare(self, execution: "Execution") -> None:
        """Check every event's input (a connected Real input of an instance of the run); wire them.

        Parameters
        ----------
        execution : Execution
            The run.

        Raises
        ------
        MasterError
            Naming the event and its input (not one, or not connected: nothing to modify).
        """
        system = execution.system
        targets = []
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
            targets.append((inst, var))
        units = {u.name: u for u in execution.units}
        self._slots = []
        for i, (inst, var) in enumerate(targets):
            u = units[inst]
            js = [j for j, c in enumerate(u.in_conns) if c.dst_var == var]
            if not js:
                raise MasterError(f"events[{i}].input = '{self.events[i].input}': the input is not connected")
            self._slots.append((u, js[0]))

    def step_commencing(self, execution: "Execution", step: int, time: float) -> None:
        """Give the units the modifiers of the events acting on the step that starts now.

        Parameters
        ----------
        execution : Execution
            The run.
        step : int
            The step about to be taken (0-based).
        time : float
            Its start [s].
        """
        self._arm(execution, step, execution.start_time + step * execution.step)

    def finished(self, execution: "Execution", result: object) -> None:
        """Remove the modifiers from the units.

        Parameters
        ----------
        execution : Execution
            The run.
        result : RunResult
            Not used.
        """
        for u, _ in self._slots:
            u.set_input_modifiers(())

    def _arm(self, execution: "Execution", k: int, t: float) -> None:
        per_unit: dict[str, list[tuple[int, InputModifier]]] = {}
        for i, (ev, (u, j)) in enumerate(zip(self.events, self._slots)):
            f = ev.factor(t, execution.step)
            per_unit.setdefault(u.name, [])
            if f is not None and math.isfinite(f):
                per_unit[u.name].append((j, modifier(ev.action, f)))
                self.applied[i].append(k)
        for u, _ in self._slots:
            u.set_input_modifiers(per_unit[u.name])
