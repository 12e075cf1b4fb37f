"""Manipulator controller FMU: tracking law (13, 14) and joint rates (17, 18)."""
from pythonfmu.enums import Fmi2Status

from weldcosim.fmu import Component
from weldcosim.laws import tracking


class ManipulatorController(Component):
    role = "manipulator_controller"
    extra_state = states = ("_damped", "_hold", "_past", "_last_plan", "_out")
    _damped = False            # inside the damped least-squares region
    _hold = 0.0                # s: the last step, taken as the next hold (docs/model.md §8.7); 0: none yet
    _past = ()                 # the last two steps' (joint rates, platform twist), newest first (§8.9)
    _last_plan = None          # (errors, v_R, omega_R, hold) the rates held over the last step were planned with
    _out = None                # the last doStep's (joint rates, platform twist they were for, plan); None: the start's
    # scratch of the latest compute_outputs (not states: taken into _out at the end of each doStep)
    _fed = (0.0, 0.0)
    _plan = None

    def advance(self, t, h):
        self._hold = h
        # what was held over this step: the last doStep's outputs, whatever a host recomputed since
        rates, fed, plan = self._out or ((self.dtheta_1, self.dtheta_2, self.dtheta_3), self._fed, self._plan)
        self._past = ((tuple(rates), tuple(fed)),) + tuple(self._past[:1])
        self._last_plan = plan

    def check_step(self, t):
        self._out = ((self.dtheta_1, self.dtheta_2, self.dtheta_3), self._fed, self._plan)

    def _twist(self, v_R, omega_R):
        return lambda a, b, c: tracking.torch_twist(a, b, c, v_R, omega_R, self.k_1, self.k_3)

    def compute_outputs(self, t):
        self._fed = (self.v_P, self.omega_P)
        e, theta = tracking.present(self.coupling, self.e_1, self.e_2, self.e_3, self.v_R, self.omega_R,
                                    (self.theta_1, self.theta_2, self.theta_3), self._past, self._hold,
                                    self.l_1, self.l_2, self.l_3)
        hold = tracking.hold_for(self.step_exact, self.midpoint_hold, self._hold, self.hold_0)
        start = None
        if self.step_exact and self.coupling != "jacobi":      # a junction inside the last step (§8.8)
            start = tracking.junction_start(*e, self.v_R, self.omega_R, self._last_plan, self._twist,
                                            max(self.k_1, self.k_3))
        (self.dtheta_1, self.dtheta_2, self.dtheta_3, self.v_E, self.omega_E, damped) = tracking.manipulator_law(
            *e, self.v_R, self.omega_R, *theta, self.v_P, self.omega_P,
            self.k_1, self.k_3, self.l_1, self.l_2, self.l_3,
            self.det_J_min, self.lambda_max, hold, self.step_exact, start)
        self._plan = (*(start or e), self.v_R, self.omega_R, hold)
        if damped != self._damped:        # log the transitions, not every step
            self._damped = damped
            if damped:
                self.log(f"t = {t:g} s: |det J| < det_J_min = {self.det_J_min:g} m2 "
                         f"(theta_2 = {self.theta_2:.4f} rad): near the singularity, using damped least squares",
                         Fmi2Status.warning)
            else:
                self.log(f"t = {t:g} s: left the singularity region", Fmi2Status.ok)
