"""The platform controller's modes — one table, shared by the FMU and the monolithic reference.

Each mode maps (time, the controller's inputs, its parameters, what
``parameters.check_platform_controller`` derived from them) to the commanded platform
twist (v_P [m/s], omega_P [rad/s]).  A new mode is a function and a row of
:data:`MODES`; the FMU, the monolithic simulation, the parameter check and
the interface documentation all read this table, so an unknown mode is an
error everywhere.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Mapping, NamedTuple

from . import avoidance, standoff

__all__ = ["PlatformInputs", "Mode", "MODES", "UNREAD", "TwistLaw", "undelayed"]


class PlatformInputs(NamedTuple):
    """What a platform law reads (SI units)."""
    theta_1: float          # rad
    theta_2: float          # rad
    dtheta_1: float         # rad/s, the joint rates applied over the last step
    dtheta_2: float         # rad/s
    v_P: float              # m/s, the twist the platform realised over the last step
    omega_P: float          # rad/s
    theta_3: float = 0.0    # rad; theta_3 and the sensor's e_3, omega_R: the seam-standoff law
    e_3: float = 0.0        # rad
    omega_R: float = 0.0    # rad/s
    sigma_R: float = 0.0    # m, the sensor's progress of R and its rate: where R is on the plan (§6.7, §7.2)
    dsigma_R: float = 0.0   # m/s


TwistLaw = Callable[[float, PlatformInputs, Mapping[str, Any], Mapping[str, Any]], tuple[float, float]]
"""A platform law: (t [s], inputs, parameters, derived) -> (v_P [m/s], omega_P [rad/s])."""


@dataclass(frozen=True)
class Mode:
    """A platform law and a line saying what it is (for the documentation).

    Attributes
    ----------
    law : TwistLaw
        ``law(t, inputs, parameters, derived) -> (v_P [m/s], omega_P [rad/s])``.
    description : str
        One line for the parameter's description and docs/interfaces.md.
    smooth : bool
        Whether the wheel commands' step is limited (``wheel_accel_max``, docs/model.md §6.6).
    reads_inputs : bool
        Whether the law reads its inputs; False (a plan of time alone): a caller may pass
        :data:`UNREAD` instead of building them every step.
    """
    law: TwistLaw
    description: str
    smooth: bool = True       # wheel steps limited by wheel_accel_max (a feedback law); False: a plan, as given
    reads_inputs: bool = True


def _schedule(t: float, u: PlatformInputs, p: Mapping[str, Any], derived: Mapping[str, Any]):
    # the command applies from t on: the schedule row at t (docs/model.md §6)
    return derived["schedule"].at(t)


def _singularity_avoidance(t: float, u: PlatformInputs, p: Mapping[str, Any], derived: Mapping[str, Any]):
    swing = avoidance.swing_about_tip(u.theta_1, u.theta_2, u.theta_3, u.omega_R, p["omega_follow"], p["l_3"])
    return avoidance.platform_twist(u.theta_1, u.theta_2, u.dtheta_1, u.dtheta_2, u.v_P, u.omega_P,
                                    p["l_1"], p["l_2"], p["theta_saf"], p["v_comp_in"], p["v_comp_out"],
                                    p["k_phi"], p["delta"], swing, p["v_heading_min"])


def _seam_standoff(t: float, u: PlatformInputs, p: Mapping[str, Any], derived: Mapping[str, Any]):
    plan = derived.get("plan")
    if plan is not None:        # the placement planned along the whole seam (docs/model.md §6.7)
        # indexed by the sensor's progress of R, its slopes per metre of it times its rate (§6.7, §7.2)
        c, rate = u.sigma_R, u.dsigma_R
        return standoff.planned_twist(u.theta_1, u.theta_2, u.theta_3, u.dtheta_1, u.dtheta_2, u.v_P, u.omega_P,
                                      u.e_3, u.omega_R, rate, plan.at(c), p["k_b"], p["v_turn_max"], p["l_1"],
                                      p["l_2"], p["theta_saf"], p["v_comp_in"], p["v_comp_out"], p["k_phi"],
                                      p["delta"], p["heading_max"], p["omega_P_max"], p["v_steer"],
                                      derived["theta_1_guard"])
    return standoff.platform_twist(u.theta_1, u.theta_2, u.theta_3, u.dtheta_1, u.dtheta_2, u.v_P, u.omega_P,
                                   u.e_3, u.omega_R, p["standoff"], derived["side"], p["k_b"], p["v_turn_max"],
                                   p["l_1"], p["l_2"], p["theta_saf"], p["v_comp_in"], p["v_comp_out"],
                                   p["k_phi"], p["delta"], p["l_3"], p["heading_max"],
                                   p["omega_P_max"], p["v_steer"])


UNREAD = PlatformInputs(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
"""The inputs passed to a law that does not read them (:attr:`Mode.reads_inputs` False)."""

MODES: dict[str, Mode] = {
    "schedule": Mode(_schedule, "Case 1: the twist schedule planned off-line (Table 1 by default)", smooth=False,
                     reads_inputs=False),
    "singularity_avoidance": Mode(_singularity_avoidance,
                                  "Case 2: follow the wrist J3 and drive theta_2 toward 90 deg"),
    "seam_standoff": Mode(_seam_standoff, "theta_2 toward 90 deg and the platform centre at a standoff from "
                                          "the seam on its side, trailing the torch (docs/model.md §6.5)"),
}
"""The modes by name; the parameter ``mode`` takes one of these keys."""


def undelayed(u: PlatformInputs, dtheta_3: float, last_twist: tuple[float, float], h: float) -> PlatformInputs:
    """What a platform law reads under Gauss-Seidel, from what a Jacobi coupling gives one step late
    (docs/model.md §8.9).

    Under Jacobi the joint angles are the last instant's and the plant's realised twist
    the step before; the joint rates read are those held over the last step.  So the
    angles now are theta + dtheta*h, and the twist realised over the last step is the
    controller's own last command (the wheels realise it exactly, docs/model.md §2).
    The sensor's progress sigma_R is the last instant's too: now sigma_R + dsigma_R*h.

    Parameters
    ----------
    u : PlatformInputs
        The inputs as read.
    dtheta_3 : float
        Joint 3's rate read [rad/s].
    last_twist : (v_P, omega_P)
        The command this controller held over the last step [m/s, rad/s].
    h : float
        The last step [s].

    Returns
    -------
    PlatformInputs
        The inputs at the end of the last step.
    """
    return u._replace(theta_1=u.theta_1 + u.dtheta_1 * h, theta_2=u.theta_2 + u.dtheta_2 * h,
                      theta_3=u.theta_3 + dtheta_3 * h, v_P=last_twist[0], omega_P=last_twist[1],
                      sigma_R=u.sigma_R + u.dsigma_R * h)
