"""A sensor that computes like the built-in one but declares no output->input dependencies (a mistake
check-fmu and run must refuse: the master would step it before the plant, a step late)."""
from weldcosim.fmu import Component
from weldcosim.laws import tracking
from weldcosim.laws.timing import sensed


class NoDepsSensor(Component):
    role = "sensor"

    def compute_outputs(self, t):
        (self.x_R, self.y_R, self.phi_R, self.s_R, self.v_R, self.omega_R, self.seam_end, self.sigma_R,
         self.dsigma_R) = sensed(self.derived["seam"], self.s_0, self.v_weld, t, self.omega_dwell,
                                 self.dwell_settle)
        self.e_1, self.e_2, self.e_3 = tracking.errors(self.x_R, self.y_R, self.phi_R,
                                                       self.x_E, self.y_E, self.phi_E)

    def to_xml(self, model_options=dict()):
        root = super().to_xml(model_options)
        for unknown in root.find("ModelStructure").find("Outputs"):
            unknown.set("dependencies", "")
            unknown.set("dependenciesKind", "")
        return root
