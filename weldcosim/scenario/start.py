"""Where the robot starts: an explicit pose, or on the seam by inverse kinematics."""
from __future__ import annotations

import math
from typing import TYPE_CHECKING, TypeGuard

from .. import contract
from ..laws import arm
from ..laws.parameters import SIDES
from ..laws.placement import SeamIndex
from ..laws.seam import Seam
from ..verdict import SINGULARITY_MARGIN_DEG
from .errors import Reader, ScenarioError

if TYPE_CHECKING:
    from .loading import Scenario

__all__ = ["read_start", "check_start_in_range", "check_start_side", "torch_in_platform", "start_on_side",
           "LEFT_TORCH_IN_PLATFORM"]

LEFT_TORCH_IN_PLATFORM = (0.10, -0.20)
"""m: ``start.on_seam.torch_in_platform`` that puts the platform on the seam's left (the Table 2 pose puts it
on the right)."""


def torch_in_platform(side: str, l_1: float, l_2: float, l_3: float) -> tuple[float, float]:
    """The torch (x, y) in the platform frame of a start on ``side`` of the seam: the Table 2 pose's on
    the right, LEFT_TORCH_IN_PLATFORM on the left.

    Parameters
    ----------
    side : str
        ``"right"`` or ``"left"``.
    l_1, l_2, l_3 : float
        Link lengths [m].

    Returns
    -------
    (x, y) : tuple of float
        [m].
    """
    if side == "left":
        return LEFT_TORCH_IN_PLATFORM
    x, y, _ = arm.forward(*contract.THETA_0, l_1, l_2, l_3)
    return x, y


def start_on_side(sc: "Scenario", side: str) -> tuple[float, float, float, float]:
    """The start of ``sc`` moved to ``side`` of the seam, as ``[start.on_seam]`` with that side's
    :func:`torch_in_platform` puts it: the torch where the scenario starts it, the platform heading along
    R's tangent at s0.  The scenario's own start where ``side`` is its platform's.

    Parameters
    ----------
    sc : Scenario
        The scenario.
    side : str
        ``"right"`` or ``"left"``.

    Returns
    -------
    (x_P, y_P, phi_P, theta_1) : tuple of float
        [m], [m], [rad], [rad].

    Raises
    ------
    arm.UnreachableError
        Where the arm cannot hold the torch there from that side.
    """
    st = sc.start
    own = {**contract.ROLES["platform_controller"].defaults(), **sc.parameters("platform_controller")}["side"]
    if side == own:
        return st["x_P"], st["y_P"], st["phi_P"], st["theta"][0]
    l1, l2, l3 = sc.robot["l_1"], sc.robot["l_2"], sc.robot["l_3"]
    th = st["theta"]
    tx, ty, tphi = arm.forward(th[0], th[1], th[2], l1, l2, l3)
    c, s = math.cos(st["phi_P"]), math.sin(st["phi_P"])
    x_E, y_E, world = st["x_P"] + c * tx - s * ty, st["y_P"] + s * tx + c * ty, st["phi_P"] + tphi
    phi_P = sc.seam.at(sc.s_0)[2]
    tip = torch_in_platform(side, l1, l2, l3)
    theta = arm.inverse(tip[0], tip[1], world - phi_P, l1, l2, l3)
    c, s = math.cos(phi_P), math.sin(phi_P)
    return x_E - (c * tip[0] - s * tip[1]), y_E - (s * tip[0] + c * tip[1]), phi_P, theta[0]


def _numbers(val: object, n: int) -> TypeGuard[list[float]]:
    return (isinstance(val, list) and len(val) == n
            and all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in val))


def _exclusive(r: Reader, keys: tuple, what: str) -> None:
    given = [k for k in keys if k in r.table]
    if len(given) > 1:
        raise r.err(given[1], f"give one of {', '.join(keys)} for {what}, not {' and '.join(given)}")


def _joints(r: Reader) -> tuple[float, float, float]:
    """``theta`` [rad] or ``theta_deg`` [deg]: three joint angles."""
    if "theta" in r.table and "theta_deg" in r.table:
        raise r.err("theta", "give either theta [rad] or theta_deg [deg], not both")
    key = "theta_deg" if "theta_deg" in r.table else "theta"
    th = r.table.get(key)
    if not _numbers(th, 3):
        raise r.err(key, f"expected three finite joint angles [theta_1, theta_2, theta_3], found {th!r}")
    a, b, c = (math.radians(x) if key == "theta_deg" else float(x) for x in th)
    return a, b, c


