"""The FMU unit: one instance in a run, as the master, the schemes, observers and manipulators see it.

Two wrappers implement :class:`Unit`: :class:`~weldcosim.running.RunningFMU`
(any FMI 2.0 co-simulation FMU through its C interface, on fmpy; its subclass
:class:`~weldcosim.running3.RunningFMU3` FMI 3.0 ones) and
:class:`~weldcosim.inprocess.InProcessFMU` (a pythonfmu FMU hosted in this
interpreter, the fast path).  Nothing outside them calls fmpy or a pythonfmu
slave for an instance of a run: the master's phases, the schemes, the
checkpoints (FMU state through :meth:`Unit.get_state` ...
:meth:`Unit.deserialize_state`) and the events (input modifiers,
:meth:`Unit.set_input_modifiers`, as libcosim's manipulators modify a
slave's inputs) go through this interface, so every feature runs on either
path with the same results bit for bit.  Another wrapper fits by offering
the same methods and attributes; :class:`Unit` is a
:class:`typing.Protocol`, so it need not inherit from anything.

The buffers (``out_vals``, ``prev_vals``, ``in_vals``) are each wrapper's
own kind of sequence (ctypes arrays, Python lists); ``out_np`` and
``prev_np`` give them as numpy arrays for reading, :meth:`Unit.restore_outputs`
writes them back.

The wrappers' methods cite this Protocol's docstrings (``As :meth:`Unit.push```)
and add only what is their own.  A failed FMI call of either raises
:class:`~weldcosim.running.UnitCallError`, naming the unit and the function.
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Any, Callable, Protocol, Sequence

import numpy as np

if TYPE_CHECKING:
    from .system import Connection, Instance

__all__ = ["Unit", "InputModifier", "Sampler", "FillRow", "UnitSnapshot", "snapshot", "restore"]

InputModifier = Callable[[float], float]
"""Changes one Real input's value before a step: ``modifier(value from the connection) -> value set``."""

FillRow = Callable[[np.ndarray, int], int]
"""Writes a unit's sampled values into ``row[c:]`` and returns the next column."""

Sampler = tuple[list[str], FillRow, list[str], FillRow]
"""What :meth:`Unit.samplers` returns: Real names, their filler, Boolean/Integer names, their filler."""


class UnitSnapshot:
    """A unit's saved state: its serialized FMU state and the master's buffers of its outputs.

    Parameters
    ----------
    state : bytes
        From :meth:`Unit.serialize_state`.
    out, prev : numpy.ndarray
        The Real outputs after the last step and at its start (``out_np``, ``prev_np``).
    """

    __slots__ = ("state", "out", "prev")

    def __init__(self, state: bytes, out: np.ndarray, prev: np.ndarray) -> None:
        self.state, self.out, self.prev = state, out, prev


