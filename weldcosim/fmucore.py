"""What the component kit does whatever the FMI version: the equations' life cycle.

:class:`ComponentCore` is the part of :class:`weldcosim.fmu.Component`
(FMI 2.0, pythonfmu) and :class:`weldcosim.fmu3.Component` (FMI 3.0,
pythonfmu3) that does not depend on the FMI version: the variables from the
role's contract, lazily evaluated and cached outputs, input and output
checks, refused steps, the parameter check and the FMU state beyond the
registered variables.  Each version's module adds only its glue: the
variable classes and enumerations, the status codes and the
modelDescription.  It imports no pythonfmu: the FMU builder copies it into
every FMU's package beside the glue of its version.
"""
from __future__ import annotations

import atexit
import ctypes
import json
import keyword
import math
import os
import sys
import threading
from operator import attrgetter
from typing import TYPE_CHECKING, Any, Callable

from .contract import ROLES, STOP_TO_STDERR_ENV
from .laws import tracking
from .laws.parameters import ParameterError as ConfigError

__all__ = ["ComponentCore", "guard_exit", "TrackingCore", "ConfigError", "EMPTY"]

EMPTY = {"Real": 0.0, "Integer": 0, "Boolean": False, "String": ""}
"""The value of a variable without a start value, by contract type."""


def _plain(names):
    """Whether every name can be written as ``obj.name`` in generated code (else the generic form)."""
    return all(n.isidentifier() and not keyword.iskeyword(n) for n in names)


def _fields(names, obj):
    """``obj.a, obj.b, ...``: the attributes as generated code writes them (names checked by :func:`_plain`)."""
    return ", ".join(f"{obj}.{n}" for n in names)


def _generated(source, name):
    scope: dict = {}
    exec(source, scope)
    return scope[name]


def _reader(names):
    """A function of the object giving the tuple of these attributes.

    Generated as ``return (obj.a, obj.b, ...)``: twice as fast as ``attrgetter(*names)``
    (0.12 against 0.24 us for the plant's 12 outputs), every step.  ``attrgetter`` where a
    name is not an identifier.
    """
    if not names:
        return lambda obj: ()
    if not _plain(names):
        get = attrgetter(*names)
        return get if len(names) > 1 else (lambda obj: (get(obj),))
    return _generated(f"def read(obj):\n    return ({_fields(names, 'obj')},)\n", "read")


def _assigner(names):
    """A function ``assign(obj, values)`` setting these attributes of obj to values, in order.

    Written as one unpacking assignment (``obj.a, obj.b = values``): 4-5x faster than
    ``obj.__dict__.update(zip(names, values))`` for a unit's inputs, every step.  Only for
    names that are identifiers, which the kit's variables are (else the dict update).
    """
    if not names:
        return lambda obj, values: None
    if not _plain(names):
        return lambda obj, values: obj.__dict__.update(zip(names, values))
    return _generated(f"def assign(obj, values):\n    {_fields(names, 'obj')}, = values\n", "assign")


def _attrs(names, reader):
    """The tuple of these attributes of ``self`` as an expression: written out, else through ``reader``."""
    if not names:
        return "()"
    return f"({_fields(names, 'self')},)" if _plain(names) else f"{reader}(self)"


# ComponentCore._stepper's step, with a unit's inputs, states and outputs written out: the attribute
# reads cost half of attrgetter's, and no call is made for them (0.4 us a step for the plant)
_STEP = """
def make(self, advance, compute_outputs, check_step, isfinite, refused, assign, read_states, read_outputs):
    def step(values, current_time, step_size):
        {assign}
        before = {states}
        configured = self._configured
        t_end = current_time + step_size
        try:
            if not configured:
                self.configure()
                self._configured = True
            advance(current_time, step_size)
            compute_outputs(t_end)
            out = {outputs}
            total = sum(out)
            if not isfinite(total):
                self._non_finite()
            check_step(t_end)
        except (ValueError, ArithmeticError) as exc:
            return refused(exc, before, configured, t_end)
        self._time = t_end
        self._stale = False
        if type(total) is not float:
            # a numpy scalar (or another number) among the outputs: converted as fmi2GetReal would; a
            # tuple of floats sums to a float, and an int among floats is kept (its value is exact)
            out = tuple(map(float, out))
        return out
    return step
"""


