"""Manipulator controller FMU, Kanayama's tracking law (docs/model.md §4.4) with joint rates (17, 18).

A shipped replacement of the role ``manipulator_controller`` (model name
KanayamaController): omega_E = omega_R + v_R (k_2 e_2 + k_3 sin e_3) acts on
the lateral error directly, so no lateral offset is left (docs/model.md §4.3).
"""
from weldcosim.fmu import TrackingController, Variable
from weldcosim.laws import parameters, tracking


class KanayamaController(TrackingController):
    role = "manipulator_controller"
    # k_3 replaces the contract's (1/s): here it multiplies v_R, so it is in 1/m
    own_parameters = (
        Variable("k_2", "parameter", "Real", "1/m2",
                 "Gain on e_2 (Kanayama; k_3^2/4: the lateral mode critically damped)", 4444.0,
                 variability="tunable"),
        Variable("k_3", "parameter", "Real", "1/m",
                 "Gain on sin e_3 (Kanayama; v_R k_3 = 1 1/s at 7.5 mm/s)", 133.3,
                 variability="tunable"),
    )
    check_parameters = staticmethod(parameters.check_kanayama_controller)

    # the held step's memory, the mapping to the law and its log: TrackingController (weldcosim/fmu.py)
    def twist(self, v_R, omega_R):
        return tracking.kanayama_torch_law(v_R, omega_R, self.k_1, self.k_2, self.k_3)

    def rate_bound(self):
        return max(self.k_1, abs(self.v_R) * self.k_3)

    def law(self, e, theta, hold, start):
        return tracking.kanayama_law(*e, self.v_R, self.omega_R, *theta, self.v_P, self.omega_P,
                                     self.k_1, self.k_2, self.k_3, self.l_1, self.l_2, self.l_3,
                                     self.det_J_min, self.lambda_max, hold, self.step_exact, start)
