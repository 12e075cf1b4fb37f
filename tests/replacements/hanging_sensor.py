"""The built-in sensor, made to hang in fmi2DoStep: for the watchdog tests (tests/test_bad_inputs_cli.py).

``$WELDCOSIM_TEST_HANG`` = ``MODE@T`` (read when a step starts): from the step that starts at
t >= T [s] on, ``python`` sleeps for ever in Python (``time.sleep``), ``native`` blocks for ever
in native code (a second ``pthread_mutex_lock`` of one mutex through ctypes: signals do not end
it, and ctypes releases the GIL), ``slow`` sleeps 20 ms per step. Unset: the built-in sensor.
"""
import ctypes
import math
import os
import time

from weldcosim.fmu import Component
from weldcosim.laws import tracking
from weldcosim.laws.timing import sensed


def _hang(mode, t):
    if mode == "python":
        while True:
            time.sleep(3600)
    if mode == "native":
        libc = ctypes.CDLL(None)
        mutex = ctypes.create_string_buffer(64)      # zeroed: PTHREAD_MUTEX_INITIALIZER (glibc)
        libc.pthread_mutex_lock(mutex)
        libc.pthread_mutex_lock(mutex)               # never returns
    if mode == "slow":
        time.sleep(0.02)


class HangingSensor(Component):
    role = "sensor"

    def advance(self, t, h):
        mode, _, at = os.environ.get("WELDCOSIM_TEST_HANG", "").partition("@")
        if mode and t >= float(at or 0) - 1e-9:
            _hang(mode, t)

    def compute_outputs(self, t):
        (self.x_R, self.y_R, self.phi_R, self.s_R, self.v_R, self.omega_R, self.seam_end, self.sigma_R,
         self.dsigma_R) = sensed(self.derived["seam"], self.s_0, self.v_weld, t, self.omega_dwell,
                                 self.dwell_settle)
        self.e_1, self.e_2, self.e_3 = tracking.errors(self.x_R, self.y_R, self.phi_R,
                                                       self.x_E, self.y_E, self.phi_E)

    def check_step(self, t):
        if math.hypot(self.e_1, self.e_2) > self.range_max:
            self.stop(f"seam lost: the torch is {1e3 * math.hypot(self.e_1, self.e_2):.1f} mm from the "
                      f"reference point, beyond the measuring range range_max = {1e3 * self.range_max:g} mm")
