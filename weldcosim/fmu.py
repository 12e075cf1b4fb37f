"""The kit for component FMUs: the FMI glue of every built-in and replacement FMU.

A component subclasses :class:`Component`, names its ``role`` in the
contract, and implements ``compute_outputs`` (the equations) and, if it has
states, ``initialize`` and ``advance``.  Everything FMI comes from the role's
contract and lives here and in :mod:`weldcosim.fmucore` (what does not depend
on the FMI version): variables with units and descriptions, Boolean outputs
with discrete variability, the exact output->input dependencies and
InitialUnknowns, lazily evaluated and cached outputs, input checks, complete
FMU state, parameter checks, logging.  This module is the FMI 2.0 glue
(pythonfmu); :mod:`weldcosim.fmu3` is the FMI 3.0 one (pythonfmu3), which the
builder puts in this module's place for ``--fmi 3``.  A third party writes such a subclass
in a file of their own and builds it with ``weldcosim build-component``
(``weldcosim new-component ROLE DIR`` writes a template); how, and the
timing each role's outputs must follow: ``docs/replacing.md``.

A component module imports it as ``from weldcosim.fmu import Component``.
The FMU builder copies this file, ``fmucore.py``, ``contract.py`` and ``laws/`` into each
FMU's own package, so their imports of each other stay relative
(``from .contract import ...``, ``from .laws import ...``).
"""
from __future__ import annotations

from xml.etree.ElementTree import Element, SubElement

from pythonfmu import Fmi2Slave, Fmi2Causality, Fmi2Variability, Fmi2Initial
from pythonfmu.enums import Fmi2Status
from pythonfmu import Real, Integer, Boolean, String
from pythonfmu.default_experiment import DefaultExperiment

from .contract import UNITS, Variable
from .fmucore import ComponentCore, TrackingCore

__all__ = ["Component", "TrackingController", "Variable"]

_TYPES = {"Real": Real, "Integer": Integer, "Boolean": Boolean, "String": String}


class Component(ComponentCore, Fmi2Slave):
    """Base class of the component FMUs: the built-in ones and yours (docs/replacing.md).

    A subclass sets :attr:`role` and implements :meth:`compute_outputs`; its
    variables, units, ModelStructure (the contract's exact dependencies and
    InitialUnknowns), Boolean variability, FMU state and parameter check all
    come from the role's contract.  Build it with ``weldcosim build-component``.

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
        Passed to :class:`pythonfmu.Fmi2Slave` (``instance_name``,
        ``resources``, ``visible``, ``logger``, ...).
    """

    default_experiment = DefaultExperiment(start_time=0.0, stop_time=140.0, step_size=0.01)
    author = "weldcosim"
    license = "MIT"
    _STATUS = {"error": Fmi2Status.error, "discard": Fmi2Status.discard, "warning": Fmi2Status.warning, "ok": Fmi2Status.ok}
    _PLATFORM = "linux64"

    # --- variables -------------------------------------------------------------
    def _variable(self, v):
        name = v.name
        kind = _TYPES[v.type]
        discrete = v.type != "Real"
        if v.causality == "parameter":
            tunable = v.variability == "tunable"
            extra = dict(causality=Fmi2Causality.parameter,
                         variability=Fmi2Variability.tunable if tunable else Fmi2Variability.fixed,
                         initial=Fmi2Initial.exact, setter=self._param_setter(name))
        elif v.causality == "input":
            extra = dict(causality=Fmi2Causality.input,
                         variability=Fmi2Variability.discrete if discrete else Fmi2Variability.continuous,
                         setter=self._input_setter(name))
        else:
            extra = dict(causality=Fmi2Causality.output,
                         variability=Fmi2Variability.discrete if discrete else Fmi2Variability.continuous,
                         initial=Fmi2Initial.calculated, getter=self._output_getter(name),
                         setter=lambda value: setattr(self, name, value))
        return kind(name, description=v.description, **extra)

    # --- model description --------------------------------------------------------
    def to_xml(self, model_options: dict = dict()) -> Element:
        """The modelDescription.xml: pythonfmu's, with units, capabilities and the contract's ModelStructure.

        Parameters
        ----------
        model_options : dict
            pythonfmu's model options (capability flags), overridden by this
            FMU's capabilities.

        Returns
        -------
        xml.etree.ElementTree.Element
            The ``fmiModelDescription`` root.
        """
        options = dict(model_options)
        options.update(needsExecutionTool=False, canHandleVariableCommunicationStepSize=True,
                       canGetAndSetFMUstate=True, canSerializeFMUstate=True)
        root = super().to_xml(options)
        cs = root.find("CoSimulation")
        for key, value in options.items():
            cs.set(key, str(value).lower())
        # UnitDefinitions must come before LogCategories (FMI 2.0 schema order)
        units = Element("UnitDefinitions")
        for uname, exps in UNITS.items():
            u = SubElement(units, "Unit", name=uname)
            SubElement(u, "BaseUnit", {k: str(e) for k, e in exps.items()})
        root.insert(list(root).index(cs) + 1, units)
        index = {}
        for i, sv in enumerate(root.find("ModelVariables"), start=1):
            v = self._by_name[sv.get("name")]
            index[v.name] = i
            if v.unit is not None:
                sv.find("Real").set("unit", v.unit)
        structure = root.find("ModelStructure")
        for child in list(structure):
            structure.remove(child)
        outputs = self.spec.by_causality("output")
        params = [index[v.name] for v in self.fmi_variables if v.causality == "parameter"]
        if outputs:
            node = SubElement(structure, "Outputs")
            for v in outputs:
                deps = [index[d] for d in v.depends]
                SubElement(node, "Unknown", index=str(index[v.name]), dependencies=" ".join(map(str, deps)),
                           dependenciesKind=" ".join("dependent" for _ in deps))
            node = SubElement(structure, "InitialUnknowns")
            for v in outputs:
                initial = v.depends if v.initial_depends is None else v.initial_depends
                deps = sorted([index[d] for d in initial] + params)
                SubElement(node, "Unknown", index=str(index[v.name]), dependencies=" ".join(map(str, deps)),
                           dependenciesKind=" ".join("dependent" for _ in deps))
        return root


class TrackingController(TrackingCore, Component):
    """Base of the manipulator controllers (:class:`weldcosim.fmucore.TrackingCore`): a subclass
    implements ``law``, ``twist`` and ``rate_bound`` and sets ``role = "manipulator_controller"``."""
