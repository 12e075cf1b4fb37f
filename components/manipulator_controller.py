"""Manipulator controller FMU: tracking law (13, 14) and joint rates (17, 18)."""
from pythonfmu.enums import Fmi2Status

from weldcosim.fmu import TrackingController
from weldcosim.laws import tracking


class ManipulatorController(TrackingController):
    role = "manipulator_controller"
    # the held step's memory and the mapping to the law: TrackingController (weldcosim/fmu.py)
    def twist(self, v_R, omega_R):
        return tracking.torch_law(v_R, omega_R, self.k_1, self.k_3)

    def rate_bound(self):
        return max(self.k_1, self.k_3)

    def law(self, e, theta, hold, start):
        return tracking.manipulator_law(*e, self.v_R, self.omega_R, *theta, self.v_P, self.omega_P,
                                        self.k_1, self.k_3, self.l_1, self.l_2, self.l_3,
                                        self.det_J_min, self.lambda_max, hold, self.step_exact, start)

    def damped_message(self, t, damped):
        if damped:
            return (f"t = {t:g} s: |det J| < det_J_min = {self.det_J_min:g} m2 "
                    f"(theta_2 = {self.theta_2:.4f} rad): near the singularity, using damped least squares",
                    Fmi2Status.warning)
        return f"t = {t:g} s: left the singularity region", Fmi2Status.ok
