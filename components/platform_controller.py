"""Platform controller FMU: Table 1 schedule, the singularity-avoiding or the seam-standoff law, then eq. (6)."""
import math

from weldcosim.fmu import Component
from weldcosim.laws import platform
from weldcosim.laws.platform_modes import MODES, UNREAD, PlatformInputs, undelayed


class PlatformController(Component):
    role = "platform_controller"
    extra_state = states = ("_jumps", "_last", "_stepped", "_held", "_h", "_cmd", "_applied", "_out")
    _jumps = ()                # times of recent wheel speed jumps [s]
    _last = None               # (t, omega_rW, omega_lW) of the last step
    _stepped = False           # False until the first step: the arm was at rest before the start
    _held = (0.0, 0.0)         # rad/s: the wheel commands held over the last step (at rest before the start)
    _h = 0.0                   # s: the last step; 0 before the first (then hold_0)
    _cmd = (0.0, 0.0)          # (m/s, rad/s): the last step's v_P_cmd, omega_P_cmd
    _applied = (0.0, 0.0)      # (m/s, rad/s): the twist of the wheel commands held over the last step
    _out = None                # the outputs of the last doStep (what the host read), None: the start's

    def advance(self, t, h):
        # what was held over this step: the last doStep's outputs, whatever a host recomputed since
        out = self._out or (self.omega_rW, self.omega_lW, self.v_P_cmd, self.omega_P_cmd)
        self._stepped = True
        self._held, self._h = (out[0], out[1]), h
        self._cmd = (out[2], out[3])
        self._applied = platform.twist(out[0], out[1], self.b, self.r)

    def compute_outputs(self, t):
        # the mode was checked when the parameters were configured (laws/parameters.py); before the
        # first step the joint rates are 0, so initialization needs no loop (contract: initial_depends)
        mode = MODES[self.mode]
        jacobi = self.coupling == "jacobi" and self._stepped    # readings one step late (docs/model.md §8.9)
        inputs = UNREAD                                          # a plan reads none of them
        if mode.reads_inputs:
            d_1, d_2 = (self.dtheta_1, self.dtheta_2) if self._stepped else (0.0, 0.0)
            inputs = PlatformInputs(self.theta_1, self.theta_2, d_1, d_2, self.v_P, self.omega_P,
                                    self.theta_3, self.e_3, self.omega_R, self.sigma_R, self.dsigma_R)
            if jacobi:
                inputs = undelayed(inputs, self.dtheta_3, self._applied, self._h)
        v, w = mode.law(t, inputs, self.params, self.derived)
        if mode.smooth:          # the steps a drive can follow (docs/model.md §6.6)
            held = platform.wheel_speeds(*self._cmd, self.b, self.r) if jacobi else self._held
            v, w = platform.smooth_twist(v, w, *held, self.wheel_accel_max * (self._h or self.hold_0), self.b, self.r)
        self.v_P_cmd, self.omega_P_cmd = v, w
        # under Jacobi the manipulator controller reads this command a step late: the wheels apply it then,
        # so the arm cancels the twist the platform makes (docs/model.md §8.9)
        self.omega_rW, self.omega_lW = platform.wheel_speeds(*(self._cmd if jacobi else (v, w)), self.b, self.r)

    def check_step(self, t):
        """Watchdog: stop when the wheel commands jump back and forth, i.e. the closed loop
        oscillates (no drive can follow such steps, and results would be meaningless)."""
        w_r, w_l = self.omega_rW, self.omega_lW
        self._out = (w_r, w_l, self.v_P_cmd, self.omega_P_cmd)
        if self.jump_count <= 0:
            return
        last, self._last = self._last, (t, w_r, w_l)
        if last is None:
            return
        jump = max(abs(w_r - last[1]), abs(w_l - last[2]))
        jumps = self._jumps
        if jumps:                                      # mostly none: no list to build
            jumps = [tj for tj in jumps if tj > t - self.jump_window]
        if jump > self.jump_max:
            jumps = [*jumps, t]
        self._jumps = jumps
        if len(jumps) > self.jump_count:
            self.stop(f"wheel speed commands oscillate: {len(jumps)} jumps of more than {self.jump_max:g} rad/s "
                      f"within {self.jump_window:g} s (last {jump:.2f} rad/s). The closed loop is unstable with "
                      f"this coupling and step (Jacobi coupling, or too large a step: docs/model.md)")
