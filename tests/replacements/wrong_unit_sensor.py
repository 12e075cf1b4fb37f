"""A sensor that declares e_2 in rad (a mistake check-fmu must name)."""
from weldcosim.fmu import Component
from weldcosim.laws import tracking
from weldcosim.laws.timing import sensed


class WrongUnitSensor(Component):
    role = "sensor"

    def compute_outputs(self, t):
        (self.x_R, self.y_R, self.phi_R, self.s_R, self.v_R, self.omega_R, self.seam_end, self.sigma_R,
         self.dsigma_R) = sensed(self.derived["seam"], self.s_0, self.v_weld, t, self.omega_dwell,
                                 self.dwell_settle)
        self.e_1, self.e_2, self.e_3 = tracking.errors(self.x_R, self.y_R, self.phi_R,
                                                       self.x_E, self.y_E, self.phi_E)

    def to_xml(self, model_options=dict()):
        root = super().to_xml(model_options)
        for sv in root.find("ModelVariables"):
            if sv.get("name") == "e_2":
                sv.find("Real").set("unit", "rad")
        return root
