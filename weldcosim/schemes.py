"""Coupling schemes: in which order the FMUs step and which value each input reads.

A scheme is an object with three parts, so a new one (an iterative or an
extrapolating scheme) is a new class and the master's loop does not change:

- :meth:`Scheme.order` — the order in which the FMUs step;
- :meth:`Scheme.reads_previous` — whether an input reads its source's value
  at the start of the macro step (zero-order hold of the previous step)
  rather than the newest one;
- :meth:`Scheme.stepper` — a function that advances every FMU over one macro
  step; the default sweeps the FMUs once in order, copying inputs as
  :meth:`reads_previous` says;
- :meth:`Scheme.initialize` — how the inputs get their values in
  initialization mode: one pass in step order (Gauss–Seidel), or iterated
  to the consistent fixed point (Jacobi, as libcosim and ecos do).

``gauss-seidel``: the FMUs step one after the other in the order derived
from their ModelStructure (:meth:`~weldcosim.system.System.order`); an input
on a direct-feedthrough path sees the value at the end of the step, and a
``delayed`` connection delivers the previous step's value.

``jacobi``: every input reads the previous macro step's value and the FMUs
step "in parallel" (in declaration order, which then does not matter).  It
initializes to the fixed point where every input, the delayed ones too,
equals its source's output, so it starts where hosts that iterate their
initialization (libcosim, ecos) start, whatever the start values and order.
"""
from __future__ import annotations

from abc import ABC, abstractmethod
import math
from typing import Callable, ClassVar, Sequence, cast

from .choices import GAUSS_SEIDEL, JACOBI
from .unit import Unit
from .system import Connection, MasterError, System

__all__ = ["Scheme", "GaussSeidel", "Jacobi", "SCHEMES", "scheme", "start_value", "MAX_INIT_SWEEPS"]

MAX_INIT_SWEEPS = 200
"""Sweeps of :meth:`Jacobi.initialize` before it gives up (the loops here settle in a few)."""


def start_value(unit: Unit, var: str) -> float:
    """The start value of input ``var`` of ``unit``: as set on the instance, else its model description's.

    Parameters
    ----------
    unit : Unit
        A unit of the run.
    var : str
        One of its Real inputs.

    Returns
    -------
    float
        The start value (0.0 when the FMU declares none).
    """
    if var in unit.inst.parameters:
        return float(cast(float, unit.inst.parameters[var]))      # a Real input's start: checked
    return float(unit.inst.variables[var].start or 0.0)


class Scheme(ABC):
    """How the FMUs of a system are coupled over a macro step."""

    name: ClassVar[str] = ""

    @abstractmethod
    def order(self, system: System) -> list[str]:
        """The order in which the instances step.

        Parameters
        ----------
        system : System
            The system to run.

        Returns
        -------
        list of str
            Instance names.

        Raises
        ------
        MasterError
            If there is no order (an algebraic loop).
        """

    @abstractmethod
    def reads_previous(self, connection: Connection) -> bool:
        """True if ``connection`` delivers its source's value at the start of the macro step.

        Parameters
        ----------
        connection : Connection
            A connection of the system.

        Returns
        -------
        bool
        """

    def stepper(self, units: Sequence[Unit]) -> Callable[[float, float], None]:
        """A function ``step(t, h)`` that advances ``units`` (in :meth:`order`) over [t, t + h].

        Parameters
        ----------
        units : sequence of Unit
            The running FMUs in this scheme's order, inputs wired.

        Returns
        -------
        callable(t, h)
            Advances every unit over [t, t + h] [s]; raises UnitCallError when an FMU fails.
        """
        starts = tuple([u.keep_previous for u in units if u.read_previously] +
                       [u.snapshot_other for u in units if u.has_previous_other])
        cycles = tuple(u.cycler() for u in units)

        def step(t: float, h: float) -> None:
            for start in starts:
                start()               # the start-of-step values some inputs read
            for cycle in cycles:
                cycle(t, h)           # gather the inputs, push them, step, pull the outputs
        return step

    def initialize(self, units: Sequence[Unit]) -> None:
        """Give every connected input its initial value (the FMUs are in initialization mode).

        One pass in step order: an input over a connection that is not
        delayed takes the output of a unit already passed, else its start
        value (:func:`start_value`); each unit's outputs are read after its
        inputs are set.

        Parameters
        ----------
        units : sequence of Unit
            The running FMUs in this scheme's order, inputs wired.

        Raises
        ------
        UnitCallError
            When an FMU refuses a set or get call.
        """
        done = set()
        for u in units:
            for j, (src, i, _) in enumerate(u.in_src):
                c = u.in_conns[j]
                u.in_vals[j] = src.out_vals[i] if not c.delayed and src.name in done else start_value(u, c.dst_var)
            if u.in_n:
                u.push()
            u.pull()
            done.add(u.name)

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


