"""Sensor FMU: the reference point R on the seam and the tracking errors (eq. 8)."""
import math

from weldcosim.fmu import Component
from weldcosim.laws import tracking


class Sensor(Component):
    role = "sensor"

    def compute_outputs(self, t):
        (self.x_R, self.y_R, self.phi_R, self.s_R, self.v_R, self.omega_R,
         self.seam_end) = self.derived["seam"].reference(self.s_0, self.v_weld, t, self.omega_dwell,
                                                                        self.dwell_settle)
        self.e_1, self.e_2, self.e_3 = tracking.errors(self.x_R, self.y_R, self.phi_R,
                                                       self.x_E, self.y_E, self.phi_E)

    def check_step(self, t):
        if math.hypot(self.e_1, self.e_2) > self.range_max:
            self.stop(f"seam lost: the torch is {1e3 * math.hypot(self.e_1, self.e_2):.1f} mm from the "
                      f"reference point, beyond the measuring range range_max = {1e3 * self.range_max:g} mm")
