"""Sensor FMU: the reference point R on the seam and the tracking errors (eq. 8)."""
import math

from .fmi import Component
from .laws import tracking
from .laws.seam import Seam, SeamError


class Sensor(Component):
    role = "sensor"

    def configure(self):
        try:
            self._seam = Seam.from_json(self.seam)
        except SeamError as exc:
            self.require("seam", False, f"a valid seam description ({exc})")
        self.require_positive("v_weld", "range_max")
        self.require("s_0", isinstance(self.s_0, float) and 0.0 <= self.s_0 <= self._seam.length,
                     f"an arc length within the seam, 0..{self._seam.length:.6g} m")

    def compute_outputs(self, t):
        seam = self._seam
        s = self.s_0 + self.v_weld * t
        self.seam_end = s >= seam.length
        if self.seam_end:
            s, self.v_R = seam.length, 0.0           # welding stops at the seam end
        else:
            self.v_R = self.v_weld
        self.x_R, self.y_R, self.phi_R, kappa = seam.at(s)
        self.s_R = s
        self.omega_R = self.v_R * kappa
        self.e_1, self.e_2, self.e_3 = tracking.errors(self.x_R, self.y_R, self.phi_R,
                                                       self.x_E, self.y_E, self.phi_E)
        if self._initialized and math.hypot(self.e_1, self.e_2) > self.range_max:
            self.stop(f"seam lost: the torch is {1e3 * math.hypot(self.e_1, self.e_2):.1f} mm from the "
                      f"reference point, beyond the measuring range range_max = {1e3 * self.range_max:g} mm")
