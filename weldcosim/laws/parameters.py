"""What parameter values the laws accept, per FMU role — checked in one place.

Each role of the contract (``weldcosim/contract.py``) names its check here
(``Role.check``).  The component FMUs call it when they configure, and the
scenario loader calls it before any FMU runs, so a bad value is reported the
same way in both, naming the parameter and what was expected.  A check takes
a dict of every parameter's value and returns what the laws derive from them
(the parsed seam or schedule).
"""
from __future__ import annotations

import math

from .platform_modes import MODES
from .schedule import Schedule, ScheduleError
from .seam import Seam, SeamError
from .standoff import THETA_1_GUARD_MARGIN_DEG, theta_1_band, trail
from . import placement

__all__ = ["SIDES", "COUPLINGS", "ParameterError", "check_nothing", "check_plant", "check_sensor", "check_manipulator_controller",
           "check_platform_controller", "check_roller_sensor", "check_kanayama_controller"]


SIDES = {"right": -1.0, "left": 1.0}
"""The platform's side of the seam (seen along the welding direction) -> the sign of its left normal."""


class ParameterError(ValueError):
    """A parameter value is invalid; ``name`` is the parameter.

    Parameters
    ----------
    name : str
        The parameter.
    value : object
        Its value (long strings are shortened in the message).
    expected : str
        What was expected, in words (``"a finite value > 0"``).
    """

    def __init__(self, name: str, value: object, expected: str) -> None:
        shown = value if not isinstance(value, str) or len(value) < 60 else value[:57] + "..."
        super().__init__(f"parameter {name} = {shown!r}: expected {expected}")
        self.name, self.expected = name, expected
        self.placement: placement.PlacementError | None = None      # the placement check's refusal, if that


def _real(p, name):
    v = p[name]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ParameterError(name, v, "a finite number")
    return v


def _positive(p, *names):
    for n in names:
        if _real(p, n) <= 0:
            raise ParameterError(n, p[n], "a finite value > 0")


def _at_least_zero(p, *names):
    for n in names:
        if _real(p, n) < 0:
            raise ParameterError(n, p[n], "a value >= 0")


COUPLINGS = ("gauss-seidel", "jacobi")
"""The couplings a controller can be told it runs under (docs/model.md §8.9)."""


def _coupling(p):
    if p["coupling"] not in COUPLINGS:
        raise ParameterError("coupling", p["coupling"], f"one of {', '.join(COUPLINGS)}")


def _angle_below_right(p, *names):
    for n in names:
        if not 0.0 <= _real(p, n) < 0.5 * math.pi:
            raise ParameterError(n, p[n], "an angle in [0, pi/2) rad")


def check_nothing(p: dict) -> dict:
    """The check of a role whose parameters need none beyond their FMI type.

    Parameters
    ----------
    p : dict
        Every parameter's value.

    Returns
    -------
    dict
        Nothing derived: ``{}``.
    """
    return {}


def check_plant(p: dict) -> dict:
    """Check the plant's parameters: positive lengths, a finite start pose within the joint limits.

    Parameters
    ----------
    p : dict
        Every parameter's value by name (SI units).

    Returns
    -------
    dict
        Empty: nothing derived.

    Raises
    ------
    ParameterError
        Naming the first invalid parameter and what was expected.
    """
    _positive(p, "l_1", "l_2", "l_3", "b", "r")
    for n in ("x_P0", "y_P0", "phi_P0", "theta_1_0", "theta_2_0", "theta_3_0"):
        _real(p, n)
    for i in (1, 2, 3):
        lo, hi, th = _real(p, f"theta_{i}_min"), _real(p, f"theta_{i}_max"), p[f"theta_{i}_0"]
        if lo >= hi:
            raise ParameterError(f"theta_{i}_max", hi, f"a limit above theta_{i}_min = {lo:g} rad")
        if not lo <= th <= hi:
            raise ParameterError(f"theta_{i}_0", th, f"a start within the joint limits [{lo:g}, {hi:g}] rad "
                                                   f"([{math.degrees(lo):.1f}, {math.degrees(hi):.1f}] deg)")
    return {}


def check_sensor(p: dict) -> dict:
    """Check the sensor's parameters: a valid seam, positive speed and range, s_0 within the seam.

    Parameters
    ----------
    p : dict
        Every parameter's value by name (SI units).

    Returns
    -------
    dict
        ``{"seam": Seam}``: the parsed seam.

    Raises
    ------
    ParameterError
        Naming the first invalid parameter and what was expected.
    """
    try:
        seam = Seam.from_json(p["seam"])
    except SeamError as exc:
        raise ParameterError("seam", p["seam"], f"a valid seam description ({exc})") from None
    _positive(p, "v_weld", "range_max", "omega_dwell")
    _at_least_zero(p, "dwell_settle")
    if not 0.0 <= _real(p, "s_0") <= seam.length:
        raise ParameterError("s_0", p["s_0"], f"an arc length within the seam, 0..{seam.length:.6g} m")
    return {"seam": seam}


def check_manipulator_controller(p: dict) -> dict:
    """Check the manipulator controller's parameters: positive gains and lengths, damping >= 0.

    Parameters
    ----------
    p : dict
        Every parameter's value by name (SI units).

    Returns
    -------
    dict
        Empty: nothing derived.

    Raises
    ------
    ParameterError
        Naming the first invalid parameter and what was expected.
    """
    _positive(p, "k_1", "k_3", "l_1", "l_2", "l_3", "det_J_min")
    _at_least_zero(p, "lambda_max", "hold_0")
    _coupling(p)
    return {}