_GUARDED: set = set()
"""The binaries whose exit-time release :func:`guard_exit` has registered (once each)."""


def guard_exit(binary: str) -> None:
    """Release pythonfmu's interpreter state when a Python host exits, before the C runtime does.

    pythonfmu's and pythonfmu3's binaries keep a global ``shared_ptr<PyState>``.  At process
    exit the C runtime destroys it (a static destructor), then the library's ELF destructor
    (``finalizePythonInterpreter``) assigns null to the destroyed pointer and releases its
    control block a second time: a use-after-free that valgrind shows on every run and that
    corrupts the heap in a few percent of them ("free(): corrupted unsorted chunks", SIGABRT
    after the results are written).  It hits any Python host (fmpy, libcosimpy): they load the
    binary into their own interpreter.  Called on an instance's creation, this registers an
    ``atexit`` hook, once per binary, that calls ``finalizePythonInterpreter`` while the
    library is still whole; both exit-time releases then find a null pointer.

    The hook acts only on the process's main thread, where a Python host's interpreter exits.
    Under a non-Python host (libcosim, ecos) pythonfmu runs ``Py_Finalize`` on its own worker
    thread from inside that release, and calling it again there would be the double release.
    A binary the host has not loaded (the in-process path, no binary) registers nothing.

    Parameters
    ----------
    binary : str
        Path of this FMU's shared library in the host's extracted copy.
    """
    if binary in _GUARDED or not sys.platform.startswith("linux"):
        return
    try:      # RTLD_NOLOAD: a handle only to the copy the host has loaded, never a second load
        release = ctypes.CDLL(binary, mode=os.RTLD_NOLOAD | os.RTLD_NOW).finalizePythonInterpreter
    except (OSError, AttributeError):
        return
    release.restype = None
    _GUARDED.add(binary)

    def release_on_exit() -> None:
        if threading.get_native_id() == os.getpid():
            release()
    atexit.register(release_on_exit)


def _tuples(value: Any) -> Any:
    """``value`` read from JSON with its lists as tuples, at every depth."""
    if isinstance(value, list):
        return tuple(_tuples(v) for v in value)
    if isinstance(value, dict):
        return {k: _tuples(v) for k, v in value.items()}
    return value


