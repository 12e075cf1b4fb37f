"""The fast path: a pythonfmu FMU hosted in this interpreter, without its C shim.

A pythonfmu FMU's binary does nothing but import the FMU's own slave class
from its ``resources/`` into the host's interpreter and forward every FMI
call to it.  When the host is Python with the same pythonfmu, the master can
do that itself: :class:`InProcessFMU` loads the slave class from the FMU's
unpacked resources exactly as the shim does (``resources/`` on ``sys.path``,
the module named in ``slavemodule.txt``, the deepest ``Fmi2Slave`` subclass
defined there) and calls it with the shim's semantics — the same call
sequence, the same Python values, ``do_step`` returning False is fmi2Discard,
an exception is fmi2Fatal, the slave's log queue delivered after every call,
FMU state through the slave's own ``_get_fmu_state`` / ``_set_fmu_state``.
It is a :class:`~weldcosim.unit.Unit`, as :class:`~weldcosim.running.RunningFMU`
is (set-up, gather, push, step, pull, FMU state, input modifiers ...), so a
run is bit-identical either way, events and checkpoints included; it only
skips the C calls and their argument conversions.

Module isolation is the builder's: each build has its own module name
(:mod:`weldcosim.build`), so two FMUs of one role from different builds load
side by side, as they do through the shim.
"""
from __future__ import annotations

import importlib
import inspect
import keyword
import operator
import sys
import zipfile
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Sequence

import numpy as np
import pythonfmu
from pythonfmu import Fmi2Slave

from .extraction import extract_fmu, release_fmu
from .running import FMI_STATUS, UnitCallError, first_non_finite, logs_shown_here
from .safeio import ZIP_ERRORS
from .system import Connection, Instance

if TYPE_CHECKING:
    from .unit import InputModifier, Sampler, Unit

_INF = float("inf")

__all__ = ["InProcessFMU", "hostable", "gatherer"]

_CAST = {"Real": float, "Integer": int, "Boolean": bool, "String": str}
_FATAL = FMI_STATUS.index("fatal")
_DISCARD = FMI_STATUS.index("discard")




def hostable(inst: Instance) -> bool:
    """True if ``inst`` is a pythonfmu FMU this interpreter can host in-process.

    That is: written by the pythonfmu this interpreter has (its
    ``generationTool``), with a ``resources/slavemodule.txt``.  Whether its
    Python imports here is found out when it loads.

    Parameters
    ----------
    inst : Instance
        An instance of a system.

    Returns
    -------
    bool
    """
    if (inst.md.generationTool or "") != f"PythonFMU {pythonfmu.__version__}":
        return False
    try:
        with zipfile.ZipFile(inst.path) as z:
            return "resources/slavemodule.txt" in z.namelist()
    except ZIP_ERRORS:
        return False