def check_platform_controller(p: dict) -> dict:
    """Check the platform controller's parameters: a known mode, a valid schedule, positive gains.

    Parameters
    ----------
    p : dict
        Every parameter's value by name (SI units).

    Returns
    -------
    dict
        ``{"schedule": Schedule, "side": -1.0 or 1.0}``: the parsed schedule and the seam side's sign.

    Raises
    ------
    ParameterError
        Naming the first invalid parameter and what was expected.
    """
    if p["mode"] not in MODES:
        raise ParameterError("mode", p["mode"], f"one of {', '.join(MODES)}")
    try:
        schedule = Schedule.from_json(p["schedule"])
    except ScheduleError as exc:
        raise ParameterError("schedule", p["schedule"], f"a valid schedule ({exc})") from None
    _positive(p, "b", "r", "l_1", "l_2", "k_phi", "jump_max", "jump_window")
    _at_least_zero(p, "v_comp_in", "v_comp_out", "omega_follow", "v_heading_min")
    _angle_below_right(p, "theta_saf", "delta")
    if isinstance(p["jump_count"], bool) or not isinstance(p["jump_count"], int) or p["jump_count"] < 0:
        raise ParameterError("jump_count", p["jump_count"], "an integer >= 0")
    if p["side"] not in SIDES:
        raise ParameterError("side", p["side"], f"one of {', '.join(SIDES)} (of the welding direction)")
    _positive(p, "k_b", "v_turn_max", "l_3", "omega_P_max", "v_steer")
    if not 0.0 < _real(p, "heading_max") < 0.5 * math.pi:
        raise ParameterError("heading_max", p["heading_max"], "an angle in (0, pi/2) rad")
    _at_least_zero(p, "wheel_clearance", "wheel_accel_max", "hold_0")
    _coupling(p)
    if p["mode"] == "seam_standoff" and _real(p, "standoff") < p["wheel_clearance"] + p["b"]:
        raise ParameterError("standoff", p["standoff"], f"at least wheel_clearance + b = "
                             f"{p['wheel_clearance'] + p['b']:.6g} m (the wheels beside the centre)")
    if p["mode"] == "seam_standoff":
        try:
                trail(p["standoff"], SIDES[p["side"]], p["l_1"], p["l_2"], p["l_3"])
        except ValueError as exc:
            raise ParameterError("standoff", p["standoff"], f"a standoff the arm reaches ({exc})") from None
    derived = {"schedule": schedule, "side": SIDES[p["side"]]}
    if p["mode"] == "seam_standoff" and p.get("plan_ahead", False):
        derived.update(_planned(p))
    return derived


def _planned(p: dict) -> dict:
    """The seam_standoff plan (docs/model.md §6.7, §6.8): the placement along the whole seam."""
    try:
        Seam.from_json(p["seam"])
    except SeamError as exc:
        raise ParameterError("seam", p["seam"], f"a valid seam description ({exc})") from None
    try:
        # indexed by the sensor's progress sigma_R: the plan by arc length where that is sigma and the plan
        # moves slowly enough, else the plan by progress, which does not turn with the torch while R turns
        # (§6.7, §7.2), its placement moving at most PLAN_SPEED_SHARE·v_turn_max at the default progress
        # rate; where neither exists the run is refused (§6.8), not left to the local law of §6.5
        # joint 1 kept inside the verdict's range, the plan by THETA_1_PLAN_MARGIN_DEG, the law's turning by
        # THETA_1_GUARD_MARGIN_DEG (§6.7, joint 1)
        limits = (p["theta_1_verdict_min"], p["theta_1_verdict_max"])
        plan = placement.check(p["seam"], p["side"], p["standoff"], p["l_1"], p["l_2"], p["l_3"], p["b"],
                               p["wheel_clearance"], placement.slope_max(p["v_turn_max"]), limits)
    except placement.PlacementError as exc:
        err = ParameterError("side", p["side"], f"a placement that keeps the wheels off the seam ({exc})")
        err.placement = exc         # its suggestion, which the loader checks by predicting the run (§6.9)
        raise err from None
    return {"plan": plan, "theta_1_guard": theta_1_band(limits, THETA_1_GUARD_MARGIN_DEG)}


def check_roller_sensor(p: dict) -> dict:
    """Check the roller sensor's parameters: the sensor's, then the rollers and potentiometers.

    Parameters
    ----------
    p : dict
        Every parameter's value by name (SI units).

    Returns
    -------
    dict
        ``{"seam": Seam}``: the parsed seam.

    Raises
    ------
    ParameterError
        Naming the first invalid parameter and what was expected.
    """
    derived = check_sensor(p)
    _positive(p, "r_s", "l_s", "l_stroke", "alpha_range")
    _at_least_zero(p, "sigma_l", "sigma_alpha", "q_l", "q_alpha")
    if p["l_stroke"] >= p["l_s"]:
        raise ParameterError("l_stroke", p["l_stroke"], f"less than l_s = {p['l_s']!r} m")
    if isinstance(p["seed"], bool) or not isinstance(p["seed"], int):
        raise ParameterError("seed", p["seed"], "an integer")
    return derived


def check_kanayama_controller(p: dict) -> dict:
    """Check the Kanayama controller's parameters: positive gains and lengths, damping >= 0.

    Parameters
    ----------
    p : dict
        Every parameter's value by name (SI units).

    Returns
    -------
    dict
        Empty: nothing derived.

    Raises
    ------
    ParameterError
        Naming the first invalid parameter and what was expected.
    """
    _positive(p, "k_1", "k_2", "k_3", "l_1", "l_2", "l_3", "det_J_min")
    _at_least_zero(p, "lambda_max", "hold_0")
    _coupling(p)
    return {}
