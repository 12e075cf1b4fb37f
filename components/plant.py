"""Plant FMU: the platform (exact unicycle) and the arm (integrated joint rates)."""
import math

from weldcosim.fmu import Component
from weldcosim.laws import arm, platform


class Plant(Component):
    role = "plant"
    states = ("x_P", "y_P", "phi_P", "theta_1", "theta_2", "theta_3", "v_P", "omega_P")

    def initialize(self):
        self.x_P, self.y_P, self.phi_P = self.x_P0, self.y_P0, self.phi_P0
        self.theta_1, self.theta_2, self.theta_3 = self.theta_1_0, self.theta_2_0, self.theta_3_0
        self.v_P = self.omega_P = 0.0

    def advance(self, t, h):
        # inputs are held over the step, so both integrations are exact
        self.v_P, self.omega_P = platform.twist(self.omega_rW, self.omega_lW, self.b, self.r)
        self.x_P, self.y_P, self.phi_P = platform.unicycle_step(
            self.x_P, self.y_P, self.phi_P, self.v_P, self.omega_P, h)
        self.theta_1 += self.dtheta_1 * h
        self.theta_2 += self.dtheta_2 * h
        self.theta_3 += self.dtheta_3 * h

    def check_step(self, t):
        # every step: compare first, build names and messages only for a joint past its limit
        if (self.theta_1_min <= self.theta_1 <= self.theta_1_max and self.theta_2_min <= self.theta_2 <= self.theta_2_max
                and self.theta_3_min <= self.theta_3 <= self.theta_3_max):
            return
        for i in (1, 2, 3):
            th, lo, hi = (getattr(self, f"theta_{i}{k}") for k in ("", "_min", "_max"))
            if not lo <= th <= hi:
                self.stop(f"joint {i} limit: theta_{i} = {math.degrees(th):.2f} deg is outside "
                          f"[{math.degrees(lo):.1f}, {math.degrees(hi):.1f}] deg (theta_{i}_min, theta_{i}_max)")
                return

    def compute_outputs(self, t):
        self.x_E, self.y_E, self.phi_E = arm.world_torch(self.x_P, self.y_P, self.phi_P, self.theta_1,
                                                         self.theta_2, self.theta_3, self.l_1, self.l_2, self.l_3)
        self.det_J = arm.det_jacobian(self.theta_2, self.l_1, self.l_2)