class GaussSeidel(Scheme):
    """Sequential: each FMU sees the outputs of the FMUs that stepped before it."""
    name = GAUSS_SEIDEL

    def order(self, system: System) -> list[str]:
        """The ModelStructure order of :meth:`System.order <weldcosim.system.System.order>`.

        Parameters
        ----------
        system : System
            The system to run.

        Returns
        -------
        list of str
            Instance names.

        Raises
        ------
        MasterError
            On an algebraic loop.
        """
        return system.order()

    def reads_previous(self, connection: Connection) -> bool:
        """Only a ``delayed`` connection reads the previous step's value.

        Parameters
        ----------
        connection : Connection
            A connection of the system.

        Returns
        -------
        bool
        """
        return connection.delayed


class Jacobi(Scheme):
    """Parallel: every input reads the previous macro step's value."""
    name = JACOBI

    def order(self, system: System) -> list[str]:
        """Declaration order (it does not matter: every input reads the previous step).

        Parameters
        ----------
        system : System
            The system to run.

        Returns
        -------
        list of str
            Instance names.
        """
        return list(system.instances)

    def reads_previous(self, connection: Connection) -> bool:
        """Every connection reads the previous step's value.

        Parameters
        ----------
        connection : Connection
            A connection of the system.

        Returns
        -------
        bool
            Always True.
        """
        return True

    def initialize(self, units: Sequence[Unit]) -> None:
        """Iterate to the consistent initial state: every input equals its source's output.

        Starts from the inputs' start values, then sweeps (all inputs from
        the outputs of the previous sweep, as a host that iterates its
        initialization does) until no input changes, at most
        :data:`MAX_INIT_SWEEPS` sweeps; a last change within 1e-15
        (relative; absolute for values below 1) is accepted then.

        Parameters
        ----------
        units : sequence of Unit
            The running FMUs, inputs wired.

        Raises
        ------
        UnitCallError
            When an FMU refuses a set or get call.
        MasterError
            When the sweeps do not settle (an initialization loop with no fixed point).
        """
        for u in units:
            for j, c in enumerate(u.in_conns):
                u.in_vals[j] = start_value(u, c.dst_var)
            if u.in_n:
                u.push()
            u.pull()
        worst = None
        for sweep in range(MAX_INIT_SWEEPS):
            new = [[src.out_vals[i] for src, i, _ in u.in_src] for u in units]
            change = 0.0
            for u, vals in zip(units, new):
                for j, x in enumerate(vals):
                    old = u.in_vals[j]
                    if x != old:      # relative, absolute below 1 (a value decaying to 0 settles)
                        rel = abs(x - old) / max(abs(x), abs(old), 1.0)
                        if not rel <= change:         # the input that moves most (or goes non-finite)
                            change, worst = rel, (u, j)
                    u.in_vals[j] = x
            for u in units:
                if u.in_n:
                    u.push()
            for u in units:
                u.pull()
            if change == 0.0 or not math.isfinite(change):
                break
        else:
            # still moving after every sweep: accept round-off (a contracting loop), refuse the rest
            if change > 1e-15:
                raise MasterError(f"Jacobi initialization: the inputs still change by {change:.2g} (relative) "
                                  f"after {MAX_INIT_SWEEPS} sweeps, most {_loop_input(worst)}; the initialization "
                                  f"has no fixed point (an output whose InitialUnknowns list an input the "
                                  f"contract leaves out closes a loop: docs/interfaces.md)")
        if not math.isfinite(change):
            raise MasterError(f"Jacobi initialization: {_loop_input(worst)} became non-finite while iterating "
                              f"to consistency")


def _loop_input(worst: tuple | None) -> str:
    """'input <unit>.<var> (from <src>.<var>)' for the most moving input of the initialization."""
    if worst is None:
        return "an input"
    u, j = worst
    c = u.in_conns[j]
    return f"input {c.dst}.{c.dst_var} (from {c.src}.{c.src_var})"


SCHEMES: dict[str, type[Scheme]] = {cls.name: cls for cls in (GaussSeidel, Jacobi)}
"""The schemes by name (``scenario`` files and ``--scheme`` choose from these)."""


def scheme(value: str | Scheme) -> Scheme:
    """A :class:`Scheme` from its name (or the scheme itself).

    Parameters
    ----------
    value : str or Scheme
        ``"gauss-seidel"``, ``"jacobi"`` or an instance.

    Returns
    -------
    Scheme
        A new instance for a name, else ``value`` itself.

    Raises
    ------
    MasterError
        For an unknown name.
    """
    if isinstance(value, Scheme):
        return value
    if value not in SCHEMES:
        raise MasterError(f"scheme: expected one of {', '.join(SCHEMES)}, found {value!r}")
    return SCHEMES[value]()
