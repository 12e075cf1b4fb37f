"""Components and wiring: which FMU plays each role, its parameters, the connections.

The contract (``weldcosim/contract.py``) says what each role has and which
parameters the scenario derives from its own tables (``Variable.source``);
this module routes the scenario's values into the FMUs, checks a
replacement FMU against its role, and builds the connected
:class:`~weldcosim.system.System`.
"""
from __future__ import annotations

import importlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable

from .. import contract
from ..build import component_info, fmu_path, validate
from ..fmitypes import check_value
from ..laws.parameters import ParameterError
from ..paths import COMPONENTS_DIR
from ..system import Instance, MasterError, System, unit_of
from .case2_check import checked_placement_refusal
from .errors import ScenarioError, suggestion

if TYPE_CHECKING:
    from .loading import Scenario

__all__ = ["Component", "contract_problems", "check_contract", "role_parameters", "check_parameters", "build_system"]


@dataclass
class Component:
    """The FMU that plays ``role``: a shipped one (``fmu`` None) or a replacement file.

    Attributes
    ----------
    role : str
        A role of the contract.
    fmu : Path or None
        A replacement FMU file; None for a shipped component.
    parameters : dict
        The component's own parameter values from the scenario.
    component : str or None
        The shipped component (``components/<component>.py``) when ``fmu`` is None:
        the role's built-in one (None, or the role's name) or a shipped
        replacement (``"kanayama_controller"``).
    """
    role: str
    fmu: Path | None            # None: a shipped component, built into the FMU directory
    parameters: dict = field(default_factory=dict)
    component: str | None = None

    @property
    def builtin(self) -> bool:
        """Whether the role's own built-in FMU plays it (the contract's parameters apply).

        Returns
        -------
        bool
        """
        return self.fmu is None and self.component in (None, self.role)

    @property
    def shipped(self) -> str | None:
        """The shipped component to build, or None for a replacement file.

        Returns
        -------
        str or None
        """
        return None if self.fmu is not None else (self.component or self.role)


def _a(word):
    return f"{'an' if word[0] in 'aeiou' else 'a'} {word}"


def contract_problems(inst: Instance, role: str) -> tuple[list[str], list[str]]:
    """What keeps FMU instance ``inst`` from playing ``role``, and what is suspicious.

    Errors: a contract input or output missing or with another causality,
    type or unit; an output that does not declare a direct dependency the
    role's contract has (the master would order the loop as if there were
    none, and the output would read values one step old); what ``fmpy
    validate`` finds (e.g. no InitialUnknowns).  Warnings: an output that
    declares dependencies the contract does not have (the order stays
    right, but it may close an algebraic loop).  Parameters are optional for
    a replacement.  ``weldcosim validate``, ``run`` and ``check-fmu`` all
    apply these checks.

    Parameters
    ----------
    inst : Instance
        The loaded FMU.
    role : str
        A role of the contract.

    Returns
    -------
    (errors, warnings) : tuple of list of str
        Each names the variable.
    """
    spec = contract.ROLES[role]
    errors, warnings = [], []
    for v in spec.variables:
        if v.causality == "parameter":
            continue
        got = inst.variables.get(v.name)
        if got is None:
            errors.append(f"missing {v.causality} {v.name} [{v.unit or '-'}]")
        elif got.causality != v.causality:
            errors.append(f"{v.name} is {_a(got.causality)}, the contract needs {_a(v.causality)}")
        elif got.type != v.type:
            errors.append(f"{v.name} is {got.type}, the contract needs {v.type}")
        elif unit_of(got) != v.unit:
            errors.append(f"{v.name} has unit {unit_of(got)!r}, the contract needs {v.unit!r}")
        elif v.causality == "output":
            declared = inst.feedthrough.get(v.name)
            if declared is None:
                errors.append(f"output {v.name} is not listed in ModelStructure/Outputs")
                continue
            missing = [d for d in v.depends if d not in declared]
            extra = sorted(declared - set(v.depends))
            if missing:
                errors.append(f"output {v.name} does not declare its dependency on input(s) {', '.join(missing)} "
                              f"(ModelStructure/Outputs): the master would step it before they are set, so it "
                              f"would read values one step old")
            if extra:
                warnings.append(f"output {v.name} declares dependencies on {', '.join(extra)}, which the contract "
                                f"does not have (an extra ordering constraint; it may close an algebraic loop)")
    errors += [f"fmpy validate: {p}" for p in validate(inst.path)]
    return errors, warnings


def check_contract(inst: Instance, role: str, where: str | Path = "") -> list[str]:
    """Check that FMU instance ``inst`` can play ``role`` (:func:`contract_problems`).

    Parameters
    ----------
    inst : Instance
        The loaded FMU.
    role : str
        A role of the contract.
    where : str or Path
        The scenario file, for the message.

    Returns
    -------
    list of str
        The warnings.

    Raises
    ------
    MasterError
        Listing every error.
    """
    errors, warnings = contract_problems(inst, role)
    if errors:
        raise MasterError(f"{inst.path} cannot play the role '{role}' (see docs/interfaces.md, docs/replacing.md): "
                          + "; ".join(errors))
    return warnings


def role_parameters(sc: "Scenario", role: str, declared: set[str] | None = None) -> dict:
    """FMU parameters of ``role``: those derived from the scenario's tables, then its own.

    Parameters
    ----------
    sc : Scenario
        The scenario.
    role : str
        A role of the contract.
    declared : set of str, optional
        The parameter names a replacement FMU has: derived parameters it
        lacks are left out (the scenario's own are always passed, and must exist).
        Default: the contract's parameters of the role.

    Returns
    -------
    dict
        Parameter name -> value.
    """
    names = declared if declared is not None else {v.name for v in contract.ROLES[role].by_causality("parameter")}
    values = sc.derived_values()
    p = {name: values[source] for name, source in contract.DERIVED_SOURCES.items() if name in names}
    p.update(sc.components[role].parameters)
    return p


