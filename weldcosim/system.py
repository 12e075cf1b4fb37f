"""A co-simulation system: FMU instances and the connections between them.

Domain-agnostic: it knows FMUs, variables and connections, nothing of
welding.  A :class:`System` is built once and checked as it is built (every
variable exists with the right causality, type and unit; an input takes one
connection); :meth:`System.order` gives the Gauss–Seidel order from the
FMUs' ModelStructure and names an algebraic loop.  The
:class:`~weldcosim.master.Master` runs it.
"""
from __future__ import annotations

import difflib
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable

import fmpy
from fmpy.model_description import ScalarVariable

from .extraction import model_description
from .fmitypes import check_value
from .limits import MAX_ARCHIVE_MEMBERS, MAX_FMU_BYTES
from .safeio import ZIP_ERRORS, ArchiveError, check_zip

__all__ = ["MasterError", "Connection", "Instance", "System", "unit_of", "split_ref", "CONTRACT_TYPES"]

CONTRACT_TYPES = {"Float64": "Real", "Int32": "Integer", "Boolean": "Boolean", "String": "String"}
"""FMI 3.0 types by the names the contract and the master use (FMI 2.0's); other FMI 3.0 types keep theirs."""


class MasterError(Exception):
    """A system cannot be built or run; the message says where and why."""


@dataclass
class Connection:
    """Output ``src.src_var`` drives input ``dst.dst_var``.

    Attributes
    ----------
    src, src_var : str
        Source instance and its output.
    dst, dst_var : str
        Destination instance and its input.
    delayed : bool
        The input reads the value of the previous macro step (it breaks an
        algebraic loop and imposes no step order).
    """
    src: str
    src_var: str
    dst: str
    dst_var: str
    delayed: bool = False

    def __str__(self) -> str:
        return f"{self.src}.{self.src_var} -> {self.dst}.{self.dst_var}{' (delayed)' if self.delayed else ''}"


def unit_of(v: ScalarVariable) -> str | None:
    """A variable's unit: its own, else its declared type's (FMI 2.0).

    Parameters
    ----------
    v : fmpy.model_description.ScalarVariable
        A variable of a model description.

    Returns
    -------
    str or None
        The unit's name, None when it has none.
    """
    return v.unit or (v.declaredType.unit if v.declaredType is not None else None)


def split_ref(ref: str) -> tuple[str, str]:
    """Split ``'<instance>.<variable>'``; raises :class:`MasterError` otherwise.

    Parameters
    ----------
    ref : str
        ``'<instance>.<variable>'``.

    Returns
    -------
    (instance, variable) : tuple of str

    Raises
    ------
    MasterError
        When ``ref`` has no dot or an empty part.
    """
    inst, dot, var = ref.partition(".")
    if not dot or not inst or not var:
        raise MasterError(f"'{ref}': expected '<instance>.<variable>'")
    return inst, var


def _suggest(name: str, names: Iterable[str]) -> str:
    names = list(names)
    same = [n for n in names if n.lower() == name.lower()]
    close = same or difflib.get_close_matches(name, names, n=1)
    return f" (did you mean '{close[0]}'?)" if close else ""


def _slave_module_problem(path: Path, members: list[str]) -> str | None:
    """What is wrong with a pythonfmu FMU's slave module, or None (no pythonfmu FMU, or all there).

    pythonfmu's binary imports the module that ``resources/slavemodule.txt`` names from
    ``resources/``; without it, fmi2Instantiate crashes the process (a segfault, not a status).
    """
    if "resources/slavemodule.txt" not in members:
        return None
    with zipfile.ZipFile(path) as z:
        text = z.read("resources/slavemodule.txt")[:1000].decode("utf-8", errors="replace").strip()
    if not text.isidentifier():
        return (f"resources/slavemodule.txt: expected the name of the pythonfmu slave module, found {text[:80]!r}")
    there = [m for m in members if m in (f"resources/{text}.py", f"resources/{text}.pyc", f"resources/{text}/__init__.py")
             or (m.startswith(f"resources/{text}.") and m.endswith((".so", ".pyd")))]
    if not there:
        return (f"resources/slavemodule.txt names the Python module '{text}', but resources/ has no {text}.py: "
                f"refused before fmi2Instantiate, where pythonfmu would crash the process; rebuild the FMU "
                f"(weldcosim build-component)")
    return None


