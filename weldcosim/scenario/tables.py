"""The ``[[events]]`` and ``[quality]`` tables of a scenario, read and checked.

What they do during and after a run is elsewhere: :class:`weldcosim.events.Events` applies the
events, :func:`weldcosim.verdict.judge` measures the tolerances.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from .. import contract
from ..verdict import QUALITY_DEFAULTS, QUALITY_KEYS, Quality
from .errors import Reader

__all__ = ["Event", "ACTIONS", "read_events", "read_quality"]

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


def read_events(r: Reader, events: object) -> list[Event]:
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


def read_quality(r: Reader) -> Quality:
    """The ``[quality]`` table of a scenario, defaults filled in.

    Parameters
    ----------
    r : Reader
        The table (empty when the scenario has none).

    Returns
    -------
    Quality

    Raises
    ------
    ScenarioError
        Naming the key, what was expected and what was found.
    """
    r.check_keys(list(QUALITY_KEYS))
    vals: dict[str, Any] = {}
    for key, default in QUALITY_DEFAULTS.items():
        if isinstance(default, list):
            v = r.table.get(key, default)
            ok = (isinstance(v, list) and len(v) == 2 and all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                                             and math.isfinite(x) for x in v) and v[0] < v[1])
            if not ok:
                raise r.err(key, f"expected [low, high] in deg with low < high, found {v!r}")
            vals[key] = (float(v[0]), float(v[1]))
        elif isinstance(default, str):
            vals[key] = r.string(key, default, ["pass", "fail"])
        elif key == "wheel_clearance_min_m":
            vals[key] = r.number(key, default)
        else:
            vals[key] = r.number(key, default, nonneg=True)
    lo, hi = vals["theta_2_band_deg"]
    if not 0.0 < lo < hi < 180.0:
        raise r.err("theta_2_band_deg", f"expected a band inside (0, 180) deg, found {[lo, hi]}")
    return Quality(**vals)