def check_parameters(sc: "Scenario") -> None:
    """Check every component's own parameters before any FMU runs.

    No component sets a parameter the scenario derives ([seam], [weld],
    [start], [robot]); a shipped FMU's parameters exist, have the FMI type
    of the contract (:func:`~weldcosim.fmitypes.check_value`) and pass the
    role's own check (``Role.check``, the one the FMU applies); a shipped
    replacement's are checked the same way against its own parameters and check.

    Parameters
    ----------
    sc : Scenario
        The assembled scenario.

    Raises
    ------
    ScenarioError
        Naming the component, the parameter and what is wrong.
    """
    for role, comp in sc.components.items():
        for k in comp.parameters:
            if k in contract.DERIVED_SOURCES:
                table = contract.DERIVED_SOURCES[k].split(".")[0]
                raise ScenarioError(f"{sc.label}: components.{role}.parameters.{k}: set by the scenario's "
                                    f"[{table}] table (for every FMU that has it); change it there")
        if comp.shipped:
            _check_shipped(sc, role)


def _shipped_parameters(component: str, role: str) -> tuple[dict, Callable[[dict], Any]]:
    """A shipped component's parameters (Variable by name) and its parameter check."""
    spec = contract.ROLES[role]
    params = {v.name: v for v in spec.by_causality("parameter")}
    check = spec.check
    if component != role:         # a shipped replacement: its own parameters and check (components/<name>.py)
        cls_name, _ = component_info(COMPONENTS_DIR / f"{component}.py")
        cls = getattr(importlib.import_module(f"weldcosim.components.{component}"), cls_name)
        params.update({v.name: v for v in cls.own_parameters if v.causality == "parameter"})
        check = cls.check_parameters or check
    return params, check


def _check_shipped(sc: "Scenario", role: str) -> None:
    params, check = _shipped_parameters(sc.components[role].shipped, role)
    names = list(params)
    own = sc.components[role].parameters
    for k, v in own.items():
        key = f"components.{role}.parameters.{k}"
        if k not in names:
            hint = suggestion(k, names) or f"; parameters: {', '.join(names)}"
            raise ScenarioError(f"{sc.label}: {key}: unknown parameter{hint}")
        want = params[k]
        try:
            check_value(want.type, v, want.unit)
        except ValueError as exc:
            raise ScenarioError(f"{sc.label}: {key}: {exc}") from None
    try:
        check({**{n: v.start for n, v in params.items()}, **role_parameters(sc, role, set(names))})
    except ParameterError as exc:
        if exc.name in own:
            where = f"components.{role}.parameters.{exc.name}"
        elif exc.name in contract.DERIVED_SOURCES:
            where = f"the {role}'s parameter {exc.name} (derived from [seam], [weld], [start] or [robot])"
        else:
            where = f"components.{role}.parameters.{exc.name} (not set: its default)"
        # a placement refusal's suggestion is kept only where the run it suggests is predicted to pass (§6.9)
        msg = checked_placement_refusal(sc, exc) if role == "platform_controller" else str(exc)
        raise ScenarioError(f"{sc.label}: {where}: {msg}") from None


def build_system(sc: "Scenario", fmu_dir: str | Path | None = None) -> System:
    """The connected :class:`~weldcosim.system.System` of scenario ``sc``.

    Parameters
    ----------
    sc : Scenario
        The scenario.
    fmu_dir : str or Path, optional
        Where the built-in FMUs are (default: :func:`weldcosim.paths.default_fmu_dir`).

    Returns
    -------
    System

    Raises
    ------
    ScenarioError
        When an FMU cannot be loaded or cannot play its role, a parameter
        cannot be set, a connection is wrong (or closes an algebraic loop),
        or a recorded output does not exist.
    """
    system = System()
    for role, comp in sc.components.items():
        path = comp.fmu or fmu_path(comp.shipped, fmu_dir)
        try:
            inst = system.add(role, path)
            declared = None
            if not comp.builtin:
                check_contract(inst, role, sc.path)
                declared = {n for n, v in inst.variables.items() if v.causality == "parameter"}
            for k, v in role_parameters(sc, role, declared).items():
                if declared is not None and k not in declared and k in comp.parameters:
                    raise ScenarioError(
                        f"{sc.label}: components.{role}.parameters.{k}: {path.name} has no parameter '{k}', "
                        f"which the scenario sets; remove the key from the scenario, or for one run with "
                        f"--set components.{role}.parameters.{k}= (an empty value removes a key)")
                inst.set_parameter(k, v)
        except MasterError as exc:
            raise ScenarioError(f"{sc.label}: components.{role}: {exc}") from None
    try:
        for a, av, b, bv, delayed in contract.DEFAULT_CONNECTIONS:
            system.connect(f"{a}.{av}", f"{b}.{bv}", delayed)
        for src, dst, delayed in sc.connections:
            system.connect(src, dst, delayed)
        system.order()
    except MasterError as exc:
        raise ScenarioError(f"{sc.label}: connections: {exc}") from None
    for ref in sc.outputs or []:
        try:
            inst_name, var = ref.split(".", 1)
            system.instance(inst_name).variable(var, ("output",))
        except (ValueError, MasterError) as exc:
            raise ScenarioError(f"{sc.label}: run.outputs: '{ref}': "
                                f"{exc if isinstance(exc, MasterError) else 'expected instance.variable'}") from None
    return system