class Unit(Protocol):
    """One FMU instance of a run (see the module's description).

    Attributes
    ----------
    inst : Instance
        What it instantiates (FMU file, model description, parameters).
    name : str
        The instance name.
    failed, fatal, instantiated, initialized : bool
        A call failed (no terminate), fmi2Fatal (no further call), instantiated, out of
        initialization mode (terminate allowed).
    real_out : list of str
        Its Real outputs, in buffer order; ``index`` maps a name to its position.
    other_out : list
        Its non-Real outputs (fmpy ScalarVariable).
    out_n, in_n : int
        Number of Real outputs and of connected Real inputs.
    in_conns : list of Connection
        The connections of its Real inputs, in ``in_vals`` order.
    in_src : list of (Unit, int, bool)
        For each Real input: the source unit, the source's output index, whether it reads
        the source's start-of-step value.
    read_previously : bool
        Some input reads this unit's start-of-step outputs (:meth:`keep_previous` is called).
    has_previous_other : bool
        Some non-Real input reads its source's start-of-step value (:meth:`snapshot_other`).
    out_vals, prev_vals, in_vals : sequence of float
        The buffers: the Real outputs read by the last :meth:`pull`, those at the start of the
        macro step, and the Real inputs for the next :meth:`push` (a scheme may write them);
        each wrapper's own kind of sequence (ctypes array, list, numpy array).
    """

    inst: Instance
    name: str
    unzip: str
    failed: bool
    fatal: bool
    instantiated: bool
    initialized: bool
    real_out: list[str]
    other_out: list[Any]
    out_n: int
    in_n: int
    index: dict[str, int]
    in_conns: list[Connection]
    in_src: list[tuple[Unit, int, bool]]
    read_previously: bool
    has_previous_other: bool

    # the buffers, each wrapper's own kind of float sequence (ctypes array, list, numpy array):
    out_vals: Any          # the Real outputs read by the last pull, in real_out order
    prev_vals: Any         # the Real outputs at the start of the macro step (keep_previous)
    in_vals: Any           # the Real inputs for the next push, in in_conns order (a scheme may write them)

    @property
    def out_np(self) -> np.ndarray:
        """``out_vals`` as a numpy array (for reading; a wrapper may give a view or a copy).

        Returns
        -------
        numpy.ndarray
        """
    @property
    def prev_np(self) -> np.ndarray:
        """``prev_vals`` as a numpy array.

        Returns
        -------
        numpy.ndarray
        """
    @property
    def prev_list(self) -> list[float]:
        """``prev_vals`` as a list of Python floats (what an in-process input reads).

        Returns
        -------
        list of float
        """

    # --- set-up: the master's phases, in this order ---------------------------------
    def wire_inputs(self, conns: Sequence[Connection], running: dict[str, Unit],
                    reads_previous: Callable[[Connection], bool]) -> None:
        """Prepare the copy of connected inputs (before :meth:`instantiate`).

        Parameters
        ----------
        conns : sequence of Connection
            The connections into this unit.
        running : dict of str to Unit
            Every unit of the run by name (the sources).
        reads_previous : callable(Connection) -> bool
            True if a connection delivers its source's start-of-step value.
        """
    def instantiate(self) -> None:
        """fmi2Instantiate (logging on)."""
    def setup_experiment(self, start_time: float, stop_time: float | None) -> None:
        """fmi2SetupExperiment (no tolerance).

        Parameters
        ----------
        start_time, stop_time : float
            [s] (stop time None: none).
        """
    def set_parameters(self) -> None:
        """Set the instance's parameter values."""
    def enter_initialization_mode(self) -> None:
        """fmi2EnterInitializationMode."""
    def exit_initialization_mode(self) -> None:
        """fmi2ExitInitializationMode."""

    # --- the hot loop (a scheme's step) --------------------------------------------
    def keep_previous(self) -> None:
        """Keep the outputs at the start of the macro step (``prev_vals``)."""
    def snapshot_other(self) -> None:
        """Keep the start-of-step values of non-Real inputs that read the previous step."""
    def gather(self) -> None:
        """Copy the sources' Real outputs into ``in_vals``, then apply the input modifiers."""
    def push(self) -> None:
        """Set the inputs from ``in_vals`` (and the non-Real ones from their sources)."""
    def exchange(self) -> None:
        """:meth:`gather` then :meth:`push` (a wrapper may fuse them while no modifier is set)."""
    def step(self, t: float, h: float) -> None:
        """fmi2DoStep from ``t`` over ``h``.

        Parameters
        ----------
        t : float
            Current communication point [s].
        h : float
            Communication step size [s].
        """
    def pull(self) -> None:
        """Read the Real outputs into ``out_vals`` (NonFiniteOutput for NaN or infinity, where checked)."""
    def cycle(self, t: float, h: float) -> None:
        """:meth:`exchange`, :meth:`step` and :meth:`pull` (a wrapper may fuse them while no modifier is set).

        Parameters
        ----------
        t : float
            Current communication point [s].
        h : float
            Communication step size [s].
        """
    def cycler(self) -> Callable[[float, float], None]:
        """A function doing what :meth:`cycle` does, the fastest the wrapper has (a stepper takes it once
        per run, after set-up; it checks for modifiers every step).

        Returns
        -------
        callable(t, h)
        """

    # --- input modifiers (manipulators) --------------------------------------------
    def set_input_modifiers(self, modifiers: Sequence[tuple[int, InputModifier]]) -> None:
        """From the next :meth:`gather` on, apply each modifier to its Real input, in order.

        Both wrappers apply the same Python float arithmetic to the same values, so a
        modified run is bit-identical either way.

        Parameters
        ----------
        modifiers : sequence of (int, callable(float) -> float)
            Input index (in ``in_conns`` order) and what it makes of the connection's value;
            empty: none.
        """

    # --- reading -------------------------------------------------------------------
    def get_value(self, kind: str, vr: int) -> list[Any]:
        """A variable's value by FMI type name and value reference.

        Parameters
        ----------
        kind : str
            ``"Real"``, ``"Integer"``, ``"Boolean"`` or ``"String"``.
        vr : int
            Value reference.

        Returns
        -------
        list
            One value.
        """
    def get_number(self, v: Any) -> float:
        """A Boolean or Integer output as a float (for recording).

        Parameters
        ----------
        v : fmpy.model_description.ScalarVariable
            The output.

        Returns
        -------
        float
        """
    def samplers(self, wanted: set[str] | None) -> Sampler:
        """What a recorder reads from this unit, and functions that copy it into a row.

        Parameters
        ----------
        wanted : set of str or None
            ``'inst.var'`` outputs to read (None: every Real, Boolean and Integer output).

        Returns
        -------
        (real_names, fill_real, other_names, fill_other) : Sampler
            ``fill_real(row, c)`` / ``fill_other(row, c)`` write the values into ``row[c:]``
            and return the next column.
        """

    # --- FMU state -----------------------------------------------------------------
    def get_state(self) -> Any:
        """fmi2GetFMUstate.

        Returns
        -------
        object
            A handle for :meth:`set_state`, :meth:`serialize_state` and :meth:`free_state`.
        """
    def set_state(self, state: Any) -> None:
        """fmi2SetFMUstate, then the outputs are read again.

        Parameters
        ----------
        state : object
            From :meth:`get_state` or :meth:`deserialize_state`.
        """
    def free_state(self, state: Any) -> None:
        """fmi2FreeFMUstate.

        Parameters
        ----------
        state : object
            A handle not used again.
        """
    def serialize_state(self, state: Any) -> bytes:
        """fmi2SerializeFMUstate.

        Parameters
        ----------
        state : object
            From :meth:`get_state`.

        Returns
        -------
        bytes
        """
    def deserialize_state(self, blob: bytes) -> Any:
        """fmi2DeSerializeFMUstate.

        Parameters
        ----------
        blob : bytes
            From :meth:`serialize_state` (of either wrapper: the FMU's own bytes).

        Returns
        -------
        object
            A handle for :meth:`set_state`.
        """
    def restore_outputs(self, out: np.ndarray, prev: np.ndarray) -> None:
        """Put saved output buffers back (after :meth:`set_state`, for a resumed run).

        Parameters
        ----------
        out, prev : numpy.ndarray
            ``out_np`` and ``prev_np`` as they were saved.
        """

    # --- tear-down -----------------------------------------------------------------
    def close(self) -> None:
        """Terminate (if allowed), free, unload and remove the extracted files."""


def snapshot(unit: Unit) -> UnitSnapshot:
    """A unit's state between macro steps: its FMU state serialized, copies of its output buffers.

    Parameters
    ----------
    unit : Unit

    Returns
    -------
    UnitSnapshot
    """
    state = unit.get_state()
    try:
        blob = unit.serialize_state(state)
    finally:
        unit.free_state(state)
    return UnitSnapshot(blob, np.array(unit.out_np, dtype=np.float64), np.array(unit.prev_np, dtype=np.float64))


def restore(unit: Unit, saved: UnitSnapshot) -> None:
    """Put a unit back into a :func:`snapshot` (its FMU state, then the master's buffers).

    Parameters
    ----------
    unit : Unit
    saved : UnitSnapshot
    """
    unit.set_state(unit.deserialize_state(saved.state))
    unit.restore_outputs(saved.out, saved.prev)