class ComponentCore:
    """The FMI-version-independent part of a component FMU (a mixin before the pythonfmu slave class).

    The version's ``Component`` (:class:`weldcosim.fmu.Component`,
    :class:`weldcosim.fmu3.Component`) puts it first among its bases and adds
    ``_variable`` (a contract :class:`~weldcosim.contract.Variable` as that
    version's pythonfmu variable), ``_STATUS`` (the version's status codes by
    name) and ``to_xml``.

    Outputs are evaluated lazily: setting an input or a parameter marks them
    stale, and reading a stale output recomputes all outputs from the current
    inputs, parameters, states and time, once, then caches them.  So
    direct-feedthrough outputs are right in initialization mode and after a
    set without a step, and the step loop (set inputs, doStep, get outputs)
    computes them exactly once.

    Class attributes a subclass sets: ``role`` (a key of
    :data:`weldcosim.contract.ROLES`); ``states`` (attributes a step changes,
    restored when it is refused); ``extra_state`` (attributes beyond the FMI
    variables that an FMU state must hold); ``own_parameters`` (a tuple of
    :class:`Variable`, parameters replacing the contract's of the same name or
    added); ``check_parameters`` (``staticmethod(f)``, ``f(dict) -> dict``
    replacing the role's check, raising ``ParameterError`` naming the parameter).

    Parameters
    ----------
    **kwargs
        Passed to the pythonfmu slave class (``pythonfmu.Fmi2Slave`` or
        ``pythonfmu3.Fmi3Slave``): ``instance_name``, ``resources``, ``visible``, ...
    """

    _STATUS: dict = {}                # the version's status codes: "error", "discard"
    _PLATFORM: str = ""               # the version's binaries/<platform> folder on Linux

    role: str = ""
    own_parameters: tuple = ()       # Variables: parameters replacing the contract's of the same name, or new
    check_parameters = None          # callable(dict) -> dict replacing the role's check (Role.check)
    states: tuple = ()               # what a step changes (besides outputs): restored when it is refused
    extra_state: tuple = ()          # attributes beyond the FMI variables that a state must hold
    params: dict = {}                # every parameter's value, as of the last configure
    derived: dict = {}               # what the role's parameter check derived from them

    if TYPE_CHECKING:
        # what the classes after this mixin provide: the pythonfmu slave (Fmi2Slave, Fmi3Slave) ...
        instance_name: str

        def register_variable(self, var: Any, nested: bool = True) -> None: ...

        def log(self, msg: str, status: Any = ..., category: str | None = None, debug: Any = None) -> None: ...

        # ... and the version's Component: the contract variable as that version's pythonfmu variable
        def _variable(self, v: Any) -> Any: ...

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        resources = kwargs.get("resources")
        if resources and self._PLATFORM:
            guard_exit(os.path.join(os.path.dirname(os.path.normpath(resources)), "binaries", self._PLATFORM,
                                    type(self).__name__ + ".so"))
        if self.role not in ROLES:
            raise ValueError(f"{type(self).__name__}.role = {self.role!r}: expected one of {', '.join(ROLES)}")
        self.spec = ROLES[self.role]
        self.description = self.spec.description
        own = {v.name: v for v in self.own_parameters}
        self.fmi_variables = [own.pop(v.name, v) for v in self.spec.variables] + list(own.values())
        """The FMU's variables: the contract's, with :attr:`own_parameters` in place or added."""
        self._by_name = {v.name: v for v in self.fmi_variables}
        self._time = 0.0
        self._stale = True
        self._configured = False
        self._initialized = False
        self._inputs = [v.name for v in self.spec.by_causality("input")]
        self._outputs = [v.name for v in self.spec.by_causality("output") if v.type == "Real"]
        # the per-step checks read these in one call each; a sum is finite only if every term is
        self._read_inputs = _reader(self._inputs)
        self._read_outputs = _reader(self._outputs)
        self._read_states = _reader(list(self.states))
        for v in self.fmi_variables:
            setattr(self, v.name, v.start if v.start is not None else EMPTY[v.type])
            self.register_variable(self._variable(v))

    # --- variables -------------------------------------------------------------
    def _param_setter(self, name):
        def set_(value):
            setattr(self, name, value)
            self._configured = False
            self._stale = True
        return set_

    def _input_setter(self, name):
        def set_(value):
            setattr(self, name, value)
            self._stale = True
        set_.kit_input = name            # a plain input setter: what _bulk_io may do in one call
        return set_

    def _output_getter(self, name):
        def get():
            if self._stale:
                self._fresh()
            return getattr(self, name)
        get.kit_output = name
        return get

    def _fresh(self):
        try:
            self._refresh()
        except ConfigError as exc:     # say why before pythonfmu reports a fatal error
            self._say(str(exc), self._STATUS["error"])
            raise

    def _bulk_io(self, inputs, outputs):
        """For an in-process host: set these inputs and read these outputs in one call each.

        ``set_inputs(values)`` does what the inputs' setters do one by one, and
        ``get_outputs()`` returns the tuple the outputs' getters return one by one
        (the outputs computed first if stale).  None when a variable's setter or
        getter is not the kit's plain one (a subclass changed it), or an attribute
        is not a plain instance attribute: then the host calls them one by one.

        Parameters
        ----------
        inputs, outputs : sequence of str
            Input and output names.

        Returns
        -------
        (set_inputs, get_outputs) or None
        """
        by_name = {v.name: v for v in self.vars.values()}
        cls = type(self)
        for n in (*inputs, *outputs):
            if n not in by_name or hasattr(type(getattr(cls, n, None)), "__set__"):
                return None
        if (cls.__setattr__ is not object.__setattr__
                or any(getattr(by_name[n].setter, "kit_input", None) != n for n in inputs)
                or any(getattr(by_name[n].getter, "kit_output", None) != n for n in outputs)):
            return None
        names, attrs, read = tuple(inputs), self.__dict__, _reader(list(outputs))

        def set_inputs(values):
            if names:
                attrs.update(zip(names, values))
                self._stale = True

        def get_outputs():
            if self._stale:
                self._fresh()
            return read(self)
        return set_inputs, get_outputs

    def _bulk_step(self, inputs, outputs):
        """For an in-process host: set these inputs, take a step and read these outputs in one call.

        ``cycle(values, t, h)`` does what :meth:`_bulk_io`'s ``set_inputs(values)``,
        :meth:`do_step` and ``get_outputs()`` do one after the other, and returns the
        outputs' tuple, or None when the step was refused (do_step returned False).
        None under the same conditions as :meth:`_bulk_io`.

        Parameters
        ----------
        inputs, outputs : sequence of str
            Input and output names.

        Returns
        -------
        callable(values, t, h) -> tuple or None, or None
        """
        if self._bulk_io(inputs, outputs) is None:
            return None
        names, attrs, read = tuple(inputs), self.__dict__, _reader(list(outputs))

        def cycle(values, t, h):
            if names:
                attrs.update(zip(names, values))
                self._stale = True
            if not self.do_step(t, h):
                return None
            if self._stale:
                self._fresh()
            return read(self)
        return cycle

    def _vouched_step(self, inputs, outputs):
        """:meth:`_bulk_step` for a host that vouches its input values are finite floats (it checked them).

        ``cycle(values, t, h)`` does what :meth:`_bulk_step`'s does without the input check
        of :meth:`do_step`, and returns the tuple of outputs the step checked as finite (so
        the host need not check them again) and as floats (a numpy scalar converted with ``float``,
        as fmi2GetReal would; an int among floats is kept: its value is exact), or None when the
        step was refused; the function's ``floats`` attribute says so.  A host
        that cannot vouch for every value (a C-interface source, a modifier) uses
        :meth:`_bulk_step` or :meth:`do_step`, which refuse a non-finite input with a message.
        None when ``outputs`` are not every Real output in the contract's order (the ones
        the step checks), or under the conditions of :meth:`_bulk_io`.

        Parameters
        ----------
        inputs, outputs : sequence of str
            Input and output names.

        Returns
        -------
        callable(values, t, h) -> tuple or None, or None
        """
        if list(outputs) != self._outputs or self._bulk_io(inputs, outputs) is None:
            return None
        return self._stepper(tuple(inputs))

    # --- hooks for the components ------------------------------------------------
    def configure(self) -> None:
        """Check the parameters (laws/parameters.py, shared with the scenario loader) and keep
        what the equations derive from them in ``self.derived``.

        Raises
        ------
        ParameterError
            Naming the invalid parameter and what was expected.
        """
        self.params = {v.name: getattr(self, v.name) for v in self.fmi_variables if v.causality == "parameter"}
        check = type(self).check_parameters
        self.derived = check(self.params) if check is not None else self.spec.check(self.params)
        if self._initialized:
            self.retune(self._time)

    def retune(self, t: float) -> None:
        """After a tunable parameter was set between steps, at time t: what the states need for it.

        Called by :meth:`configure` after initialization, also when nothing changed (an FMU state
        restored): the states stay (the gains act through the law), a sensor re-anchors its
        time law where R is when v_weld changed (docs/model.md §7.2).

        Parameters
        ----------
        t : float
            The communication point the new values act from [s].
        """

    def initialize(self) -> None:
        """Set the states from the parameters (called until initialization ends)."""

    def advance(self, t: float, h: float) -> None:
        """Integrate the states from t to t + h with the inputs held.

        Parameters
        ----------
        t : float
            Start of the step [s].
        h : float
            Step size [s].
        """

    def compute_outputs(self, t: float) -> None:
        """Compute every output at time t from inputs, parameters and states.

        No side effects: outputs are also computed when a host reads them
        without stepping.

        Parameters
        ----------
        t : float
            Time the outputs are for [s].
        """
        raise NotImplementedError

    def check_step(self, t: float) -> None:
        """After a step's outputs: refuse the step (``self.stop``) if the law cannot go on.

        It may keep what it needs for the next step, but changes no output: a host that
        vouches for its inputs (:meth:`_vouched_step`) gets the outputs as they were checked.

        Parameters
        ----------
        t : float
            End of the step [s].
        """

    # --- FMI life cycle ---------------------------------------------------------
    def _refresh(self):
        if not self._configured:
            self.configure()
            self._configured = True
        if not self._initialized:
            self.initialize()
        self.compute_outputs(self._time)
        self._stale = False

    def setup_experiment(self, start_time: float, stop_time: float | None = None,
                         tolerance: float | None = None) -> None:
        """fmi2SetupExperiment (FMI 3.0: part of fmi3EnterInitializationMode): time starts at ``start_time``.

        Parameters
        ----------
        start_time : float
            [s]
        stop_time : float or None
            [s] (not used).
        tolerance : float or None
            Not used.
        """
        self._time = float(start_time)
        self._stale = True

    def exit_initialization_mode(self) -> None:
        """fmi2ExitInitializationMode: configure, initialize the states and compute the outputs.

        Raises
        ------
        ParameterError
            When a parameter is invalid (logged as an error first).
        """
        try:
            self._refresh()
        except ConfigError as exc:
            self._say(str(exc), self._STATUS["error"])
            raise
        self._initialized = True

    def _say(self, text: str, status: Any) -> None:
        # why the FMU refuses: logged, and on stderr for a host that shows no log (fmpy simulate)
        self.log(text, status)
        if os.environ.get(STOP_TO_STDERR_ENV) != "0":
            print(f"{self.instance_name} [{status.name.upper()}]: {text}", file=sys.stderr, flush=True)

    def do_step(self, current_time: float, step_size: float) -> bool:
        """fmi2DoStep: advance the states and compute the outputs at the end of the step.

        A non-finite input, a non-finite output or a step the law refuses
        (:meth:`stop`) leaves the FMU where it was and returns False
        (fmi2Discard), with a log message saying why.

        Parameters
        ----------
        current_time : float
            Start of the step [s].
        step_size : float
            Communication step [s].

        Returns
        -------
        bool
            True if the step was taken.
        """
        values = self._read_inputs(self)
        try:
            finite = math.isfinite(sum(values))
        except (TypeError, OverflowError):      # a String input, a huge Integer: one by one
            finite = False
        if not finite:              # find the culprit (or none: a finite sum overflowed)
            for name, value in zip(self._inputs, values):
                if isinstance(value, float) and not math.isfinite(value):
                    self._say(f"input {name} = {value} at t = {current_time:g} s is not finite",
                              self._STATUS["discard"])
                    return False
        return (self._checked_step or self._stepper(()))(None, current_time, step_size) is not None

    # do_step after its input check, made by the first do_step: _checked_step(None, t, h) gives the
    # outputs as checked (every Real output), None if refused
    _checked_step: Callable[[Any, float, float], tuple | None] | None = None

    def _stepper(self, names: tuple) -> Callable[[Any, float, float], tuple | None]:
        # step(values, t, h): set the inputs ``names`` to ``values``, then the checked step. One frame
        # per step, generated with the unit's names written out (_STEP), the hooks bound once (an
        # in-process host calls it every step: _vouched_step)
        helpers = {"advance": self.advance, "compute_outputs": self.compute_outputs,
                   "check_step": self.check_step, "isfinite": math.isfinite, "refused": self._refused,
                   "assign": _assigner(names), "read_states": self._read_states,
                   "read_outputs": self._read_outputs}
        source = _STEP.format(
            assign=(f"{_fields(names, 'self')}, = values" if _plain(names) else "assign(self, values)")
            if names else "pass",
            states=_attrs(self.states, "read_states"), outputs=_attrs(self._outputs, "read_outputs"))
        step = _generated(source, "make")(self, **helpers)
        step.floats = True        # its outputs are floats (an in-process host keeps them)
        if not names:
            self._checked_step = step
        return step

    def _refused(self, exc: Exception, before: tuple, configured: bool, t_end: float) -> None:
        # a refused step leaves the FMU where it was
        for n, v in zip(self.states, before):
            setattr(self, n, v)
        self._configured = configured        # a retune in it is undone with the states
        self._stale = True
        self._say(f"t = {t_end:g} s: {exc}", self._STATUS["discard"])

    def _non_finite(self) -> None:
        # the output that is not finite (none: a finite sum overflowed)
        bad = next((n for n in self._outputs if not math.isfinite(getattr(self, n))), None)
        if bad is not None:
            raise ArithmeticError(f"output {bad} became {getattr(self, bad)}")

    def stop(self, message: str) -> None:
        """Refuse the step with a message (the law detected an unrecoverable condition).

        Parameters
        ----------
        message : str
            Logged with the refused step.

        Raises
        ------
        ValueError
            Always: :meth:`do_step` turns it into fmi2Discard.
        """
        raise ValueError(message)

    # --- FMU state: the variables plus what the equations keep besides ----------------
    def _get_fmu_state(self):
        state = super()._get_fmu_state()
        for k in ("_time", "_initialized", *self.extra_state):
            state[k] = getattr(self, k)
        return state

    @staticmethod
    def _fmu_state_from_bytes(state: bytes) -> dict:
        # JSON has no tuples: every sequence a state holds was one (what the laws take; compiled laws,
        # weldcosim.compiled, check it), so its arrays come back as tuples
        return _tuples(json.loads(state.decode("utf-8")))

    def _set_fmu_state(self, state):
        super()._set_fmu_state(state)
        self.configure()
        self._configured = True
        self._stale = False          # outputs were restored as they were


