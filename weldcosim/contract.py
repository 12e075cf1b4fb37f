"""The interface contract of the four component FMUs.

This is the single source of the variables each role has (name, causality,
type, unit, description, default) and of the default wiring between roles.
The component FMUs are generated from it, ``docs/interfaces.md`` documents
it, and the master checks a replacement FMU against it.  Pure data: it is
copied into every FMU beside the laws.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from typing import Callable

from .laws import arm, parameters, platform, tracking
from .laws.platform_modes import MODES
from .laws.schedule import Schedule, TABLE_1
from .laws.seam import PAPER_SEAM, Seam
from .laws.standoff import THETA_1_LIMITS
from .laws.timing import DWELL_SETTLE, OMEGA_DWELL, OMEGA_JUMP, RAMP_TIME, RHO_SIGMA

__all__ = ["Variable", "Role", "ROLES", "DEFAULT_CONNECTIONS", "DERIVED_SOURCES", "UNITS",
           "L_1", "L_2", "L_3", "B", "R_WHEEL", "OMEGA_W_MAX", "THETA_0", "PHI_P0", "E_0", "X_P0", "Y_P0", "PHI_E0",
           "K_1", "K_3", "DET_J_MIN", "LAMBDA_MAX", "V_WELD", "STOP_TO_STDERR_ENV"]

STOP_TO_STDERR_ENV = "WELDCOSIM_FMU_STDERR"
"""The environment variable our master sets to ``0``: it shows the FMUs' log messages itself.

