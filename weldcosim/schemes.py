"""Coupling schemes: in which order the FMUs step and which value each input reads.

A scheme is an object with three parts, so a new one (an iterative or an
extrapolating scheme) is a new class and the master's loop does not change:

- :meth:`Scheme.order` — the order in which the FMUs step;
- :meth:`Scheme.reads_previous` — whether an input reads its source's value
  at the start of the macro step (zero-order hold of the previous step)
  rather than the newest one;
- :meth:`Scheme.stepper` — a function that advances every FMU over one macro
  step; the default sweeps the FMUs once in order, copying inputs as
  :meth:`reads_previous` says.

``gauss-seidel``: the FMUs step one after the other in the order derived
from their ModelStructure (:meth:`~weldcosim.system.System.order`); an input
on a direct-feedthrough path sees the value at the end of the step, and a
``delayed`` connection delivers the previous step's value.

``jacobi``: every input reads the previous macro step's value and the FMUs
step "in parallel" (in declaration order, which then does not matter).
"""
from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Callable, ClassVar, Sequence

from .running import RunningFMU
from .system import Connection, MasterError, System

__all__ = ["Scheme", "GaussSeidel", "Jacobi", "SCHEMES", "scheme"]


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

    def stepper(self, units: Sequence[RunningFMU]) -> Callable[[float, float], None]:
        """A function ``step(t, h)`` that advances ``units`` (in :meth:`order`) over [t, t + h].

        Parameters
        ----------
        units : sequence of RunningFMU
            The running FMUs in this scheme's order, inputs wired.

        Returns
        -------
        callable(t, h)
            Advances every unit over [t, t + h] [s]; raises UnitCallError when an FMU fails.
        """
        keep = [u for u in units if u.read_previously]
        other = [u for u in units if u.has_previous_other]
        units = tuple(units)

        def step(t: float, h: float) -> None:
            for u in keep:
                u.keep_previous()
            for u in other:
                u.snapshot_other()
            for u in units:
                u.exchange()          # gather the inputs and push them
                u.step(t, h)
                u.pull()
        return step

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


class GaussSeidel(Scheme):
    """Sequential: each FMU sees the outputs of the FMUs that stepped before it."""
    name = "gauss-seidel"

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
    name = "jacobi"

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