class TrackingCore:
    """Base of the manipulator controllers (a mixin before the version's Component: ``TrackingController``
    of :mod:`weldcosim.fmu` and :mod:`weldcosim.fmu3`): the held step's memory, and the hold
    (docs/model.md §8.7-8.9).

    What a host read after the last doStep was held over the step just
    taken: :meth:`advance` takes it into the memory the laws need (the last
    two steps' joint rates and platform twist, the plan the held rates came
    from, the step length), whatever a host recomputed since.  A subclass
    implements :meth:`law` (and :meth:`twist`, :meth:`rate_bound` for the
    step-exact hold); :meth:`compute_outputs` maps the variables to it.
    A subclass sets ``role = "manipulator_controller"`` (the builder reads it there).
    """

    extra_state = states = ("_damped", "_hold", "_past", "_last_plan", "_older_plan", "_out")
    _damped = False            # inside the damped least-squares region
    _hold = 0.0                # s: the last step, taken as the next hold (docs/model.md §8.7); 0: none yet
    _past: tuple = ()          # the last two steps' (joint rates, platform twist), newest first (§8.9)
    _last_plan: tuple | None = None   # (errors, v_R, omega_R, hold) the last step's held rates were planned with
    _older_plan: tuple | None = None  # the plan of the step before (a change read under Jacobi, §8.9)
    _out: tuple | None = None  # the last doStep's (joint rates, platform twist they were for, plan); None: the start's
    # scratch of the latest compute_outputs (not states: taken into _out at the end of each doStep)
    _fed = (0.0, 0.0)
    _plan: tuple | None = None

    if TYPE_CHECKING:
        # what the version's Component after this mixin provides: the manipulator controller's
        # FMI variables (docs/interfaces.md), the status codes and the log
        e_1: float
        e_2: float
        e_3: float
        v_R: float
        omega_R: float
        theta_1: float
        theta_2: float
        theta_3: float
        v_P: float
        omega_P: float
        dtheta_1: float
        dtheta_2: float
        dtheta_3: float
        v_E: float
        omega_E: float
        l_1: float
        l_2: float
        l_3: float
        hold_0: float
        coupling: str
        step_exact: bool
        midpoint_hold: bool
        _STATUS: dict

        def log(self, msg: str, status: Any = ..., category: str | None = None, debug: Any = None) -> None: ...

    def advance(self, t: float, h: float) -> None:
        """Take what was held over this step into the memory.

        Parameters
        ----------
        t : float
            Start of the step [s].
        h : float
            Step size [s]: the next hold.
        """
        self._hold = h
        # what was held over this step: the last doStep's outputs, whatever a host recomputed since
        rates, fed, plan = self._out or ((self.dtheta_1, self.dtheta_2, self.dtheta_3), self._fed, self._plan)
        past = self._past
        self._past = ((tuple(rates), tuple(fed)), past[0]) if past else ((tuple(rates), tuple(fed)),)
        self._older_plan, self._last_plan = self._last_plan, plan

    def check_step(self, t: float) -> None:
        """Keep this doStep's outputs: what the host holds over the next step.

        Parameters
        ----------
        t : float
            End of the step [s].
        """
        self._out = ((self.dtheta_1, self.dtheta_2, self.dtheta_3), self._fed, self._plan)

    def twist(self, v_R: float, omega_R: float) -> Callable[[float, float, float], tuple]:
        """The torch twist law as a function of the errors (for the junction inside a step, §8.8).

        Parameters
        ----------
        v_R : float
            Reference speed [m/s].
        omega_R : float
            Reference turn rate [rad/s].

        Returns
        -------
        callable(e_1, e_2, e_3) -> (v_E, omega_E)
        """
        raise NotImplementedError

    def rate_bound(self) -> float:
        """The fastest rate of the error dynamics [1/s] (bounds the junction search, §8.8).

        Returns
        -------
        float
        """
        raise NotImplementedError

    def law(self, e: tuple, theta: tuple, hold: float, start: tuple | None) -> tuple:
        """The joint rates and torch twist: the subclass's law of ``weldcosim.laws.tracking``.

        Parameters
        ----------
        e : tuple of float
            (e_1, e_2, e_3) at present [m, m, rad].
        theta : tuple of float
            Joint angles at present [rad].
        hold : float
            The hold the rates are planned for [s].
        start : tuple of float or None
            The errors at the junction inside the last step (step-exact hold), or None.

        Returns
        -------
        tuple
            (dtheta_1, dtheta_2, dtheta_3, v_E, omega_E, damped).
        """
        raise NotImplementedError

    def damped_message(self, t: float, damped: bool) -> tuple[str, Any]:
        """The log message when the rates enter (damped) or leave the damped least-squares region.

        Parameters
        ----------
        t : float
            Time [s].
        damped : bool
            True when entering.

        Returns
        -------
        (str, status)
            The status is the version's (``_STATUS``).
        """
        return (f"t = {t:g} s: {'entered' if damped else 'left'} the damped least-squares region "
                f"(theta_2 = {self.theta_2:.4f} rad)", self._STATUS["warning" if damped else "ok"])

    def compute_outputs(self, t: float) -> None:
        """The joint rates and torch twist from the errors, the joints and the platform twist.

        Parameters
        ----------
        t : float
            Time the outputs are for [s].
        """
        v_R, omega_R, step_exact, coupling, last = self.v_R, self.omega_R, self.step_exact, self.coupling, self._hold
        self._fed = (self.v_P, self.omega_P)
        e, theta = tracking.present(coupling, self.e_1, self.e_2, self.e_3, v_R, omega_R,
                                    (self.theta_1, self.theta_2, self.theta_3), self._past, last,
                                    self.l_1, self.l_2, self.l_3)
        hold = tracking.hold_for(step_exact, self.midpoint_hold, last, self.hold_0)
        start = None
        if not step_exact or not tracking.reference_changed(v_R, omega_R, self._last_plan):
            pass                                     # no junction (the laws' test, without the call)
        elif coupling != "jacobi":                   # a junction inside the last step (§8.8)
            start = tracking.junction_start(*e, v_R, omega_R, self._last_plan, self.twist, self.rate_bound())
        else:                                        # ... inside the step before, read late (§8.9)
            start = tracking.delayed_junction_start(*e, v_R, omega_R, (self._last_plan, self._older_plan),
                                                    self.twist, self.rate_bound())
        (self.dtheta_1, self.dtheta_2, self.dtheta_3, self.v_E, self.omega_E, damped) = self.law(
            e, theta, hold, start)
        self._plan = (*(start or e), v_R, omega_R, hold)
        if damped != self._damped:        # log the transitions, not every step
            self._damped = damped
            self.log(*self.damped_message(t, damped))