def gatherer(groups: Sequence[tuple[Any, str, Sequence[int] | None]],
             calls: Sequence[Callable[[], Sequence[Any]]] = (),
             into: Callable[..., Any] | None = None) -> Callable[..., Any]:
    """A function giving, in one tuple: ``getattr(src, kind)[i]`` for each source's indices
    (all of it where the indices are None), then what each call returns; or passing them on.

    Written as one generated expression (``a = s0.out_vals; return (a[3], a[5], *s1.out_vals,
    *c0())``): one Python frame, instead of a loop over the sources that builds a list.  The
    host's inputs (:meth:`InProcessFMU.cycler`) and the recorder's rows (:meth:`weldcosim.master.
    Execution.sampler`) are gathered so, every step.

    Parameters
    ----------
    groups : sequence of (object, str, sequence of int or None)
        A source, the attribute of its values (``out_vals``, ``prev_vals``, ``prev_list``) and
        the indices wanted.
    calls : sequence of callable
        Functions whose sequences follow.
    into : callable, optional
        Where the values go instead of a tuple: the function then takes arguments and returns
        ``into(*args, *values)``, without the tuple in between (the recorder packs a row so:
        0.47 against 0.59 us for Case 1's 33 values).

    Returns
    -------
    callable() -> tuple, or callable(*args) -> what ``into`` returns

    Raises
    ------
    ValueError
        When an attribute is not a Python name.
    """
    if not all(kind.isidentifier() and not keyword.iskeyword(kind) for _, kind, _ in groups):
        raise ValueError(f"not attribute names: {[kind for _, kind, _ in groups]}")
    items = [f"*v{j}" if idx is None else f"v{j}[{int(i)}]"
             for j, (_, _, idx) in enumerate(groups) for i in (idx if idx is not None else [0])]
    items += [f"*c{k}()" for k in range(len(calls))]
    if not items:
        return tuple if into is None else into
    args = [f"s{j}" for j in range(len(groups))] + [f"c{k}" for k in range(len(calls))] + ["into"]
    lines = [f"def make({', '.join(args)}):", "    def gather():" if into is None else "    def gather(*args):"]
    lines += [f"        v{j} = s{j}.{kind}" for j, (_, kind, _) in enumerate(groups)]
    lines += [f"        return ({', '.join(items)},)" if into is None else f"        return into(*args, {', '.join(items)})",
              "    return gather"]
    return _generated("\n".join(lines) + "\n", "make")(*(src for src, _, _ in groups), *calls, into)


def _generated(source: str, name: str, scope: dict | None = None) -> Any:
    # the function ``name`` that ``source`` defines (in ``scope``): this module's code generation
    scope = dict(scope or {})
    exec(source, scope)
    return scope[name]


def _truths(get: Callable[[], Sequence[Any]], n: int) -> Callable[[], tuple]:
    # ``tuple(map(bool, get()))`` generated as ``a0, a1 = get(); return (truth(a0), truth(a1))``: 66
    # against 198 ns for the sensor's one Boolean, every recorded row
    if not n:
        return tuple
    names = [f"a{i}" for i in range(n)]
    return _generated(f"def truths():\n    {', '.join(names)}, = get()\n    return ({', '.join(f'truth({a})' for a in names)},)\n",
                      "truths", {"get": get, "truth": operator.truth})


def _slave_class(module: Any) -> type[Any]:
    """The deepest Fmi2Slave subclass defined in ``module`` (what the shim instantiates)."""
    found = [c for _, c in inspect.getmembers(module, inspect.isclass)
             if issubclass(c, Fmi2Slave) and c is not Fmi2Slave and c.__module__ == module.__name__]
    if not found:
        raise ImportError(f"module {module.__name__} defines no Fmi2Slave subclass")
    return max(found, key=lambda c: len(c.__mro__))


