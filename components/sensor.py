"""Sensor FMU: the reference point R on the seam and the tracking errors (eq. 8)."""
import math

from weldcosim.fmu import Component
from weldcosim.laws import tracking
from weldcosim.laws.timing import retuned, sensed


class Sensor(Component):
    role = "sensor"
    # (v_weld, time shift): the time law in use, re-anchored when v_weld changes (docs/model.md §7.2)
    states = extra_state = ("_anchor",)

    def initialize(self):
        self._anchor = (self.v_weld, 0.0)

    def retune(self, t):
        self._anchor = retuned(self.derived["seam"], self.s_0, self.omega_dwell, self.dwell_settle,
                               self._anchor, self.v_weld, t)

    def compute_outputs(self, t):
        (self.x_R, self.y_R, self.phi_R, self.s_R, self.v_R, self.omega_R, self.seam_end, self.sigma_R,
         self.dsigma_R) = sensed(self.derived["seam"], self.s_0, self.v_weld, t + self._anchor[1], self.omega_dwell,
                                 self.dwell_settle)
        self.e_1, self.e_2, self.e_3 = tracking.errors(self.x_R, self.y_R, self.phi_R,
                                                       self.x_E, self.y_E, self.phi_E)

    def check_step(self, t):
        if math.hypot(self.e_1, self.e_2) > self.range_max:
            self.stop(f"seam lost: the torch is {1e3 * math.hypot(self.e_1, self.e_2):.1f} mm from the "
                      f"reference point, beyond the measuring range range_max = {1e3 * self.range_max:g} mm")