def read_start(r: Reader, seam: Seam, s_0: float, robot: dict) -> dict:
    """The ``[start]`` table: an explicit pose, or ``[start.on_seam]`` placed by inverse kinematics.

    On the seam the torch is given by an ``offset`` from R(s0) in the seam frame, by the
    tracking error ``e0`` = (e_1, e_2) of eq. (8) (the paper's Table 2), or as a world point
    ``torch``; its heading by ``torch_angle`` or ``e3_0``; and the arm either by
    ``torch_in_platform`` and ``platform_heading`` (inverse kinematics) or by fixed joints
    ``theta`` (the platform pose is solved for).

    Parameters
    ----------
    r : Reader
        The ``[start]`` table.
    seam : Seam
        The scenario's seam.
    s_0 : float
        Arc length of the reference point at t = 0 [m].
    robot : dict
        Link lengths ``l_1``, ``l_2``, ``l_3`` [m] (and ``b``, ``r``).

    Returns
    -------
    dict
        ``x_P``, ``y_P`` [m], ``phi_P`` [rad] and ``theta`` (3 joint angles [rad]).

    Raises
    ------
    ScenarioError
        For a malformed table, a pose the arm cannot reach, or a start at or
        beyond the singularity (theta_2 not in (0, pi)).
    """
    l1, l2, l3 = robot["l_1"], robot["l_2"], robot["l_3"]
    if "on_seam" in r.table:
        r.check_keys(["on_seam"])
        o = r.sub("on_seam", required=True)
        o.check_keys(["offset", "e0", "torch", "torch_angle", "torch_angle_deg", "e3_0", "e3_0_deg",
                      "platform_heading", "platform_heading_deg", "torch_in_platform", "theta", "theta_deg"])
        _exclusive(o, ("offset", "e0", "torch"), "where the torch starts")
        _exclusive(o, ("torch_angle", "torch_angle_deg", "e3_0", "e3_0_deg"), "the torch's start heading")
        _exclusive(o, ("theta", "theta_deg", "platform_heading", "platform_heading_deg"), "the arm's pose")
        _exclusive(o, ("theta", "theta_deg", "torch_in_platform"), "the arm's pose")
        for key in ("offset", "e0", "torch"):
            if key in o.table and not _numbers(o.table[key], 2):
                raise o.err(key, f"expected two finite numbers in m, found {o.table[key]!r}")
        x_R, y_R, phi_R, _ = seam.at(s_0)
        c, s = math.cos(phi_R), math.sin(phi_R)
        if "e3_0" in o.table or "e3_0_deg" in o.table:
            torch_angle = 0.5 * math.pi - o.angle("e3_0")       # e_3 = phi_R - phi_E
        else:
            torch_angle = o.angle("torch_angle", 0.5 * math.pi)
        phi_E = phi_R + torch_angle - 0.5 * math.pi
        if "torch" in o.table:                                   # a world point
            x_E, y_E = (float(v) for v in o.table["torch"])
        elif "e0" in o.table:                                    # eq. (8): (e_1, e_2) = Rot(-phi_E)(R - E)
            e1, e2 = (float(v) for v in o.table["e0"])
            cE, sE = math.cos(phi_E), math.sin(phi_E)
            x_E, y_E = x_R - (cE * e1 - sE * e2), y_R - (sE * e1 + cE * e2)
        else:                                                    # R + offset (along, left) in the seam frame
            off = o.table.get("offset", [0.0, 0.0])
            x_E, y_E = x_R + c * off[0] - s * off[1], y_R + s * off[0] + c * off[1]
        if "theta" in o.table or "theta_deg" in o.table:         # joints fixed: solve for the platform pose
            theta = _joints(o)
            tip = arm.forward(*theta, l1, l2, l3)
            phi_P = phi_R + torch_angle - tip[2]
        else:
            tip = o.table.get("torch_in_platform", list(arm.forward(*contract.THETA_0, l1, l2, l3)[:2]))
            if not _numbers(tip, 2):
                raise o.err("torch_in_platform", f"expected [x, y] in m (finite numbers), found {tip!r}")
            phi_P = phi_R + o.angle("platform_heading", 0.0)
            psi = phi_R + torch_angle - phi_P           # torch direction in frame 1
            try:
                theta = arm.inverse(tip[0], tip[1], psi, l1, l2, l3)
            except arm.UnreachableError as exc:
                raise o.err("torch_in_platform", f"the arm cannot put the torch there: {exc}") from None
        cp, sp = math.cos(phi_P), math.sin(phi_P)
        x_P, y_P = x_E - (cp * tip[0] - sp * tip[1]), y_E - (sp * tip[0] + cp * tip[1])
    else:
        r.check_keys(["x_P", "y_P", "phi_P", "phi_P_deg", "theta", "theta_deg"])
        x_P, y_P, phi_P = r.number("x_P"), r.number("y_P"), r.angle("phi_P")
        theta = _joints(r)
    margin = math.radians(SINGULARITY_MARGIN_DEG)
    if not margin < theta[1] < math.pi - margin:
        raise r.err("", f"theta_2 = {math.degrees(theta[1]):.2f} deg: the arm starts at, beyond or within "
                        f"{SINGULARITY_MARGIN_DEG:g} deg of the singularity, where it can flip to the other "
                        f"elbow branch (expected {SINGULARITY_MARGIN_DEG:g} < theta_2 < "
                        f"{180 - SINGULARITY_MARGIN_DEG:g} deg)")
    return {"x_P": x_P, "y_P": y_P, "phi_P": phi_P, "theta": tuple(theta)}


