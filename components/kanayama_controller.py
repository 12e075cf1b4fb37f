"""Manipulator controller FMU, Kanayama's tracking law (docs/model.md §4.4) with joint rates (17, 18).

A shipped replacement of the role ``manipulator_controller`` (model name
KanayamaController): omega_E = omega_R + v_R (k_2 e_2 + k_3 sin e_3) acts on
the lateral error directly, so no lateral offset is left (docs/model.md §4.3).
"""
from pythonfmu.enums import Fmi2Status

from weldcosim.fmu import Component, Variable
from weldcosim.laws import parameters, tracking


class KanayamaController(Component):
    role = "manipulator_controller"
    # k_3 replaces the contract's (1/s): here it multiplies v_R, so it is in 1/m
    own_parameters = (
        Variable("k_2", "parameter", "Real", "1/m2",
                 "Gain on e_2 (Kanayama; k_3^2/4: the lateral mode critically damped)", 4444.0),
        Variable("k_3", "parameter", "Real", "1/m",
                 "Gain on sin e_3 (Kanayama; v_R k_3 = 1 1/s at 7.5 mm/s)", 133.3),
    )
    check_parameters = staticmethod(parameters.check_kanayama_controller)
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
        return lambda a, b, c: tracking.kanayama_twist(a, b, c, v_R, omega_R, self.k_1, self.k_2, self.k_3)

    def compute_outputs(self, t):
        self._fed = (self.v_P, self.omega_P)
        e, theta = tracking.present(self.coupling, self.e_1, self.e_2, self.e_3, self.v_R, self.omega_R,
                                    (self.theta_1, self.theta_2, self.theta_3), self._past, self._hold,
                                    self.l_1, self.l_2, self.l_3)
        hold = tracking.hold_for(self.step_exact, self.midpoint_hold, self._hold, self.hold_0)
        start = None
        if self.step_exact and self.coupling != "jacobi":      # a junction inside the last step (§8.8)
            start = tracking.junction_start(*e, self.v_R, self.omega_R, self._last_plan, self._twist,
                                            max(self.k_1, abs(self.v_R) * self.k_3))
        (self.dtheta_1, self.dtheta_2, self.dtheta_3, self.v_E, self.omega_E, damped) = tracking.kanayama_law(
            *e, self.v_R, self.omega_R, *theta, self.v_P, self.omega_P,
            self.k_1, self.k_2, self.k_3, self.l_1, self.l_2, self.l_3,
            self.det_J_min, self.lambda_max, hold, self.step_exact, start)
        self._plan = (*(start or e), self.v_R, self.omega_R, hold)
        if damped != self._damped:        # log the transitions, not every step
            self._damped = damped
            self.log(f"t = {t:g} s: {'entered' if damped else 'left'} the damped least-squares region "
                     f"(theta_2 = {self.theta_2:.4f} rad)", Fmi2Status.warning if damped else Fmi2Status.ok)
