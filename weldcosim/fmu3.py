"""The kit's FMI 3.0 glue: the same components as FMI 3.0 co-simulation FMUs (pythonfmu3).

``weldcosim build --fmi 3`` and ``weldcosim build-component --fmi 3`` put
this module into each FMU's package in the place of :mod:`weldcosim.fmu`,
so a component module's ``from weldcosim.fmu import Component`` gets this
:class:`Component`: the same equations and the same contract
(:mod:`weldcosim.fmucore`, :mod:`weldcosim.contract`), with FMI 3.0's
variable types (Float64, Int32, Boolean, String), its UnitDefinitions, its
ModelStructure (``Output`` and ``InitialUnknown`` with the contract's
dependencies, by value reference) and its capability flags.
"""
from __future__ import annotations

from typing import Any
from xml.etree.ElementTree import Element, SubElement

from pythonfmu3 import Boolean, Fmi3Causality, Fmi3Initial, Fmi3Slave, Fmi3Status, Fmi3Variability
from pythonfmu3 import Float64, Int32, String, Unit
from pythonfmu3.default_experiment import DefaultExperiment

from .contract import UNITS, Variable
from .fmucore import ComponentCore, TrackingCore

__all__ = ["Component", "TrackingController", "Variable", "Fmi3Slave", "FMI3_TYPES"]

FMI3_TYPES = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean", "String": "String"}
"""The FMI 3.0 type of each contract type (the contract names FMI 2.0's)."""
_CLASSES = {"Real": Float64, "Integer": Int32, "Boolean": Boolean, "String": String}


class Component(ComponentCore, Fmi3Slave):
    """Base class of the FMI 3.0 component FMUs: :class:`weldcosim.fmu.Component` for FMI 3.0.

    The same subclass builds as either version; only the glue differs
    (docs/replacing.md).  pythonfmu3 finds the slave class by a base named
    ``Fmi3Slave`` in the slave module's text, so the builder generates that
    module: a subclass of the component's class with ``Fmi3Slave`` among its
    bases (:func:`weldcosim.build.build_component`).

    Parameters
    ----------
    **kwargs
        Passed to :class:`pythonfmu3.Fmi3Slave` (``instance_name``, ``resources``, ``visible``).
    """

    _STATUS = {"error": Fmi3Status.error, "discard": Fmi3Status.discard, "warning": Fmi3Status.warning, "ok": Fmi3Status.ok}
    _PLATFORM = "x86_64-linux"

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        # pythonfmu3 sets these on the instance (None): the model description reads them there
        self.author, self.license = "weldcosim", "MIT"
        self.default_experiment = DefaultExperiment(start_time=0.0, stop_time=140.0, step_size=0.01)
        self.register_units([Unit(name, **exps) for name, exps in UNITS.items()])
        # FMI 3.0 wants exactly one independent variable; read only (restored with the state's _time)
        self.register_variable(Float64("time", causality=Fmi3Causality.independent,
                                       variability=Fmi3Variability.continuous, unit="s",
                                       description="Simulation time", getter=lambda: self._time))

    # --- variables -------------------------------------------------------------
    def _variable(self, v):
        name = v.name
        kind = _CLASSES[v.type]
        unit = {"unit": v.unit} if v.type == "Real" and v.unit is not None else {}
        discrete = v.type != "Real"
        if v.causality == "parameter":
            tunable = v.variability == "tunable"
            extra = dict(causality=Fmi3Causality.parameter,
                         variability=Fmi3Variability.tunable if tunable else Fmi3Variability.fixed,
                         initial=Fmi3Initial.exact, setter=self._param_setter(name))
        elif v.causality == "input":
            extra = dict(causality=Fmi3Causality.input,
                         variability=Fmi3Variability.discrete if discrete else Fmi3Variability.continuous,
                         setter=self._input_setter(name))
        else:
            extra = dict(causality=Fmi3Causality.output,
                         variability=Fmi3Variability.discrete if discrete else Fmi3Variability.continuous,
                         initial=Fmi3Initial.calculated, getter=self._output_getter(name),
                         setter=lambda value: setattr(self, name, value))
        return kind(name, description=v.description, **unit, **extra)

    # --- model description --------------------------------------------------------
    def to_xml(self, model_options: dict = dict()) -> Element:
        """The modelDescription.xml: pythonfmu3's, with capabilities and the contract's ModelStructure.

        Parameters
        ----------
        model_options : dict
            pythonfmu3's model options (capability flags), overridden by this FMU's capabilities.

        Returns
        -------
        xml.etree.ElementTree.Element
            The ``fmiModelDescription`` root (``fmiVersion="3.0"``).
        """
        options = dict(model_options)
        options.update(needsExecutionTool=False, canBeInstantiatedOnlyOncePerProcess=False,
                       canGetAndSetFMUState=True, canSerializeFMUState=True,
                       canHandleVariableCommunicationStepSize=True)
        root = super().to_xml(options)
        cs = root.find("CoSimulation")
        for key, value in options.items():       # pythonfmu3 0.3.4 writes the last common flag for this one
            cs.set(key, str(value).lower())
        vr = {var.name: var.value_reference for var in self.vars.values()}
        structure = root.find("ModelStructure")
        for child in list(structure):
            structure.remove(child)
        outputs = self.spec.by_causality("output")
        params = [vr[v.name] for v in self.fmi_variables if v.causality == "parameter"]
        for v in outputs:
            deps = [vr[d] for d in v.depends]
            SubElement(structure, "Output", valueReference=str(vr[v.name]), dependencies=" ".join(map(str, deps)),
                       dependenciesKind=" ".join("dependent" for _ in deps))
        for v in outputs:
            initial = v.depends if v.initial_depends is None else v.initial_depends
            deps = sorted([vr[d] for d in initial] + params)
            SubElement(structure, "InitialUnknown", valueReference=str(vr[v.name]),
                       dependencies=" ".join(map(str, deps)), dependenciesKind=" ".join("dependent" for _ in deps))
        return root


class TrackingController(TrackingCore, Component):
    """Base of the manipulator controllers (:class:`weldcosim.fmucore.TrackingCore`): a subclass
    implements ``law``, ``twist`` and ``rate_bound`` and sets ``role = "manipulator_controller"``."""
