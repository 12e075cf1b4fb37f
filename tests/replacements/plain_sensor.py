"""A sensor FMU written with plain pythonfmu, without weldcosim (docs/replacing.md, "Without the kit").

A straight seam from (x0, y0) along phi0; R moves at v_weld.  pythonfmu
writes no units, no dependencies and no InitialUnknowns, so ``to_xml`` adds
them; the Boolean output is declared discrete; outputs are computed when
read, cached until an input or the time changes.
"""
import math
from xml.etree.ElementTree import SubElement, Element

from pythonfmu import Boolean, Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Real

UNITS = {"m": {"m": 1}, "rad": {"rad": 1}, "m/s": {"m": 1, "s": -1}, "rad/s": {"rad": 1, "s": -1}}
INPUTS = {"x_E": "m", "y_E": "m", "phi_E": "rad"}
OUTPUTS = {"e_1": "m", "e_2": "m", "e_3": "rad", "v_R": "m/s", "omega_R": "rad/s", "x_R": "m", "y_R": "m",
           "phi_R": "rad", "s_R": "m", "sigma_R": "m", "dsigma_R": "m/s"}
PARAMETERS = {"v_weld": ("m/s", 0.0075), "s_0": ("m", 0.0), "x0": ("m", 0.28), "y0": ("m", 0.40),
              "phi0": ("rad", 0.0)}
# the sensor role's dependencies (docs/interfaces.md): e_1, e_2 on the pose, e_3 on phi_E only
DEPENDS = {"e_1": ("x_E", "y_E", "phi_E"), "e_2": ("x_E", "y_E", "phi_E"), "e_3": ("phi_E",)}


class PlainSensor(Fmi2Slave):
    description = "Straight-seam sensor written with plain pythonfmu"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.time, self._key, self.seam_end = 0.0, None, False
        for name in INPUTS:
            setattr(self, name, 0.0)
            self.register_variable(Real(name, causality=Fmi2Causality.input, variability=Fmi2Variability.continuous,
                                        description=f"Torch pose {name}"))
        for name in OUTPUTS:
            setattr(self, name, 0.0)
            self.register_variable(Real(name, causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                                        initial=Fmi2Initial.calculated, description=f"Sensor output {name}",
                                        getter=self._getter(name)))
        self.register_variable(Boolean("seam_end", causality=Fmi2Causality.output, initial=Fmi2Initial.calculated,
                                       variability=Fmi2Variability.discrete, description="Never: the seam is endless",
                                       getter=self._getter("seam_end")))
        for name, (_, start) in PARAMETERS.items():
            setattr(self, name, start)
            self.register_variable(Real(name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                                        initial=Fmi2Initial.exact, description=f"Parameter {name}"))

    def _getter(self, name):
        def get():
            self._evaluate()
            return getattr(self, name)
        return get

    def _evaluate(self):
        key = (self.time, self.x_E, self.y_E, self.phi_E)
        if key == self._key:        # cached: one evaluation per step, not one per output read
            return
        self._key = key
        self.s_R = self.s_0 + self.v_weld * self.time
        c, s = math.cos(self.phi0), math.sin(self.phi0)
        self.x_R, self.y_R, self.phi_R = self.x0 + self.s_R * c, self.y0 + self.s_R * s, self.phi0
        self.v_R, self.omega_R = self.v_weld, 0.0
        self.sigma_R, self.dsigma_R = self.s_R, self.v_R       # the progress: arc length on a straight
        dx, dy = self.x_R - self.x_E, self.y_R - self.y_E
        ce, se = math.cos(self.phi_E), math.sin(self.phi_E)
        self.e_1, self.e_2 = ce * dx + se * dy, -se * dx + ce * dy
        self.e_3 = math.atan2(math.sin(self.phi_R - self.phi_E), math.cos(self.phi_R - self.phi_E))

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self.time = start_time

    def do_step(self, current_time, step_size):
        self.time = current_time + step_size      # outputs are for the end of the step
        return True

    def to_xml(self, model_options=dict()):
        root = super().to_xml(model_options)
        units = Element("UnitDefinitions")         # before LogCategories (FMI 2.0 schema order)
        for name, exps in UNITS.items():
            SubElement(SubElement(units, "Unit", name=name), "BaseUnit", {k: str(e) for k, e in exps.items()})
        root.insert(list(root).index(root.find("CoSimulation")) + 1, units)
        index, all_units = {}, {**INPUTS, **OUTPUTS, **{k: u for k, (u, _) in PARAMETERS.items()}}
        for i, sv in enumerate(root.find("ModelVariables"), start=1):
            index[sv.get("name")] = i
            if sv.get("name") in all_units:
                sv.find("Real").set("unit", all_units[sv.get("name")])
        structure = root.find("ModelStructure")
        for child in list(structure):
            structure.remove(child)
        outputs, initial = SubElement(structure, "Outputs"), SubElement(structure, "InitialUnknowns")
        params = [index[p] for p in PARAMETERS]
        for name in [*OUTPUTS, "seam_end"]:
            deps = [index[d] for d in DEPENDS.get(name, ())]
            SubElement(outputs, "Unknown", index=str(index[name]), dependencies=" ".join(map(str, deps)),
                       dependenciesKind=" ".join("dependent" for _ in deps))
            deps = sorted(deps + params)
            SubElement(initial, "Unknown", index=str(index[name]), dependencies=" ".join(map(str, deps)),
                       dependenciesKind=" ".join("dependent" for _ in deps))
        return root