def check_start_in_range(sc: "Scenario") -> None:
    """Check that the torch starts within the sensor's measuring range of R(s0).

    Parameters
    ----------
    sc : Scenario
        The assembled scenario (a replacement sensor is not checked).

    Raises
    ------
    ScenarioError
        When the torch starts farther than ``range_max`` from R(s0).
    """
    sensor = sc.components["sensor"]
    if sensor.fmu is not None:        # a replacement sensor has its own idea of its range
        return
    range_max = sensor.parameters.get("range_max", contract.ROLES["sensor"].defaults()["range_max"])
    st, rb = sc.start, sc.robot
    th_1, th_2, th_3 = st["theta"]
    x_E, y_E, _ = arm.world_torch(st["x_P"], st["y_P"], st["phi_P"], th_1, th_2, th_3, rb["l_1"], rb["l_2"], rb["l_3"])
    x_R, y_R, _, _ = sc.seam.at(sc.s_0)
    d = math.hypot(x_R - x_E, y_R - y_E)
    if d > range_max:
        raise ScenarioError(f"{sc.path}: start: the torch starts {1e3 * d:.1f} mm from the seam point R(s0) = "
                            f"({x_R:.4f}, {y_R:.4f}) m, beyond the sensor's measuring range range_max = "
                            f"{1e3 * range_max:g} mm (components.sensor.parameters.range_max)")


def check_start_side(sc: "Scenario") -> None:
    """Check that a seam_standoff platform starts with both wheels on its side of the seam (docs/model.md §6.8).

    The planned placement (checked with the platform controller's parameters) keeps the wheels off
    the seam from a start on the platform's side; a platform that starts across the seam would
    have to drive over it.

    Parameters
    ----------
    sc : Scenario
        The assembled scenario (a replacement platform controller is not checked).

    Raises
    ------
    ScenarioError
        Naming the wheel, its clearance and the seam position nearest it, and a start that works.
    """
    comp = sc.components["platform_controller"]
    if comp.fmu is not None or comp.shipped != "platform_controller":
        return
    p = {**contract.ROLES["platform_controller"].defaults(), **sc.parameters("platform_controller")}
    if p["mode"] != "seam_standoff":
        return
    side = SIDES.get(p["side"], -1.0)
    st, b = sc.start, sc.robot["b"]
    nx, ny = -math.sin(st["phi_P"]), math.cos(st["phi_P"])
    index = SeamIndex(sc.seam)
    for wheel, sign in (("right", -1.0), ("left", 1.0)):
        x, y = st["x_P"] + sign * b * nx, st["y_P"] + sign * b * ny
        d, s = index.distance(x, y, side, reach=10.0)
        if s == 0.0:        # behind the seam's start: its side of the start tangent's extension
            x0, y0, phi0, _ = sc.seam.at(0.0)
            lat = -math.sin(phi0) * (x - x0) + math.cos(phi0) * (y - y0)
            d = math.copysign(abs(d), side * lat)
        if d < 0.0:
            hint = (f'start.on_seam.torch_in_platform = [{LEFT_TORCH_IN_PLATFORM[0]:.2f}, '
                    f'{LEFT_TORCH_IN_PLATFORM[1]:.2f}] puts the platform on the left'
                    if p["side"] == "left" else 'start.on_seam (the Table 2 pose) puts it on the right')
            xs, ys = sc.seam.at(s)[:2]
            raise ScenarioError(f"{sc.path}: start: the platform (side = \"{p['side']}\") starts with its {wheel} "
                                f"wheel {1e3 * -d:.0f} mm across the seam, nearest s = {s:.3f} m (x = {xs:.3f} m, "
                                f"y = {ys:.3f} m): it would drive over the seam; {hint}")