class InProcessFMU:
    """One instance of a pythonfmu :class:`~weldcosim.system.Instance`, hosted in this interpreter:
    a :class:`~weldcosim.unit.Unit` without the FMU's C shim.

    Parameters
    ----------
    inst : Instance
        The instance to load (see :func:`hostable`).
    log : callable(instance, status, category, message)
        Receives the slave's log messages (status by name, as in :data:`~weldcosim.running.FMI_STATUS`).

    Raises
    ------
    ImportError
        When the FMU's slave module does not import here (the master then takes the C interface).
    """

    def __init__(self, inst: Instance, log: Callable[[str, str, str, str], None]) -> None:
        self.inst = inst
        self.name = inst.name
        self._log = log
        self.unzip = extract_fmu(inst.path)        # a sweep's worker keeps it for its next runs
        resources = Path(self.unzip) / "resources"
        self.resources = str(resources)
        try:
            module_name = (resources / "slavemodule.txt").read_text().strip()
            if self.resources not in sys.path:       # as the shim: the FMU's own modules import
                sys.path.append(self.resources)
            self.cls = _slave_class(importlib.import_module(module_name))
        except BaseException:
            self._forget_path()
            release_fmu(self.unzip)
            raise
        self.slave: Any = None
        self.failed = False
        self.fatal = False
        self.instantiated = False
        self.initialized = False
        md = inst.md
        outs = [v for v in md.modelVariables if v.causality == "output"]
        self.real_out = [v.name for v in outs if v.type == "Real"]
        self.other_out = [v for v in outs if v.type != "Real"]
        self.out_n = len(self.real_out)
        self.out_vals: Sequence[float] = [0.0] * self.out_n      # a list, or the kit's tuple (cycler)
        self.prev_vals: Sequence[float] = list(self.out_vals)
        self.index = {name: i for i, name in enumerate(self.real_out)}
        self.read_previously = False
        self.in_n = 0
        self.in_vals: list[float] = []
        self.in_conns: list[Connection] = []
        self._in_names: list[str] = []
        self._in_setters: list[Callable[[Any], None]] = []
        self._plan: list[tuple[Any, str, int]] = []
        self._wire: list[tuple[Callable[[Any], None], Any, str, int]] = []
        self._bulk_set: Callable[[Sequence[Any]], None] | None = None     # see _bulk_setup
        self._bulk_get: Callable[[], tuple] | None = None
        self._fused: Callable[[Sequence[Any], float, float], tuple | None] | None = None   # see cycle
        self._vouched = False                     # _fused is the kit's _vouched_step: its outputs are checked
        self._cycler: Callable[[float, float], None] | None = None       # what cycler made, and for which _fused
        self._cycler_of: Any = None
        self._gather: Callable[[], tuple] = tuple     # the inputs' values from every source (_bulk_setup)
        self._log_queue: list[Any] = []           # the slave's, bound once (_flush_log clears it in place)
        self.in_src: list[tuple[Unit, int, bool]] = []
        self.other_in: list[tuple[Any, int, str, str, bool]] = []
        self.other_prev: list[Any] = []
        self.has_previous_other = False
        self._getters: list[Callable[[], Any]] = []
        self.modifiers: list[tuple[int, InputModifier]] | None = None   # manipulators' (input index, f)

    # --- the arrays the sampler and keep_previous read ------------------------------
    @property
    def out_np(self) -> np.ndarray:
        """As :attr:`weldcosim.unit.Unit.out_np` (a new array)."""
        return np.array(self.out_vals, dtype=float)

    @property
    def prev_np(self) -> np.ndarray:
        """As :attr:`weldcosim.unit.Unit.prev_np` (a new array)."""
        return np.array(self.prev_vals, dtype=float)

    @property
    def prev_list(self) -> list[float]:
        """As :attr:`weldcosim.unit.Unit.prev_list` (a new list)."""
        return list(self.prev_vals)

    # --- calling the slave with the shim's semantics -------------------------------------
    def _flush_log(self) -> None:
        queue = self.slave.log_queue
        for m in queue:
            status = int(m.status)
            self._log(self.name, FMI_STATUS[status] if 0 <= status < len(FMI_STATUS) else str(status),
                      m.category or "", str(m.msg))
        queue.clear()

    def _fail(self, function: str, exc: BaseException) -> UnitCallError:
        """An exception in the slave: fmi2Fatal, logged as the shim logs it."""
        if self.slave is not None:
            self._flush_log()
        self._log(self.name, "fatal", "", f"Fatal py exception encountered: [{function}] "
                                          f"{type(exc).__name__}: {exc}")
        return UnitCallError(self, f"fmi2{function[0].upper()}{function[1:]}", _FATAL)

    def _call(self, function: str, fn: Callable[..., Any], *args: Any) -> Any:
        try:
            value = fn(*args)
        except Exception as exc:
            raise self._fail(function, exc) from None
        if self.slave.log_queue:
            self._flush_log()
        return value

    # --- set-up (the master's phases) ------------------------------------------------
    def instantiate(self) -> None:
        """As :meth:`weldcosim.unit.Unit.instantiate`: construct the slave as the shim does."""
        logs_shown_here()
        try:
            self.slave = self.cls(instance_name=self.name, resources=self.resources, visible=False)
        except Exception as exc:
            raise self._fail("instantiate", exc) from None
        self.instantiated = True
        self._flush_log()
        slave_vars = self.slave.vars
        variables = self.inst.variables
        self._getters = [slave_vars[variables[n].valueReference].getter for n in self.real_out]
        self._in_setters = [self._setter(n) for n in self._in_names]
        # a C-interface source keeps its start-of-step outputs in a numpy array: .tolist() gives floats
        self._wire = [(setter, src, "prev_list" if kind == "prev_vals" and not isinstance(src, InProcessFMU)
                       else kind, i) for setter, (src, kind, i) in zip(self._in_setters, self._plan)]
        self._bulk_setup()

    def _bulk_setup(self) -> None:
        # a kit Component (weldcosim.fmu, each FMU with its own copy: duck-typed) sets its inputs and
        # reads its outputs in one call each, as its setters and getters would one by one
        self._bulk_set = self._bulk_get = self._fused = None
        self._vouched = False
        self._cycler = None
        self._log_queue = self.slave.log_queue
        groups: dict[tuple[int, str], tuple[Any, str, list[str], list[int]]] = {}
        for name, (_, src, kind, i) in zip(self._in_names, self._wire):     # the inputs by source
            g = groups.setdefault((id(src), kind), (src, kind, [], []))
            g[2].append(name)
            g[3].append(i)
        names = [n for g in groups.values() for n in g[2]]
        bulk = getattr(self.slave, "_bulk_io", None)
        io = bulk(names, self.real_out) if callable(bulk) else None
        if io is None:
            return
        self._bulk_set, self._bulk_get = io
        self._gather = gatherer([(src, kind, idx) for src, kind, _, idx in groups.values()])
        fused = getattr(self.slave, "_bulk_step", None)    # an older kit has none: cycle calls one by one
        self._fused = fused(names, self.real_out) if callable(fused) and not self.other_in else None
        # every input from an in-process unit: values this host checked are finite floats (pull, cycle; a
        # checkpoint's are checked when it is loaded), so the kit need not check them again, and the outputs
        # it returns it checked itself (a C-interface source's outputs are checked after the macro step)
        vouched = getattr(self.slave, "_vouched_step", None)
        if (self._fused is not None and callable(vouched)
                and all(isinstance(src, InProcessFMU) for src, _, _, _ in groups.values())):
            step = vouched(names, self.real_out)
            if step is not None:
                self._fused, self._vouched = step, True

    def setup_experiment(self, start_time: float, stop_time: float | None) -> None:
        """As :meth:`weldcosim.unit.Unit.setup_experiment`."""
        self._call("setupExperiment", self.slave.setup_experiment, float(start_time),
                   None if stop_time is None else float(stop_time), None)

    def enter_initialization_mode(self) -> None:
        """As :meth:`weldcosim.unit.Unit.enter_initialization_mode`."""
        self._call("enterInitializationMode", self.slave.enter_initialization_mode)

    def exit_initialization_mode(self) -> None:
        """As :meth:`weldcosim.unit.Unit.exit_initialization_mode`."""
        self._call("exitInitializationMode", self.slave.exit_initialization_mode)

    def _setter(self, name: str) -> Callable[[Any], None]:
        var = self.slave.vars[self.inst.variables[name].valueReference]
        setter = var.setter
        if setter is None:
            def refuse(value: Any) -> None:
                raise TypeError(f"variable {name} cannot be set")
            return refuse
        return setter

    def set_parameters(self) -> None:
        """As :meth:`weldcosim.unit.Unit.set_parameters`, as the shim passes them (Python float, int, bool, str)."""
        for name, value in self.inst.parameters.items():
            kind = self.inst.variables[name].type
            self._call(f"set{kind}", self._setter(name), _CAST[kind](value))

    def set_input_modifiers(self, modifiers: Sequence[tuple[int, "InputModifier"]]) -> None:
        """As :meth:`weldcosim.unit.Unit.set_input_modifiers`."""
        self.modifiers = list(modifiers) or None

    def wire_inputs(self, conns: Sequence[Connection], running: dict[str, "Unit"],
                    reads_previous: Callable[[Connection], bool]) -> None:
        """As :meth:`weldcosim.unit.Unit.wire_inputs` (the sources: this class or RunningFMU)."""
        variables = self.inst.variables
        real = [c for c in conns if variables[c.dst_var].type == "Real"]
        self.other_in = []
        for c in conns:
            kind = variables[c.dst_var].type
            if kind != "Real":
                src = running[c.src]
                self.other_in.append((src, src.inst.variables[c.src_var].valueReference, c.dst_var, kind,
                                      reads_previous(c)))
        self.other_prev = [None] * len(self.other_in)
        self.in_conns = real
        self.in_n = len(real)
        self.in_vals = [0.0] * self.in_n
        self._in_names = [c.dst_var for c in real]
        self.in_src = []
        for c in real:
            src, prev = running[c.src], reads_previous(c)
            src.read_previously |= prev
            self.in_src.append((src, src.index[c.src_var], prev))
        # both kinds of unit keep the newest outputs in out_vals and the start-of-step ones in prev_vals
        self._plan = [(src, "prev_vals" if prev else "out_vals", i) for src, i, prev in self.in_src]
        self.has_previous_other = any(prev for *_, prev in self.other_in)

    # --- the hot loop ---------------------------------------------------------------------
    def keep_previous(self) -> None:
        """As :meth:`weldcosim.unit.Unit.keep_previous` (:meth:`pull` makes a new list)."""
        self.prev_vals = self.out_vals

    def snapshot_other(self) -> None:
        """As :meth:`weldcosim.unit.Unit.snapshot_other`."""
        for j, (src, s_vr, _, kind, prev) in enumerate(self.other_in):
            if prev:
                self.other_prev[j] = src._get(kind, s_vr)

    def gather(self) -> None:
        """As :meth:`weldcosim.unit.Unit.gather` (into the input list)."""
        # float(): a C-interface source keeps its previous outputs as numpy floats
        self.in_vals = [float(getattr(src, kind)[i]) for src, kind, i in self._plan]
        if self.modifiers is not None:              # manipulators acting on this step (weldcosim.events)
            vals = self.in_vals
            for j, modify in self.modifiers:
                vals[j] = modify(vals[j])

    def exchange(self) -> None:
        """As :meth:`weldcosim.unit.Unit.exchange`: in one pass, each source's output straight into its setter."""
        if self.modifiers is not None:      # a manipulator changes an input: gather, modify, then push
            self.gather()
            self.push()
            return
        try:
            if self._bulk_set is not None:
                self._bulk_set(self._gather())
            else:
                for setter, src, kind, i in self._wire:
                    setter(getattr(src, kind)[i])
        except Exception as exc:
            raise self._fail("setReal", exc) from None
        if self.other_in:
            self._push_other()
        elif self.slave.log_queue:
            self._flush_log()

    def push(self) -> None:
        """As :meth:`weldcosim.unit.Unit.push`: through the slave's setters (a setter that raises is fmi2Fatal)."""
        try:
            for setter, value in zip(self._in_setters, self.in_vals):
                setter(value)
        except Exception as exc:
            raise self._fail("setReal", exc) from None
        self._push_other()

    def _push_other(self) -> None:
        for j, (src, s_vr, dst, kind, prev) in enumerate(self.other_in):
            value = self.other_prev[j] if prev else None
            if value is None:
                value = src._get(kind, s_vr)
            self._call(f"set{kind}", self._setter(dst), _CAST[kind](value[0]))
        if self.slave.log_queue:
            self._flush_log()

    def step(self, t: float, h: float) -> None:
        """As :meth:`weldcosim.unit.Unit.step`: False from the slave is fmi2Discard, an exception fmi2Fatal."""
        try:
            ok = self.slave.do_step(t, h)
        except Exception as exc:
            raise self._fail("doStep", exc) from None
        if self.slave.log_queue:
            self._flush_log()
        if not ok:
            raise UnitCallError(self, "fmi2DoStep", _DISCARD)

    def cycle(self, t: float, h: float) -> None:
        """As :meth:`weldcosim.unit.Unit.cycle`, in one call into a kit Component (:meth:`cycler`).

        Otherwise, or while an input modifier is set, the three calls, which raise
        :class:`UnitCallError` as they do.
        """
        if self._fused is None or self.modifiers is not None:
            self.exchange()
            self.step(t, h)
            self.pull()
            return
        self.cycler()(t, h)

    def cycler(self) -> Callable[[float, float], None]:
        """As :meth:`weldcosim.unit.Unit.cycler`: for a kit Component, one call into it per step.

        The kit's ``_bulk_step`` (``_vouched_step`` when every source is in-process) sets the
        inputs, steps and returns the outputs, as its setters, ``do_step`` and getters would one
        after the other (the same values, the same log, in the same order); an exception in it
        is fmi2Fatal of fmi2DoStep (the kit's bulk setter and getter do not raise). While an
        input modifier is set, :meth:`cycle`'s three calls. What the function reads of this
        unit is bound when it is first made after set-up (then kept, while ``_fused`` stays).
        """
        fused = self._fused
        if fused is None:
            return self.cycle
        if self._cycler is not None and self._cycler_of is fused:
            return self._cycler
        slow, fail, log_queue, vouched = self.cycle, self._fail, self._log_queue, self._vouched
        floats = vouched and getattr(fused, "floats", False)      # an older kit's step: converted here
        gather = self._gather

        def cycle(t: float, h: float) -> None:
            if self.modifiers is not None:
                slow(t, h)
                return
            vals = gather()
            try:
                out = fused(vals, t, h)
            except Exception as exc:
                raise fail("doStep", exc) from None
            if log_queue:
                self._flush_log()
            if out is None:
                raise UnitCallError(self, "fmi2DoStep", _DISCARD)
            if floats:        # checked and converted by the kit: its tuple as it is (no copy per step)
                self.out_vals = out
                return
            self.out_vals = got = list(map(float, out))
            if not vouched and not -_INF < sum(got) < _INF:      # as pull (else the kit checked them)
                bad = first_non_finite(self, got)
                if bad is not None:
                    raise bad
        self._cycler, self._cycler_of = cycle, fused
        return cycle

    def pull(self) -> None:
        """As :meth:`weldcosim.unit.Unit.pull`: through the slave's getters, as floats as fmi2GetReal
        returns them; a getter that raises is fmi2Fatal, a NaN or infinite output
        :class:`~weldcosim.running.NonFiniteOutput`."""
        try:
            if self._bulk_get is not None:
                self.out_vals = vals = list(map(float, self._bulk_get()))
            else:
                self.out_vals = vals = [float(g()) for g in self._getters]
        except Exception as exc:
            raise self._fail("getReal", exc) from None
        if self.slave.log_queue:
            self._flush_log()
        if not -_INF < sum(vals) < _INF:       # one C-level sum: NaN or inf in any output (or an overflow)
            bad = first_non_finite(self, vals)
            if bad is not None:
                raise bad

    def _get(self, kind: str, vr: int) -> list[Any]:
        var = self.slave.vars[vr]
        return [self._call(f"get{kind}", lambda: _CAST[kind](var.getter()))]

    def get_value(self, kind: str, vr: int) -> list[Any]:
        """As :meth:`weldcosim.unit.Unit.get_value`: through the slave's getter, cast as the shim casts it."""
        return self._get(kind, vr)

    def get_number(self, v: Any) -> float:
        """As :meth:`weldcosim.unit.Unit.get_number`."""
        return float(self._get(v.type, v.valueReference)[0])

    # --- recording ------------------------------------------------------------------------
    def samplers(self, wanted: set[str] | None) -> "Sampler":
        """As :meth:`weldcosim.unit.Unit.samplers`: Real outputs are the last :meth:`pull`'s, Boolean
        and Integer ones read through their getters."""
        idx = [i for i, v in enumerate(self.real_out) if wanted is None or f"{self.name}.{v}" in wanted]
        n = len(idx)
        whole = idx == list(range(self.out_n))

        def fill_real(row: np.ndarray, c: int) -> int:
            vals = self.out_vals
            row[c:c + n] = vals if whole else [vals[i] for i in idx]
            return c + n
        if whole:     # the recorder may join several units' sequences into one row (master.Execution.sampler)
            fill_real.ref = (self, "out_vals")     # type: ignore[attr-defined]  # replaced each step, never changed
        others = [v for v in self.other_out if v.type in ("Boolean", "Integer")
                  and (wanted is None or f"{self.name}.{v.name}" in wanted)]
        others = [v for kind in ("Boolean", "Integer") for v in others if v.type == kind]
        refs = [(v.valueReference, _CAST[v.type]) for v in others]

        def fill_other(row: np.ndarray, c: int) -> int:
            slave_vars = self.slave.vars
            try:
                for vr, cast in refs:
                    row[c] = cast(slave_vars[vr].getter())      # as fmi2GetBoolean / fmi2GetInteger give it
                    c += 1
            except Exception as exc:
                raise self._fail("getBoolean", exc) from None
            return c

        n_bool = sum(v.type == "Boolean" for v in others)
        names = [v.name for v in others]
        read: list[Callable[[], Sequence[Any]]] = []      # how to read them, found at the first row

        def reader() -> Callable[[], Sequence[Any]]:
            bulk = getattr(self.slave, "_bulk_io", None)
            io = bulk([], names) if callable(bulk) and n_bool == len(names) else None
            if io is None:          # one by one through the getters (an Integer among them, not a kit unit)
                slave_vars = self.slave.vars
                return lambda: [cast(slave_vars[vr].getter()) for vr, cast in refs]
            return _truths(io[1], len(names))   # Booleans only: their getters' values in one call, cast as above

        def other_values() -> Sequence[Any]:
            try:
                if not read:
                    read.append(reader())
                return read[0]()
            except Exception as exc:
                raise self._fail("getBoolean", exc) from None
        fill_other.values = other_values          # type: ignore[attr-defined]
        return [self.real_out[i] for i in idx], fill_real, [v.name for v in others], fill_other

    # --- FMU state ------------------------------------------------------------------------
    def get_state(self) -> Any:
        """As :meth:`weldcosim.unit.Unit.get_state`: the slave's own state object (its ``_get_fmu_state``)."""
        return self._call("getFMUstate", self.slave._get_fmu_state)

    def set_state(self, state: Any) -> None:
        """As :meth:`weldcosim.unit.Unit.set_state`."""
        self._call("setFMUstate", self.slave._set_fmu_state, state)
        self.pull()

    def free_state(self, state: Any) -> None:
        """As :meth:`weldcosim.unit.Unit.free_state`: nothing to free (the shim drops its reference,
        so does the caller)."""

    def restore_outputs(self, out: np.ndarray, prev: np.ndarray) -> None:
        """As :meth:`weldcosim.unit.Unit.restore_outputs` (as Python floats: the same values)."""
        self.out_vals = out.tolist()
        self.prev_vals = prev.tolist()

    def serialize_state(self, state: Any) -> bytes:
        """As :meth:`weldcosim.unit.Unit.serialize_state`."""
        return bytes(self._call("serializeFMUstate", self.slave._fmu_state_to_bytes, state))

    def deserialize_state(self, blob: bytes) -> Any:
        """As :meth:`weldcosim.unit.Unit.deserialize_state`."""
        return self._call("deSerializeFMUstate", self.slave._fmu_state_from_bytes, bytes(blob))

    # --- tear-down --------------------------------------------------------------------------
    def _forget_path(self) -> None:
        if self.resources in sys.path:
            sys.path.remove(self.resources)

    def close(self) -> None:
        """As :meth:`weldcosim.unit.Unit.close`: drops the slave."""
        try:
            if self.instantiated and not self.fatal and self.initialized and not self.failed:
                try:
                    self._call("terminate", self.slave.terminate)
                except UnitCallError:
                    pass
        finally:
            self.slave = None
            self._forget_path()
            release_fmu(self.unzip)
