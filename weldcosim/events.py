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
from dataclasses import dataclass
from typing import TYPE_CHECKING, Sequence

from . import contract
from .observers import Manipulator
from .system import MasterError, split_ref

if TYPE_CHECKING:
    from .master import Execution
    from .scenario.errors import Reader
    from .unit import InputModifier, Unit

__all__ = ["Event", "Events", "ACTIONS", "read_events", "modifier"]

ACTIONS = ("set", "bias", "scale", "ramp")
"""``set``: the input takes ``value``; ``bias``: ``value`` is added; ``scale``: the input is
multiplied by ``value``; ``ramp``: a bias growing linearly from 0 to ``value`` over ``duration``, then held."""


@dataclass(frozen=True)
class Event:
    """One event: from ``at`` [s] (for ``duration`` [s], or to the end), ``action`` on ``input``.

    Attributes
    ----------
    at : float
        Start time [s]: it acts on the macro steps starting at or after it.
    input : str
        ``'instance.variable'``, a connected Real input.
    action : str
        One of :data:`ACTIONS`.
    value : float
        In the input's unit (``scale``: a factor).
    duration : float or None
        [s]; None: to the end of the run (required for ``ramp``: the ramp's length).
    """
    at: float
    input: str
    action: str
    value: float
    duration: float | None = None

    def factor(self, t: float, h: float) -> float | None:
        """The event's value for the macro step starting at ``t``, or None when it does not act then.

        Parameters
        ----------
        t : float
            Start of the macro step [s].
        h : float
            Communication step [s] (times within 1e-6 of a step are that step).

        Returns
        -------
        float or None
        """
        eps = 1e-6 * h
        if t < self.at - eps:
            return None
        if self.action == "ramp":
            return self.value * min(1.0, (t - self.at) / self.duration) if self.duration else self.value
        if self.duration is not None and t >= self.at + self.duration - eps:
            return None
        return self.value

    def describe(self) -> str:
        """A line for the summary and the figures.

        Returns
        -------
        str
        """
        span = f" for {self.duration:g} s" if self.duration is not None else ""
        return f"t = {self.at:g} s: {self.action} {self.input} {self.value:g}{span}"


def read_events(r: "Reader", events: object) -> list[Event]:
    """The ``[[events]]`` array of a scenario.

    Parameters
    ----------
    r : Reader
        The scenario's top-level table (for messages).
    events : object
        The array as read (a list of tables).

    Returns
    -------
    list of Event
        In the file's order.

    Raises
    ------
    ScenarioError
        Naming ``events[i]`` and its key, what was expected and what was found.
    """
    from .scenario.errors import Reader
    if not isinstance(events, list):
        raise r.err("events", "expected an array of tables [[events]] with at, input, action, value")
    out = []
    for i, e in enumerate(events):
        if not isinstance(e, dict):
            raise r.err(f"events[{i}]", f"expected a table, found {e!r}")
        er = Reader(r.path, e, f"events[{i}]", r.label)
        er.check_keys(["at", "input", "action", "value", "duration"])
        at = er.number("at", nonneg=True)
        ref = er.string("input")
        if ref.count(".") != 1:
            raise er.err("input", f"expected 'instance.variable', found {ref!r}")
        inst, var = ref.split(".")
        role = contract.ROLES.get(inst)
        if role is None:
            raise er.err("input", f"expected an instance of {', '.join(contract.ROLES)}, found {inst!r}")
        inputs = [v.name for v in role.by_causality("input") if v.type == "Real"]
        if var not in inputs:
            kind = next((f"a {v.type} {v.causality}" for v in role.variables if v.name == var), "no such variable")
            raise er.err("input", f"expected a Real input of {inst} ({', '.join(inputs)}), found {kind} (FMU "
                                  f"parameters are fixed during a run: events act on inputs)")
        action = er.string("action", None, list(ACTIONS))
        value = er.number("value")
        duration = er.number("duration", positive=True) if "duration" in e else None
        if action == "ramp" and duration is None:
            raise er.err("duration", "a ramp needs its duration [s]")
        out.append(Event(at, ref, action, value, duration))
    return out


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