class Instance:
    """One FMU in a system: its model description, parameters and direct feedthrough.

    Parameters
    ----------
    name : str
        Instance name, unique in its system.
    path : str or Path
        The ``.fmu`` file (FMI 2.0 or 3.0 co-simulation, with a binary for this platform).  Of an
        FMI 3.0 FMU the variables' types read as the contract's (Float64 as ``Real``, Int32 as
        ``Integer``: :data:`CONTRACT_TYPES`); :attr:`fmi_version` says which it is.
    parameters : dict, optional
        Parameter (or input start) values set before initialization.

    Raises
    ------
    MasterError
        When the file is missing, not an FMI 2.0 or 3.0 co-simulation FMU, has no
        binary for this platform, or a parameter is unknown or has a wrong value.
    """

    def __init__(self, name: str, path: str | Path, parameters: dict | None = None) -> None:
        self.name = name
        self.path = Path(path)
        if not self.path.is_file():
            raise MasterError(f"instance '{name}': FMU file {self.path} not found")
        try:        # sizes and CRCs before anything is extracted or loaded
            members = check_zip(self.path, "FMU", MAX_FMU_BYTES, MAX_ARCHIVE_MEMBERS, test=True)
        except ArchiveError as exc:
            raise MasterError(f"instance '{name}': {exc}") from None
        try:
            self.md = model_description(self.path)      # a sweep's worker parses it once per FMU content
        except Exception as exc:
            raise MasterError(f"instance '{name}': cannot read {self.path}: {exc}") from None
        if self.md.fmiVersion not in ("2.0", "3.0") or self.md.coSimulation is None:
            raise MasterError(f"instance '{name}': {self.path} is not an FMI 2.0 or 3.0 co-simulation FMU "
                              f"(fmiVersion {self.md.fmiVersion!r}"
                              f"{', no CoSimulation' if self.md.coSimulation is None else ''})")
        self.fmi_version = 3 if self.md.fmiVersion == "3.0" else 2
        """2 or 3: which C interface runs it (:mod:`weldcosim.running`, :mod:`weldcosim.running3`)."""
        platform = fmpy.platform_tuple if self.fmi_version == 3 else fmpy.platform
        binary = f"binaries/{platform}/{self.md.coSimulation.modelIdentifier}{fmpy.sharedLibraryExtension}"
        if binary not in members:
            raise MasterError(f"instance '{name}': {self.path} has no binary for this platform ({binary})")
        try:
            slave = _slave_module_problem(self.path, members)
        except ZIP_ERRORS as exc:
            slave = f"cannot read resources/slavemodule.txt ({type(exc).__name__}: {exc})"
        if slave:
            raise MasterError(f"instance '{name}': {self.path}: {slave}")
        self.variables = {v.name: v for v in self.md.modelVariables}
        if self.fmi_version == 3:        # one set of type names for the contract checks and the master
            for v in self.md.modelVariables:
                v.type = CONTRACT_TYPES.get(v.type, v.type)
        self.parameters: dict[str, object] = {}
        for k, v in (parameters or {}).items():
            self.set_parameter(k, v)
        # direct feedthrough: for each output, the inputs it depends on
        self.feedthrough: dict[str, set[str]] = {}
        for unknown in self.md.outputs:
            deps = unknown.dependencies
            if deps is None:         # no attribute: depends on every input
                deps = [v for v in self.md.modelVariables if v.causality == "input"]
            self.feedthrough[unknown.variable.name] = {d.name for d in deps if d.causality == "input"}
        self.feedthrough_inputs = set().union(*self.feedthrough.values()) if self.feedthrough else set()

    def variable(self, name: str, causality: tuple[str, ...] | None = None) -> ScalarVariable:
        """The model variable ``name``, checked to have one of ``causality``.

        Parameters
        ----------
        name : str
            Variable name.
        causality : tuple of str, optional
            Accepted causalities (``("output",)``); any when omitted.

        Returns
        -------
        fmpy.model_description.ScalarVariable

        Raises
        ------
        MasterError
            When there is no such variable (suggesting the nearest name) or
            its causality is not one of ``causality``.
        """
        v = self.variables.get(name)
        if v is None:
            raise MasterError(f"instance '{self.name}' ({self.path.name}) has no variable '{name}'"
                              f"{_suggest(name, self.variables)}")
        if causality and v.causality not in causality:
            article = "an" if v.causality[0] in "aeiou" else "a"
            raise MasterError(f"{self.name}.{name} is {article} {v.causality}, expected {' or '.join(causality)}")
        return v

    def set_parameter(self, name: str, value: object) -> None:
        """Set a parameter or input start value (checked by :func:`~weldcosim.fmitypes.check_value`).

        Parameters
        ----------
        name : str
            A parameter or input of the FMU.
        value : float, int, bool or str
            Of the variable's FMI type.

        Raises
        ------
        MasterError
            When the variable is not a parameter or input, or the value does not fit its type.
        """
        v = self.variable(name, ("parameter", "input"))
        try:
            self.parameters[name] = check_value(v.type, value, unit_of(v))
        except ValueError as exc:
            raise MasterError(f"{self.name}.{name}: {exc}") from None