Elsewhere a component FMU that refuses a step or its parameters also writes the reason to
stderr: pythonfmu passes log messages only to a host that turned logging on, and
``fmpy simulate`` does not by default (docs/hosts.md)."""

# Table 2 and docs/model.md §1.2
L_1, L_2, L_3 = 0.250, 0.150, 0.070
B, R_WHEEL = 0.105, 0.025
OMEGA_W_MAX = 10.0          # rad/s: the wheels' speed limit (0.25 m/s at the rim), docs/model.md §2.1
THETA_0 = (math.radians(55.58), math.radians(111.57), math.radians(-62.45))
PHI_P0 = math.radians(15.0) - sum(THETA_0) + 0.5 * math.pi      # = 0.30 deg
E_0 = (0.275, 0.395)


def _platform_start():
    x, y, _ = arm.forward(*THETA_0, L_1, L_2, L_3)
    c, s = math.cos(PHI_P0), math.sin(PHI_P0)
    return E_0[0] - (c * x - s * y), E_0[1] - (s * x + c * y)


X_P0, Y_P0 = _platform_start()
PHI_E0 = PHI_P0 + sum(THETA_0) - 0.5 * math.pi          # = 15 deg
K_1, K_3, DET_J_MIN, LAMBDA_MAX, V_WELD = 4.8, 0.521, 1e-3, 0.02, 0.0075     # Table 2, docs/model.md §5.2
HOLD_0 = 0.001   # s: paper Case 1's step (scenarios/paper_case1.toml), the default start's first hold


def _case1_inputs():
    """Every input's consistent initial value in the paper's Case 1: the FMUs' input start values.

    So a host that holds inputs at their start values (or initializes in one pass, in any order)
    starts where one that iterates to consistency does (tests/test_export.py checks them against
    the master's fixed point).
    """
    x_R, y_R, phi_R, _, v_R, omega_R, _ = Seam(PAPER_SEAM).reference(0.0, V_WELD, 0.0)
    e = tracking.errors(x_R, y_R, phi_R, *E_0, PHI_E0)
    v_P, omega_P = TABLE_1[0][2], TABLE_1[0][3]
    d = tracking.manipulator_law(*e, v_R, omega_R, *THETA_0, v_P, omega_P, K_1, K_3, L_1, L_2, L_3,
                                 DET_J_MIN, LAMBDA_MAX, HOLD_0, True)[:3]
    wheels = platform.wheel_speeds(v_P, omega_P, B, R_WHEEL)
    return {"e": e, "v_R": v_R, "omega_R": omega_R, "twist_cmd": (v_P, omega_P), "dtheta": d, "wheels": wheels}


_START = _case1_inputs()

UNITS = {
    # name: SI base-unit exponents (FMI 2.0 BaseUnit attributes)
    "m": {"m": 1},
    "m2": {"m": 2},
    "s": {"s": 1},
    "1/s": {"s": -1},
    "1/m": {"m": -1},
    "1/m2": {"m": -2},
    "m/s": {"m": 1, "s": -1},
    "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1},
    "rad/s2": {"rad": 1, "s": -2},
}
"""The units the FMUs declare: name -> SI base-unit exponents (FMI 2.0 BaseUnit attributes)."""


@dataclass(frozen=True)
class Variable:
    """One FMI variable of a role.

    ``depends`` lists, for an output, the inputs it depends on directly within
    a communication step (FMI ModelStructure); () means none.  ``source``, for
    a parameter the scenario derives from its own tables, is the scenario
    value that sets it (``"robot.l_1"``, ``"start.x_P"``, ``"seam"``): set
    there once for every FMU that has a parameter of that name.
    ``initial_depends``, for an output, the inputs it depends on in
    initialization mode (FMI InitialUnknowns, besides the parameters); None:
    the same as ``depends``.
    """
    name: str
    causality: str          # "input" | "output" | "parameter"
    type: str               # "Real" | "Integer" | "Boolean" | "String"
    unit: str | None
    description: str
    start: object = None
    depends: tuple = ()
    source: str | None = None
    initial_depends: tuple | None = None
    variability: str | None = None
    """For a parameter: ``"fixed"`` (None: the same), set before initialization only, or
    ``"tunable"``, settable between steps and in effect from the next step (docs/interfaces.md)."""


@dataclass(frozen=True)
class Role:
    """One of the four component FMUs: its variables, parameter check and documentation.

    Attributes
    ----------
    name : str
        Instance name in the default system (``"plant"``).
    model_name : str
        FMU model identifier (``"Plant"``).
    description : str
        One line: what the FMU is.
    variables : tuple of Variable
        In declaration order.
    check : callable(dict) -> dict
        Checks every parameter's value (laws/parameters.py); returns what the laws derive.
    notes : str
        What the FMU computes, for docs/interfaces.md.
    """
    name: str               # instance name in the default system
    model_name: str         # FMU model identifier
    description: str
    variables: tuple = field(default_factory=tuple)
    check: Callable[[dict], dict] = parameters.check_nothing
    """Checks every parameter's value (laws/parameters.py); returns what the laws derive."""
    notes: str = ""
    """What the FMU computes, for docs/interfaces.md."""

    def by_causality(self, causality: str) -> list[Variable]:
        """The role's variables of one causality, in declaration order.

        Parameters
        ----------
        causality : str
            ``"input"``, ``"output"`` or ``"parameter"``.

        Returns
        -------
        list of Variable
        """
        return [v for v in self.variables if v.causality == causality]

    def variable(self, name: str) -> Variable:
        """The variable ``name``.

        Parameters
        ----------
        name : str
            Variable name.

        Returns
        -------
        Variable

        Raises
        ------
        KeyError
            If the role has no such variable.
        """
        for v in self.variables:
            if v.name == name:
                return v
        raise KeyError(name)

    def defaults(self) -> dict:
        """Every parameter's default value.

        Returns
        -------
        dict
            Parameter name -> its contract default (SI units).
        """
        return {v.name: v.start for v in self.by_causality("parameter")}


def _in(name, unit, desc, start=0.0):
    return Variable(name, "input", "Real", unit, desc, start)


def _out(name, unit, desc, depends=(), type="Real", initial_depends=None):
    return Variable(name, "output", type, unit, desc, None, tuple(depends),
                    initial_depends=None if initial_depends is None else tuple(initial_depends))


def _par(name, unit, desc, start, type="Real", source=None, tunable=False):
    return Variable(name, "parameter", type, unit, desc, start, source=source,
                    variability="tunable" if tunable else "fixed")


_ARM_PARAMS = (
    _par("l_1", "m", "Length of link 1 (joint 1 to joint 2)", L_1, source="robot.l_1"),
    _par("l_2", "m", "Length of link 2 (joint 2 to joint 3, the wrist)", L_2, source="robot.l_2"),
    _par("l_3", "m", "Length of link 3 (wrist to torch tip)", L_3, source="robot.l_3"),
)
_WHEEL_PARAMS = (
    _par("b", "m", "Half track: platform centre to each driving wheel", B, source="robot.b"),
    _par("r", "m", "Driving wheel radius (not in the paper; docs/model.md §2.1)", R_WHEEL, source="robot.r"),
)
# start values of the angle inputs: the Table 2 pose (like every input, its Case 1 consistent value),
# so that a host evaluating outputs before it propagates connections does not start at theta_2 = 0
_THETA_IN = tuple(Variable(f"theta_{i}", "input", "Real", "rad",
                           f"Joint {i} angle{' (from the platform heading)' if i == 1 else ' (relative)'}",
                           THETA_0[i - 1]) for i in (1, 2, 3))
_DTHETA_IN = tuple(_in(f"dtheta_{i}", "rad/s", f"Joint {i} rate", _START["dtheta"][i - 1]) for i in (1, 2, 3))
_ERRORS = ("e_1", "e_2", "e_3")
_REF = ("v_R", "omega_R")

PLANT = Role("plant", "Plant",
             "Kinematic plant: differential-drive platform (exact unicycle) carrying a planar 3R arm; "
             "inputs held over the step, outputs are states",
             (
                 _in("omega_rW", "rad/s", "Right wheel angular speed", _START["wheels"][0]),
                 _in("omega_lW", "rad/s", "Left wheel angular speed", _START["wheels"][1]),
                 *_DTHETA_IN,
                 _out("x_P", "m", "Platform centre x (world)"),
                 _out("y_P", "m", "Platform centre y (world)"),
                 _out("phi_P", "rad", "Platform heading (world)"),
                 _out("v_P", "m/s", "Platform forward speed realised by the wheels over the last step"),
                 _out("omega_P", "rad/s", "Platform yaw rate realised by the wheels over the last step"),
                 _out("theta_1", "rad", "Joint 1 angle (from the platform heading)"),
                 _out("theta_2", "rad", "Joint 2 angle (relative)"),
                 _out("theta_3", "rad", "Joint 3 angle (relative)"),
                 _out("x_E", "m", "Torch tip x (world)"),
                 _out("y_E", "m", "Torch tip y (world)"),
                 _out("phi_E", "rad", "Heading of the virtual unicycle E = phi_P + theta_1+theta_2+theta_3 - pi/2"),
                 _out("det_J", "m2", "Arm Jacobian determinant l_1 l_2 sin(theta_2)"),
                 *_ARM_PARAMS, *_WHEEL_PARAMS,
                 _par("x_P0", "m", "Initial platform centre x", X_P0, source="start.x_P"),
                 _par("y_P0", "m", "Initial platform centre y", Y_P0, source="start.y_P"),
                 _par("phi_P0", "rad", "Initial platform heading", PHI_P0, source="start.phi_P"),
                 _par("theta_1_0", "rad", "Initial joint 1 angle", THETA_0[0], source="start.theta_1"),
                 _par("theta_2_0", "rad", "Initial joint 2 angle", THETA_0[1], source="start.theta_2"),
                 _par("theta_3_0", "rad", "Initial joint 3 angle", THETA_0[2], source="start.theta_3"),
                 *(_par(f"theta_{i}_{end}", "rad", f"Joint {i} {'lower' if end == 'min' else 'upper'} limit: "
                        "a step that takes the joint beyond it is refused", sign * 2.0 * math.pi)
                   for i in (1, 2, 3) for end, sign in (("min", -1.0), ("max", 1.0))),
             ), check=parameters.check_plant,
    notes=(
             'The platform centre moves like a unicycle: ẋ_P = v_P cos φ_P, ẏ_P = v_P sin φ_P, φ̇_P = '
             'ω_P, with (v_P, ω_P) from the wheel speeds (inverse of eq. 6). The joints integrate θ̇. '
             'x_E, y_E, φ_E follow from forward kinematics (corrected eq. 1). Joint limits theta_i_min, '
             'theta_i_max (default ±2π: none): the start must lie within them, and a step that takes a joint '
             'beyond one is refused (fmi2Discard) with a message naming the joint.'))

_POSE_E = ("x_E", "y_E", "phi_E")
SENSOR = Role("sensor", "Sensor",
              "Seam sensor: reference point R moving along the seam at v_weld, tracking errors in the "
              "torch frame E (eq. 8) and the reference twist for feed-forward",
              (
                  _in("x_E", "m", "Torch tip x (world)", E_0[0]),
                  _in("y_E", "m", "Torch tip y (world)", E_0[1]),
                  _in("phi_E", "rad", "Heading of E (world)", PHI_E0),
                  _out("e_1", "m", "Tracking error along the welding direction (E frame)", _POSE_E),
                  _out("e_2", "m", "Tracking error across the welding direction (E frame)", _POSE_E),
                  _out("e_3", "rad", "Heading error phi_R - phi_E, wrapped to (-pi, pi]", ("phi_E",)),
                  _out("v_R", "m/s", "Reference speed along the seam (0 after the seam end)"),
                  _out("omega_R", "rad/s", "Reference yaw rate v_R * curvature"),
                  _out("x_R", "m", "Reference point x (world)"),
                  _out("y_R", "m", "Reference point y (world)"),
                  _out("phi_R", "rad", "Seam heading at the reference point"),
                  _out("s_R", "m", "Arc length of the reference point along the seam"),
                  _out("sigma_R", "m", f"Progress of the reference point: arc length, plus {RHO_SIGMA:g} m per "
                       f"radian it turns at corners and beyond a curvature of 1/({RHO_SIGMA:g} m); grows while R "
                       "turns on the spot, stands while it settles; independent of v_weld (docs/model.md §7.2)"),
                  _out("dsigma_R", "m/s", f"Rate of sigma_R: the larger of v_R and {RHO_SIGMA:g} m times the yaw "
                       "rate's magnitude; 0 while R stands"),
                  _out("seam_end", None, "True once the reference point has reached the seam end", type="Boolean"),
                  _par("seam", None, "Seam description as JSON: x0, y0, phi0 and segments (see docs/interfaces.md)",
                       Seam(PAPER_SEAM).to_json(), type="String", source="seam"),
                  _par("v_weld", "m/s", "Welding speed along the seam (a change between steps re-anchors the time law "
                       "where R is, so the reference stays continuous, docs/model.md §7.2)", V_WELD,
                       source="weld.speed", tunable=True),
                  _par("s_0", "m", "Arc length of the reference point at the start time", 0.0, source="weld.s0"),
                  _par("omega_dwell", "rad/s", "Largest yaw rate of the reference: it slows on arcs tighter than "
                       "v_weld/omega_dwell and turns on the spot at this rate at a corner (docs/model.md §7.2)",
                       OMEGA_DWELL, source="weld.omega_dwell"),
                  _par("dwell_settle", "s", "Stop after a corner's turn, before the reference travels on (the "
                       "heading error a late-seen stop of the turn leaves decays first, docs/model.md §7.2)",
                       DWELL_SETTLE, source="weld.dwell_settle"),
                  _par("range_max", "m", "Measuring range: |(e_1, e_2)| beyond it means the seam is lost", 0.05),
              ), check=parameters.check_sensor,
    notes=(
             'R moves along the seam at s = s_0 + v_weld·t and stops at the seam end (then v_R = 0 '
             'and seam_end = true), but never turns faster than omega_dwell: on an arc tighter than '
             'v_weld/omega_dwell it slows to v_R = omega_dwell/|curvature|, and at a corner it stops and turns '
             'on the spot (v_R = 0, omega_R = ±omega_dwell) for |angle|/omega_dwell, then stays for dwell_settle; '
             f'where v_R or omega_R would jump (but for junctions that change omega_R by less than {OMEGA_JUMP:g} '
             f'rad/s), they ramp to 0 and back over {RAMP_TIME:g} s, so they are continuous (docs/model.md §7.2). '
             'e = Rot(−φ_E)·(R − E) (eq. 8), e_3 wrapped to (−π, π]. A torch '
             'farther than range_max from R refuses the step (fmi2Discard): the seam is lost. The '
             'seam string is JSON: `{"x0": m, "y0": m, "phi0": rad (or "phi0_deg"), "segments": '
             '[...]}` with segments `{"type": "line", "length"}`, `{"type": "arc", "radius", '
             '"angle_deg" (signed, + = left)}` or `{"type": "arc", "length", "radius", "turn": '
             '"left"|"right"}`, `{"type": "clothoid", "length", "kappa_start", "kappa_end"}` '
             '(1/m), and `{"type": "corner", "angle_deg"}` (or `"angle"` in rad; signed, + = left, or unsigned '
             'with `"turn"`): a heading jump between two segments.'))

_MANIP_IN = (*_ERRORS, *_REF, "theta_1", "theta_2", "theta_3", "v_P", "omega_P")
MANIPULATOR_CONTROLLER = Role(
    "manipulator_controller", "ManipulatorController",
    "Manipulator controller: Lyapunov tracking law (eqs. 13, 14) and joint rates from the "
    "relative torch twist (corrected eqs. 17, 18), damped least squares near the singularity",
    (
        _in("e_1", "m", "Tracking error along the welding direction", _START["e"][0]),
        _in("e_2", "m", "Tracking error across the welding direction", _START["e"][1]),
        _in("e_3", "rad", "Heading error", _START["e"][2]),
        _in("v_R", "m/s", "Reference speed", _START["v_R"]),
        _in("omega_R", "rad/s", "Reference yaw rate", _START["omega_R"]),
        *_THETA_IN,
        _in("v_P", "m/s", "Platform forward speed the platform applies over the coming step (its command)",
            _START["twist_cmd"][0]),
        _in("omega_P", "rad/s", "Platform yaw rate the platform applies over the coming step (its command)",
            _START["twist_cmd"][1]),
        *(_out(f"dtheta_{i}", "rad/s", f"Commanded joint {i} rate", _MANIP_IN) for i in (1, 2, 3)),
        _out("v_E", "m/s", "Commanded torch speed (eq. 13)", ("e_1", "e_3", "v_R")),
        _out("omega_E", "rad/s", "Commanded torch yaw rate (eq. 14)", ("e_2", "e_3", "v_R", "omega_R")),
        _par("k_1", "1/s", "Gain on e_1 (eq. 13)", K_1, tunable=True),
        _par("k_3", "1/s", "Gain on e_3 (eq. 14; Table 2's 'k_2')", K_3, tunable=True),
        *_ARM_PARAMS,
        _par("det_J_min", "m2", "Below this |det J| the joint rates use damped least squares", DET_J_MIN),
        _par("lambda_max", "m", "Damping of the least-squares inverse at det J = 0", LAMBDA_MAX),
        _par("midpoint_hold", None, "Solve the joint rates at the arm pose predicted for the middle of the "
             "step they are held over (the last step's length); false: at the sample instant, as the paper "
             "(docs/model.md §8.7). Used where step_exact cannot be (damping, out of reach)", False,
             type="Boolean"),
        _par("step_exact", None, "Joint rates that put the torch, at the end of the step they are held over, "
             "where the continuous closed loop of eqs. (13), (14) puts it (docs/model.md §8.8); the mid-step "
             "rates of §8.7 where that is not possible; false: midpoint_hold decides", True, type="Boolean"),
        _par("coupling", None, "The master's coupling: 'gauss-seidel' (inputs of this step) or 'jacobi' "
             "(every input one step late: the law reconstructs the present from what it commanded, "
             "docs/model.md §8.9); the scenario's run.scheme", "gauss-seidel", type="String", source="run.scheme"),
        _par("hold_0", "s", "The hold of the first step, before any step has been taken (the scenario's "
             "run.step); later holds are the last step's length (docs/model.md §8.8)", HOLD_0, source="run.step"),
    ), check=parameters.check_manipulator_controller,
    notes=(
             'v_E, ω_E from eqs. (13), (14); the torch twist relative to the platform from corrected '
             "eq. (17) with the platform's commanded twist; θ̇ = J⁻¹·(that) (eq. 18). Below det_J_min "
             'a damped least-squares inverse keeps θ̇ finite and a warning is logged.'))

# what the Case 2 law reads (the schedule reads no input); theta_3, dtheta_3 are inputs for
# replacement laws that need them
_PLATFORM_IN = ("theta_1", "theta_2", "theta_3", "v_P", "omega_P", "dtheta_1", "dtheta_2", "e_3", "omega_R", "sigma_R",
                "dsigma_R")
# before its first step the law reads the joint rates as 0 (the arm at rest before the start, as the
# plant's realised twist is): the loop with the manipulator controller is open at initialization, so
# every host's initialization reaches the same state (docs/model.md §8.6)
_PLATFORM_IN_INIT = tuple(v for v in _PLATFORM_IN if not v.startswith("dtheta_"))
PLATFORM_CONTROLLER = Role(
    "platform_controller", "PlatformController",
    "Platform controller: Table 1 schedule (Case 1) or the singularity-avoiding law (Case 2, "
    "docs/model.md §6.2, with a boundary layer), converted to wheel speeds (eq. 6)",
    (
        *_THETA_IN,
        _in("v_P", "m/s", "Platform forward speed realised over the last step (plant)"),
        _in("omega_P", "rad/s", "Platform yaw rate realised over the last step (plant)"),
        *(_in(f"dtheta_{i}", "rad/s", f"Joint {i} rate commanded for the last step (manipulator controller)",
              _START["dtheta"][i - 1]) for i in (1, 2, 3)),
        _in("e_3", "rad", "Heading error phi_R - phi_E (sensor): with the joint angles, the seam tangent "
            "in the platform frame (seam_standoff)", _START["e"][2]),
        _in("omega_R", "rad/s", "Reference yaw rate (sensor): how fast the seam tangent turns (seam_standoff)",
            _START["omega_R"]),
        _in("sigma_R", "m", "Progress of the reference point (sensor): where R is on the planned placement "
            "(seam_standoff, docs/model.md §6.7)", 0.0),
        _in("dsigma_R", "m/s", "Rate of sigma_R (sensor)", _START["v_R"]),
        _out("omega_rW", "rad/s", "Right wheel speed command (eq. 6)", _PLATFORM_IN, initial_depends=_PLATFORM_IN_INIT),
        _out("omega_lW", "rad/s", "Left wheel speed command (eq. 6)", _PLATFORM_IN, initial_depends=_PLATFORM_IN_INIT),
        _out("v_P_cmd", "m/s", "Commanded platform forward speed for the coming step", _PLATFORM_IN,
             initial_depends=_PLATFORM_IN_INIT),
        _out("omega_P_cmd", "rad/s", "Commanded platform yaw rate for the coming step", _PLATFORM_IN,
             initial_depends=_PLATFORM_IN_INIT),
        _par("mode", None, "Platform law: " + "; ".join(f"'{k}' ({m.description})" for k, m in MODES.items()),
             "schedule", type="String"),
        _par("schedule", None, "Twist schedule as JSON rows [t_start s, t_end s, v_P m/s, omega_P rad/s]",
             Schedule(TABLE_1).to_json(), type="String"),
        _par("theta_saf", "rad", "Safe band of theta_2 is [theta_saf, pi - theta_saf]", math.pi / 6),
        _par("v_comp_in", "m/s", "Compensation speed inside the safe band", 0.005),
        _par("v_comp_out", "m/s", "Compensation speed outside the safe band", 0.010),
        _par("k_phi", "1/s", "Heading gain toward the desired platform velocity (a choice, not from the paper)", 0.5),
        _par("delta", "rad", "Half-width of the boundary layer of the sign rule around pi/2 (0: relay)",
             math.radians(5.0)),
        _par("omega_follow", "rad/s", "singularity_avoidance: the largest reference yaw rate the platform follows "
             "the wrist through; the wrist's swing about the torch tip beyond it (corners, tight arcs) is left to "
             "the arm (docs/model.md §7.2)", 0.2),
        _par("v_heading_min", "m/s", "singularity_avoidance: desired platform speed below which the heading "
             "gain falls in proportion, so a platform asked to stand (a dwell) does not turn (docs/model.md §7.2)",
             0.004),
        _par("standoff", "m", "seam_standoff: distance of the platform centre from the seam", 0.34),
        _par("side", None, "seam_standoff: side of the seam the platform keeps, seen along the welding "
             "direction: 'right' or 'left'", "right", type="String"),
        _par("k_b", "1/s", "seam_standoff: gain of the bearing loop about the wrist (at most k_phi/4 "
             "for a non-oscillating approach, docs/model.md §6.5)", 0.1),
        _par("v_turn_max", "m/s", "seam_standoff: largest speed of the platform about the wrist", 0.02),
        _par("heading_max", "rad", "seam_standoff: largest angle between the platform's heading target and "
             "the seam tangent (the platform never turns about)", math.radians(70.0)),
        _par("omega_P_max", "rad/s", "seam_standoff: largest platform yaw rate commanded", 0.2),
        _par("v_steer", "m/s", "seam_standoff: along-seam speed below which the platform steers back "
             "parallel to the seam", 0.0005),
        _par("wheel_clearance", "m", "seam_standoff: least distance of a wheel from the seam on a straight "
             "(standoff must be at least this plus b)", 0.03),
        _par("plan_ahead", None, "seam_standoff: plan the platform's placement along the whole seam before the "
             "run and track it (docs/model.md §6.7); false: the local law of §6.5", True, type="Boolean"),
        _par("seam", None, "seam_standoff: the seam as JSON (the sensor's), for the planned placement",
             Seam(PAPER_SEAM).to_json(), type="String", source="seam"),
        _par("theta_1_verdict_min", "rad", "seam_standoff: lower end of the joint-1 range the weld verdict checks "
             "(the tighter of quality.theta_1_limits_deg and the plant's theta_1_min): the plan keeps joint 1 "
             "30 deg and the law 20 deg inside the range (docs/model.md §6.7, joint 1)", THETA_1_LIMITS[0],
             source="quality.theta_1_min"),
        _par("theta_1_verdict_max", "rad", "seam_standoff: upper end of the joint-1 range the weld verdict checks "
             "(the tighter of quality.theta_1_limits_deg and the plant's theta_1_max), as theta_1_verdict_min",
             THETA_1_LIMITS[1], source="quality.theta_1_max"),
        _par("wheel_accel_max", "rad/s2", "Largest wheel-speed change per second of the commands, applied per "
             "step (0.2 rad/s per 10 ms step); 0: none; not in mode schedule (docs/model.md §6.6)", 20.0),
        _par("hold_0", "s", "The first step's length, before any step has been taken (the scenario's run.step)",
             HOLD_0, source="run.step"),
        _par("coupling", None, "The master's coupling: 'gauss-seidel' or 'jacobi' (joint angles and the realised "
             "twist one step late: the law moves them on by the joint rates read and its own last command, "
             "docs/model.md §8.9); the scenario's run.scheme", "gauss-seidel", type="String", source="run.scheme"),
        _par("jump_max", "rad/s", "Watchdog: a wheel speed command changing by more than this in one step "
             "counts as a jump", 1.0),
        _par("jump_window", "s", "Watchdog: window in which jumps are counted", 1.0),
        _par("jump_count", None, "Watchdog: more jumps than this within jump_window stop the run "
             "(the loop oscillates); 0 disables the watchdog", 3, type="Integer"),
        *_WHEEL_PARAMS,
        _par("l_1", "m", "Length of link 1", L_1, source="robot.l_1"),
        _par("l_2", "m", "Length of link 2", L_2, source="robot.l_2"),
        _par("l_3", "m", "Length of link 3 (seam_standoff)", L_3, source="robot.l_3"),
    ), check=parameters.check_platform_controller,
    notes=(
             'mode = "schedule": (v_P, ω_P) from the schedule at the time the command starts to apply '
             '(Table 1 by default; JSON rows `[t_start, t_end, v_P, omega_P]`). mode = '
             '"singularity_avoidance": the corrected Case 2 law (docs/model.md §6.2). mode = "seam_standoff": '
             'θ2 toward 90° and the platform centre `standoff` from the seam on `side`, trailing the torch '
             '(docs/model.md §6.5). For it the platform controller reads two sensor outputs, e_3 (with the joint '
             'angles it gives the seam tangent at R in the platform frame) and ω_R (how fast that tangent turns): '
             'state signals, so the platform needs neither a seam map nor a world pose. With plan_ahead it also '
             'reads σ_R and its rate (R\'s progress, docs/model.md §7.2), which index the planned placement '
             '(§6.7): the plan follows the sensor\'s time law, v_weld changes included. Wheel speeds '
             'from eq. (6). A watchdog refuses the step when the wheel commands jump by more than '
             'jump_max more than jump_count times within jump_window: the loop oscillates.'))

ROLES = {r.name: r for r in (PLANT, SENSOR, MANIPULATOR_CONTROLLER, PLATFORM_CONTROLLER)}
"""The four roles by instance name, in the default system's declaration order."""

DERIVED_SOURCES = {v.name: v.source for r in ROLES.values() for v in r.variables if v.source}
"""Parameter name -> the scenario value that sets it, for every FMU that has that parameter."""

# Default wiring (src instance, src variable, dst instance, dst variable, delayed).
# Why this wiring: docs/model.md §8.2 and docs/interfaces.md.
DEFAULT_CONNECTIONS = (
    *[("plant", v, "sensor", v, False) for v in _POSE_E],
    *[("sensor", v, "manipulator_controller", v, False) for v in (*_ERRORS, *_REF)],
    *[("plant", f"theta_{i}", "manipulator_controller", f"theta_{i}", False) for i in (1, 2, 3)],
    ("platform_controller", "v_P_cmd", "manipulator_controller", "v_P", False),
    ("platform_controller", "omega_P_cmd", "manipulator_controller", "omega_P", False),
    *[("plant", f"theta_{i}", "platform_controller", f"theta_{i}", False) for i in (1, 2, 3)],
    ("plant", "v_P", "platform_controller", "v_P", False),
    ("plant", "omega_P", "platform_controller", "omega_P", False),
    *[("manipulator_controller", f"dtheta_{i}", "platform_controller", f"dtheta_{i}", True) for i in (1, 2, 3)],
    *[("sensor", v, "platform_controller", v, False) for v in ("e_3", "omega_R", "sigma_R", "dsigma_R")],
    ("platform_controller", "omega_rW", "plant", "omega_rW", False),
    ("platform_controller", "omega_lW", "plant", "omega_lW", False),
    *[("manipulator_controller", f"dtheta_{i}", "plant", f"dtheta_{i}", False) for i in (1, 2, 3)],
)
