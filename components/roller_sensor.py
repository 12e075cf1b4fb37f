"""Sensor FMU, the paper's two-roller, two-potentiometer sensor (eq. 26 corrected, docs/model.md §3.2).

A shipped replacement of the role ``sensor`` (model name RollerSensor).  The
reference point R runs along the seam as in the built-in sensor; e_2 and e_3
come from the potentiometers (noise, quantization, measuring range), e_1
from the weld schedule, which the rollers cannot sense.
"""
import math

from weldcosim.fmu import Component, Variable
from weldcosim.laws import parameters, roller, tracking
from weldcosim.laws.timing import retuned, sensed


def _par(name, unit, description, start, type="Real"):
    return Variable(name, "parameter", type, unit, description, start)


class RollerSensor(Component):
    role = "sensor"
    own_parameters = (
        _par("r_s", "m", "Roller radius (Table 2)", 0.025),
        _par("l_s", "m", "Length from joint 3 to the roller's quarter point at zero error (a choice)", 0.1),
        _par("l_stroke", "m", "Measuring range of the length potentiometer: |l - l_s| beyond it loses the seam",
             0.02),
        _par("alpha_range", "rad", "Measuring range of the angle potentiometer around pi/2", math.radians(45.0)),
        _par("sigma_l", "m", "Standard deviation of the length potentiometer's noise", 2e-5),
        _par("sigma_alpha", "rad", "Standard deviation of the angle potentiometer's noise", 5e-4),
        _par("q_l", "m", "Resolution of the length potentiometer (0: none)", 1e-5),
        _par("q_alpha", "rad", "Resolution of the angle potentiometer (0: none)", math.radians(0.02)),
        _par("seed", None, "Seed of the noise (the noise is a function of seed and time only)", 1, "Integer"),
    )
    check_parameters = staticmethod(parameters.check_roller_sensor)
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
        self.e_1, e_2, e_3 = tracking.errors(self.x_R, self.y_R, self.phi_R, self.x_E, self.y_E, self.phi_E)
        self.e_2, self.e_3, self._l, self._alpha = roller.measure(e_2, e_3, t, self.params)

    def check_step(self, t):
        if abs(self._l - self.l_s) > self.l_stroke or abs(self._alpha - 0.5 * math.pi) > self.alpha_range:
            self.stop(f"seam lost: the potentiometers read l = {1e3 * self._l:.2f} mm, alpha = "
                      f"{math.degrees(self._alpha):.2f} deg, beyond their range (l_s ± l_stroke = "
                      f"{1e3 * self.l_s:g} ± {1e3 * self.l_stroke:g} mm, "
                      f"90 ± {math.degrees(self.alpha_range):g} deg)")
        if math.hypot(self.e_1, self.e_2) > self.range_max:
            self.stop(f"seam lost: the torch is {1e3 * math.hypot(self.e_1, self.e_2):.1f} mm from the "
                      f"reference point, beyond range_max = {1e3 * self.range_max:g} mm")