@dataclass
class System:
    """FMU instances and the connections between them.

    Attributes
    ----------
    instances : dict of str to Instance
        By name, in declaration order.
    connections : list of Connection
    """
    instances: dict[str, Instance] = field(default_factory=dict)
    connections: list[Connection] = field(default_factory=list)

    def add(self, name: str, path: str | Path, parameters: dict | None = None) -> Instance:
        """Add an FMU as instance ``name``; returns the :class:`Instance`.

        Parameters
        ----------
        name : str
            Instance name, unique in the system.
        path : str or Path
            The ``.fmu`` file.
        parameters : dict, optional
            Parameter values.

        Returns
        -------
        Instance

        Raises
        ------
        MasterError
            When the name is taken or the FMU cannot be used (see :class:`Instance`).
        """
        if name in self.instances:
            raise MasterError(f"instance '{name}' is defined twice")
        self.instances[name] = Instance(name, path, parameters)
        return self.instances[name]

    def instance(self, name: str) -> Instance:
        """The instance ``name`` (an error suggests the nearest name).

        Parameters
        ----------
        name : str
            Instance name.

        Returns
        -------
        Instance

        Raises
        ------
        MasterError
            When there is no such instance.
        """
        if name not in self.instances:
            raise MasterError(f"no instance '{name}'{_suggest(name, self.instances)}; "
                              f"instances: {', '.join(self.instances)}")
        return self.instances[name]

    def connect(self, src: str, dst: str, delayed: bool = False) -> None:
        """Connect output ``'inst.var'`` to input ``'inst.var'``; replaces an earlier connection to dst.

        Parameters
        ----------
        src : str
            ``'<instance>.<output>'``.
        dst : str
            ``'<instance>.<input>'``.
        delayed : bool
            The input reads the previous macro step's value.

        Raises
        ------
        MasterError
            When a variable is missing or has the wrong causality, or the types or units differ.
        """
        s_inst, s_var = split_ref(src)
        d_inst, d_var = split_ref(dst)
        sv = self.instance(s_inst).variable(s_var, ("output",))
        dv = self.instance(d_inst).variable(d_var, ("input",))
        if sv.type != dv.type:
            raise MasterError(f"cannot connect {src} ({sv.type}) to {dst} ({dv.type})")
        su, du = unit_of(sv), unit_of(dv)
        if su != du and su and du:
            raise MasterError(f"cannot connect {src} [{su}] to {dst} [{du}]: units differ")
        self.disconnect(dst)
        self.connections.append(Connection(s_inst, s_var, d_inst, d_var, delayed))

    def disconnect(self, dst: str) -> None:
        """Remove the connection into input ``'inst.var'`` (if any).

        Parameters
        ----------
        dst : str
            ``'<instance>.<input>'``.
        """
        d_inst, d_var = split_ref(dst)
        self.connections = [c for c in self.connections if (c.dst, c.dst_var) != (d_inst, d_var)]

    def order(self) -> list[str]:
        """Gauss-Seidel order of the instances (raises MasterError on an algebraic loop).

        An FMU steps after the FMUs that drive its direct-feedthrough inputs
        through connections that are not delayed; FMUs whose outputs depend on
        no input come first, ties in declaration order.

        Returns
        -------
        list of str
            Instance names in step order.

        Raises
        ------
        MasterError
            On an algebraic loop, naming one cycle of connections.
        """
        edges: dict[str, list] = {n: [] for n in self.instances}          # src -> [(dst, connection)]
        indeg = {n: 0 for n in self.instances}
        for c in self.connections:
            if not c.delayed and c.dst_var in self.instances[c.dst].feedthrough_inputs:
                edges[c.src].append((c.dst, c))
                indeg[c.dst] += 1
        names = list(self.instances)
        rank = {n: (bool(self.instances[n].feedthrough_inputs), i) for i, n in enumerate(names)}
        ready = sorted((n for n in names if indeg[n] == 0), key=rank.__getitem__)
        order = []
        while ready:
            n = ready.pop(0)
            order.append(n)
            for d, _ in edges[n]:
                indeg[d] -= 1
                if indeg[d] == 0:
                    ready.append(d)
            ready.sort(key=rank.__getitem__)
        if len(order) < len(names):
            raise MasterError("algebraic loop: " + self._cycle(edges, set(names) - set(order)) +
                              "; declare one of these connections delayed")
        return order

    @staticmethod
    def _cycle(edges: dict, nodes: set) -> str:
        """One cycle among ``nodes`` (those Kahn's algorithm could not order), as text."""
        # nodes left over either lie on a cycle or downstream of one: follow edges from
        # each until a node on the current path repeats
        for start in sorted(nodes):
            path: list[Connection] = []
            on_path: dict[str, int] = {}
            stack = [(start, iter([(d, c) for d, c in edges[start] if d in nodes]))]
            on_path[start] = 0
            while stack:
                n, it = stack[-1]
                nxt = next(it, None)
                if nxt is None:
                    stack.pop()
                    on_path.pop(n, None)
                    if path:
                        path.pop()
                    continue
                d, c = nxt
                if d in on_path:
                    cyc = path[on_path[d]:] + [c]
                    return " -> ".join(f"{x.src}.{x.src_var} => {x.dst}.{x.dst_var}" for x in cyc)
                on_path[d] = len(path) + 1
                path.append(c)
                stack.append((d, iter([(e, k) for e, k in edges[d] if e in nodes])))
        return ", ".join(sorted(nodes))
