"""Scenario files: one TOML file says everything about a run.

A scenario names the seam, the welding speed, the start of the robot, which
FMU plays each role and with which parameters, extra connections, and the
run settings.  :func:`load` checks it all and returns a :class:`Scenario`;
every error names the file, the key, what was expected and what was found.
See ``docs/scenarios.md`` for the format.
"""
from __future__ import annotations

import csv
import difflib
import re
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from . import contract
from .laws import arm, parameters
from .laws.seam import Seam, SeamError
from .master import SCHEMES, MasterError, System, unit_of

from .paths import DEFAULT_SCENARIO, SCENARIO_DIR

ROBOT_KEYS = ("l_1", "l_2", "l_3", "b", "r")


class ScenarioError(ValueError):
    """A scenario file is wrong; the message names the file and the key."""


@dataclass
class Component:
    role: str
    fmu: Path | None            # None: the built-in FMU of the role
    parameters: dict = field(default_factory=dict)


@dataclass
class Scenario:
    name: str
    path: Path
    description: str
    seam: Seam
    v_weld: float
    s_0: float
    robot: dict
    start: dict                 # x_P, y_P, phi_P [m, rad], theta (3 rad)
    components: dict            # role -> Component
    connections: list           # (src 'inst.var', dst 'inst.var', delayed)
    step: float
    stop: float
    scheme: str
    output_interval: float | None
    outputs: list | None
    seam_fit: dict | None = None   # for measured seams: how well the curve fits the points

    def curvature_jump_times(self):
        """Times [s] at which the reference point passes a jump of the seam's curvature."""
        times = []
        for (_, _, k_end), (_, k_start, _), s in zip(self.seam.segments, self.seam.segments[1:],
                                                      self.seam.junctions[1:]):
            if abs(k_end - k_start) > 1e-9 and s > self.s_0:
                times.append((s - self.s_0) / self.v_weld)
        return times

    def parameters(self, role, declared=None):
        """FMU parameters of ``role``: derived ones (seam, start, robot), then the scenario's own.

        ``declared``: the parameter names a replacement FMU has; derived parameters it
        lacks are left out (the scenario's own are always passed, and must exist).
        """
        names = declared if declared is not None else {v.name for v in contract.ROLES[role].by_causality("parameter")}
        p = dict(self.robot)
        if role == "plant":
            p.update(x_P0=self.start["x_P"], y_P0=self.start["y_P"], phi_P0=self.start["phi_P"],
                     theta_1_0=self.start["theta"][0], theta_2_0=self.start["theta"][1],
                     theta_3_0=self.start["theta"][2])
        elif role == "sensor":
            p.update(seam=self.seam.to_json(), v_weld=self.v_weld, s_0=self.s_0)
        p = {k: v for k, v in p.items() if k in names}
        p.update(self.components[role].parameters)
        return p

    def system(self, fmu_dir=None):
        """The connected :class:`~weldcosim.master.System` of this scenario."""
        from .build import DEFAULT_OUT, fmu_path
        system = System()
        for role, comp in self.components.items():
            path = comp.fmu or fmu_path(role, fmu_dir or DEFAULT_OUT)
            try:
                inst = system.add(role, path)
                declared = None
                if comp.fmu is not None:
                    check_contract(inst, role, self.path)
                    declared = {n for n, v in inst.variables.items() if v.causality == "parameter"}
                for k, v in self.parameters(role, declared).items():
                    inst.set_parameter(k, v)
            except MasterError as exc:
                raise ScenarioError(f"{self.path}: components.{role}: {exc}") from None
        try:
            for a, av, b, bv, delayed in contract.DEFAULT_CONNECTIONS:
                system.connect(f"{a}.{av}", f"{b}.{bv}", delayed)
            for src, dst, delayed in self.connections:
                system.connect(src, dst, delayed)
            system.order()
        except MasterError as exc:
            raise ScenarioError(f"{self.path}: connections: {exc}") from None
        for ref in self.outputs or []:
            try:
                inst, var = ref.split(".", 1)
                system.instance(inst).variable(var, ("output",))
            except (ValueError, MasterError) as exc:
                raise ScenarioError(f"{self.path}: run.outputs: '{ref}': "
                                    f"{exc if isinstance(exc, MasterError) else 'expected instance.variable'}") from None
        return system


def check_contract(inst, role, where=""):
    """Check that FMU instance ``inst`` can play ``role``: every contract input and
    output exists with the contract's causality, type and unit."""
    spec = contract.ROLES[role]
    problems = []
    for v in spec.variables:
        if v.causality == "parameter":
            continue
        got = inst.variables.get(v.name)
        if got is None:
            problems.append(f"missing {v.causality} {v.name} [{v.unit or '-'}]")
        elif got.causality != v.causality:
            problems.append(f"{v.name} is a {got.causality}, the contract needs an {v.causality}")
        elif got.type != v.type:
            problems.append(f"{v.name} is {got.type}, the contract needs {v.type}")
        elif unit_of(got) != v.unit:
            problems.append(f"{v.name} has unit {unit_of(got)!r}, the contract needs {v.unit!r}")
    if problems:
        raise MasterError(f"{inst.path} cannot play the role '{role}' (see docs/interfaces.md): " + "; ".join(problems))


# --- reading ---------------------------------------------------------------------------
class _Reader:
    """Typed access to a TOML table with errors that say file, key, expected, found."""

    def __init__(self, path, table, prefix=""):
        self.path, self.table, self.prefix = path, table, prefix

    def err(self, key, msg):
        where = f"{self.prefix}.{key}" if self.prefix and key else (key or self.prefix)
        return ScenarioError(f"{self.path}: {where}: {msg}")

    def check_keys(self, allowed):
        for k in self.table:
            if k not in allowed:
                close = difflib.get_close_matches(k, allowed, n=1)
                hint = f" (did you mean '{close[0]}'?)" if close else f"; allowed: {', '.join(allowed)}"
                raise self.err(k, f"unknown key{hint}")

    def number(self, key, default=None, positive=False, nonneg=False):
        if key not in self.table:
            if default is None:
                raise self.err(key, "missing; expected a number")
            return default
        v = self.table[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise self.err(key, f"expected a finite number, found {v!r}")
        if positive and v <= 0:
            raise self.err(key, f"expected a number > 0, found {v!r}")
        if nonneg and v < 0:
            raise self.err(key, f"expected a number >= 0, found {v!r}")
        return float(v)

    def angle(self, key, default=None):
        """``key`` [rad] or ``key_deg`` [deg]."""
        if key in self.table and f"{key}_deg" in self.table:
            raise self.err(key, f"give either {key} [rad] or {key}_deg [deg], not both")
        if f"{key}_deg" in self.table:
            return math.radians(self.number(f"{key}_deg"))
        return self.number(key, default)

    def string(self, key, default=None, choices=None):
        if key not in self.table:
            if default is None:
                raise self.err(key, "missing; expected a string")
            return default
        v = self.table[key]
        if not isinstance(v, str):
            raise self.err(key, f"expected a string, found {v!r}")
        if choices and v not in choices:
            close = difflib.get_close_matches(v, choices, n=1)
            raise self.err(key, f"expected one of {', '.join(choices)}, found {v!r}"
                                + (f" (did you mean '{close[0]}'?)" if close else ""))
        return v

    def sub(self, key, required=False):
        if key not in self.table:
            if required:
                raise self.err(key, "missing table")
            return None
        v = self.table[key]
        if not isinstance(v, dict):
            raise self.err(key, f"expected a table, found {v!r}")
        return _Reader(self.path, v, f"{self.prefix}.{key}" if self.prefix else key)

    def file(self, key):
        p = Path(self.string(key))
        p = p if p.is_absolute() else self.path.parent / p
        if not p.is_file():
            raise self.err(key, f"file {p} not found")
        return p


def load(path):
    """Read and check a scenario file; returns a :class:`Scenario`."""
    path = Path(path)
    if not path.is_file():
        raise ScenarioError(f"{path}: scenario file not found")
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: not valid TOML: {exc}") from None
    top = _Reader(path, data)
    top.check_keys(["name", "description", "seam", "weld", "start", "robot", "components", "connections", "run"])
    name = top.string("name", path.stem)
    if not re.fullmatch(r"[A-Za-z0-9_][A-Za-z0-9_.-]*", name):
        raise top.err("name", f"expected letters, digits, '_', '-' or '.' (it names the output "
                              f"directory), found {name!r}")
    description = top.string("description", "")

    seam_r = top.sub("seam", required=True)
    seam, fit = _seam(seam_r)

    weld = top.sub("weld") or _Reader(path, {}, "weld")
    weld.check_keys(["speed", "s0"])
    v_weld = weld.number("speed", 0.0075, positive=True)
    s_0 = weld.number("s0", 0.0, nonneg=True)
    if s_0 >= seam.length:
        raise weld.err("s0", f"expected an arc length before the seam end ({seam.length:.4f} m), found {s_0}")

    robot_r = top.sub("robot") or _Reader(path, {}, "robot")
    robot_r.check_keys(list(ROBOT_KEYS))
    defaults = {"l_1": contract.L_1, "l_2": contract.L_2, "l_3": contract.L_3, "b": contract.B, "r": contract.R_WHEEL}
    robot = {k: robot_r.number(k, defaults[k], positive=True) for k in ROBOT_KEYS}

    start = _start(top.sub("start", required=True), seam, s_0, robot)

    components = {role: Component(role, None) for role in contract.ROLES}
    comps_r = top.sub("components")
    if comps_r is not None:
        comps_r.check_keys(list(contract.ROLES))
        for role in comps_r.table:
            c = comps_r.sub(role)
            c.check_keys(["fmu", "parameters"])
            fmu = c.file("fmu") if "fmu" in c.table else None
            params = c.sub("parameters")
            components[role] = Component(role, fmu, dict(params.table) if params else {})

    connections = []
    conns = data.get("connections", [])
    if not isinstance(conns, list):
        raise top.err("connections", "expected an array of tables [[connections]] with from, to, delayed")
    for i, c in enumerate(conns):
        if not isinstance(c, dict):
            raise top.err(f"connections[{i}]", f"expected a table, found {c!r}")
        r = _Reader(path, c, f"connections[{i}]")
        r.check_keys(["from", "to", "delayed"])
        delayed = c.get("delayed", False)
        if not isinstance(delayed, bool):
            raise r.err("delayed", f"expected true or false, found {delayed!r}")
        to = r.string("to")
        if any(c[1] == to for c in connections):
            raise r.err("to", f"a second connection into {to}: an input takes one connection")
        connections.append((r.string("from"), to, delayed))

    run = top.sub("run") or _Reader(path, {}, "run")
    run.check_keys(["step", "stop", "scheme", "output_interval", "outputs"])
    step = run.number("step", 0.01, positive=True)
    stop = run.number("stop", (seam.length - s_0) / v_weld, positive=True)
    scheme = run.string("scheme", "gauss-seidel", SCHEMES)
    interval = run.number("output_interval", None, positive=True) if "output_interval" in run.table else None
    outputs = run.table.get("outputs")
    if outputs is not None and (not isinstance(outputs, list) or not all(isinstance(o, str) for o in outputs)):
        raise run.err("outputs", f"expected a list of 'instance.variable' strings, found {outputs!r}")
    if interval is not None:
        ratio = interval / step
        if ratio < 1 - 1e-9 or abs(ratio - round(ratio)) > 1e-6:
            raise run.err("output_interval", f"expected a multiple of the step {step:g} s, found {interval:g} s")
    sc = Scenario(name, path, description, seam, v_weld, s_0, robot, start, components, connections,
                  step, stop, scheme, interval, outputs, fit)
    _check_no_derived_overrides(sc)
    for role, comp in components.items():
        if comp.fmu is None:
            _check_builtin_parameters(sc, role)
    _check_start_in_range(sc)
    return sc


def _defaults(role):
    return {v.name: v.start for v in contract.ROLES[role].by_causality("parameter")}


DERIVED = {"x_P0": "start", "y_P0": "start", "phi_P0": "start", "theta_1_0": "start", "theta_2_0": "start",
           "theta_3_0": "start", "seam": "seam", "v_weld": "weld", "s_0": "weld",
           **{k: "robot" for k in ROBOT_KEYS}}
"""Parameters the scenario derives from its tables: set there, once for every FMU."""


def _check_no_derived_overrides(sc):
    for role, comp in sc.components.items():
        for k in comp.parameters:
            if k in DERIVED:
                raise ScenarioError(f"{sc.path}: components.{role}.parameters.{k}: set by the scenario's "
                                    f"[{DERIVED[k]}] table (for every FMU that has it); change it there")


def _check_builtin_parameters(sc, role):
    """The built-in FMU's parameters, with the checks the FMU itself applies (laws/parameters.py)."""
    spec = contract.ROLES[role]
    names = [v.name for v in spec.by_causality("parameter")]
    own = sc.components[role].parameters
    for k, v in own.items():
        key = f"components.{role}.parameters.{k}"
        if isinstance(v, int) and not isinstance(v, bool) and not -2**31 <= v < 2**31:
            raise ScenarioError(f"{sc.path}: {key}: {v} is beyond the 32-bit range of an FMI Integer")
        if k not in names:
            close = difflib.get_close_matches(k, names, n=1)
            hint = f" (did you mean '{close[0]}'?)" if close else f"; parameters: {', '.join(names)}"
            raise ScenarioError(f"{sc.path}: {key}: unknown parameter{hint}")
        want = spec.variable(k)
        kinds = {"String": (str,), "Integer": (int,), "Real": (int, float), "Boolean": (bool,)}[want.type]
        if not isinstance(v, kinds) or (want.type != "Boolean" and isinstance(v, bool)):
            raise ScenarioError(f"{sc.path}: {key}: expected {'an integer' if want.type == 'Integer' else 'a ' + ('string' if want.type == 'String' else 'number')}"
                                f"{' [' + want.unit + ']' if want.unit else ''}, found {v!r}")
    try:
        parameters.check(role, {**_defaults(role), **sc.parameters(role)})
    except parameters.ParameterError as exc:
        where = f"components.{role}.parameters.{exc.name}" if exc.name in own else \
            f"the {role}'s parameter {exc.name} (derived from [seam], [weld], [start] or [robot])"
        raise ScenarioError(f"{sc.path}: {where}: {exc}") from None


def _check_start_in_range(sc):
    """The torch must start within the sensor's measuring range of R(s0)."""
    sensor = sc.components["sensor"]
    if sensor.fmu is not None:        # a replacement sensor has its own idea of its range
        return
    range_max = sensor.parameters.get("range_max", _defaults("sensor")["range_max"])
    st, rb = sc.start, sc.robot
    x_E, y_E, _ = arm.world_torch(st["x_P"], st["y_P"], st["phi_P"], *st["theta"], rb["l_1"], rb["l_2"], rb["l_3"])
    x_R, y_R, _, _ = sc.seam.at(sc.s_0)
    d = math.hypot(x_R - x_E, y_R - y_E)
    if d > range_max:
        raise ScenarioError(f"{sc.path}: start: the torch starts {1e3 * d:.1f} mm from the seam point R(s0) = "
                            f"({x_R:.4f}, {y_R:.4f}) m, beyond the sensor's measuring range range_max = "
                            f"{1e3 * range_max:g} mm (components.sensor.parameters.range_max)")


def _seam(r, depth=0):
    if "file" in r.table:
        r.check_keys(["file"])
        p = r.file("file")
        if depth > 8:
            raise r.err("file", f"seam files refer to each other more than 8 deep (a cycle?) at {p}")
        try:
            data = tomllib.loads(p.read_text())
        except tomllib.TOMLDecodeError as exc:
            raise ScenarioError(f"{p}: not valid TOML: {exc}") from None
        return _seam(_Reader(p, data.get("seam", data), "seam"), depth + 1)
    if "csv" in r.table:
        r.check_keys(["csv", "smoothing", "spacing"])
        return measured_seam(r.file("csv"), r.number("smoothing", 1e-7, nonneg=True),
                             r.number("spacing", 0.005, positive=True), r)
    try:
        return Seam(r.table), None
    except SeamError as exc:
        raise ScenarioError(f"{r.path}: {exc}") from None


def measured_seam(csv_path, smoothing=1e-7, spacing=0.005, reader=None):
    """A seam from measured points (CSV with columns x, y in m).

    A smoothing parametric spline (scipy) is fitted through the points, and
    its curvature, sampled every ``spacing`` m of arc length, becomes a chain
    of clothoids: curvature piecewise linear and continuous, heading
    continuous.  ``smoothing`` is the spline's mean squared residual per
    point [m^2].  Returns (Seam, fit) where fit gives the largest and RMS
    distance from the points to the seam.
    """
    import numpy as np
    from scipy.interpolate import make_splprep

    where = f"{csv_path}"
    try:
        with open(csv_path, newline="", encoding="utf-8-sig") as fh:
            rows = [(i, row) for i, row in enumerate(csv.reader(fh), start=1) if any(c.strip() for c in row)]
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"{where}: cannot read: {exc}") from None
    if not rows or [c.strip().lower() for c in rows[0][1][:2]] != ["x", "y"]:
        raise ScenarioError(f"{where}: expected a header line 'x,y' (metres), found {rows[0][1] if rows else 'nothing'}")
    pts, lines = [], [i for i, _ in rows[1:]]
    for i, row in rows[1:]:
        try:
            x, y = float(row[0]), float(row[1])
        except (ValueError, IndexError):
            raise ScenarioError(f"{where}: line {i}: expected two numbers x,y, found {row!r}") from None
        if not (math.isfinite(x) and math.isfinite(y)):
            raise ScenarioError(f"{where}: line {i}: non-finite value {row!r}")
        pts.append((x, y))
    pts = np.array(pts)
    if len(pts) and np.abs(pts).max() > 50.0:
        raise ScenarioError(f"{where}: coordinates up to {np.abs(pts).max():g}: expected metres (is the file in mm?)")
    if len(pts) < 6:
        raise ScenarioError(f"{where}: expected at least 6 points, found {len(pts)}")
    d = np.hypot(*np.diff(pts, axis=0).T)
    if np.any(d == 0):
        raise ScenarioError(f"{where}: line {lines[int(np.argmin(d)) + 1]}: repeated point")
    gap = int(np.argmax(d))
    if d[gap] > 5.0 * np.median(d):
        raise ScenarioError(f"{where}: the points are not continuous: a gap of {1e3 * d[gap]:.1f} mm between "
                            f"lines {lines[gap]} and {lines[gap + 1]} (median spacing {1e3 * np.median(d):.1f} mm)")
    u = np.concatenate([[0], np.cumsum(d)])
    spl, _ = make_splprep(pts.T, u=u, k=5, s=smoothing * len(pts))
    # arc length of the spline, then curvature at equal arc-length spacing
    uu = np.linspace(0, u[-1], 20 * len(pts) + 1)
    dx, dy = spl(uu, 1)
    speed = np.hypot(dx, dy)
    s_of_u = np.concatenate([[0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(uu))])
    n = max(2, int(round(s_of_u[-1] / spacing)))
    s_k = np.linspace(0, s_of_u[-1], n + 1)
    u_k = np.interp(s_k, s_of_u, uu)
    (dx, dy), (ddx, ddy) = spl(u_k, 1), spl(u_k, 2)
    kappa = (dx * ddy - dy * ddx) / np.hypot(dx, dy) ** 3
    x0, y0 = spl(0.0)
    spec = {"x0": float(x0), "y0": float(y0), "phi0": float(math.atan2(dy[0], dx[0])),
            "segments": [{"type": "clothoid", "length": float(s_k[i + 1] - s_k[i]),
                          "kappa_start": float(kappa[i]), "kappa_end": float(kappa[i + 1])} for i in range(n)]}
    try:
        seam = Seam(spec)
    except SeamError as exc:
        msg = (f"the smoothed curve is too tight ({exc}): raise 'smoothing' (noisy points) or check the "
               f"points for a kink")
        raise (reader.err("smoothing", msg) if reader else ScenarioError(f"{where}: {msg}")) from None
    # how far the points are from the seam built this way
    samples = np.array([seam.at(s)[:2] for s in np.linspace(0, seam.length, 20 * n + 1)])
    dist = np.min(np.hypot(pts[:, None, 0] - samples[None, :, 0], pts[:, None, 1] - samples[None, :, 1]), axis=1)
    fit = {"points": int(len(pts)), "max_deviation_m": float(dist.max()), "rms_deviation_m": float(np.sqrt(np.mean(dist ** 2)))}
    if fit["max_deviation_m"] > 0.002:
        msg = (f"the smoothed seam passes {1e3 * fit['max_deviation_m']:.2f} mm from a measured point "
               f"(more than 2 mm): adjust 'smoothing' (larger smooths noise, smaller follows the points) or "
               f"'spacing', or check the points")
        raise (reader.err("smoothing", msg) if reader else ScenarioError(f"{where}: {msg}"))
    return seam, fit


def _numbers(val, n):
    return (isinstance(val, list) and len(val) == n
            and all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in val))


def _start(r, seam, s_0, robot):
    l1, l2, l3 = robot["l_1"], robot["l_2"], robot["l_3"]
    if "on_seam" in r.table:
        r.check_keys(["on_seam"])
        o = r.sub("on_seam")
        o.check_keys(["offset", "torch_angle", "torch_angle_deg", "platform_heading", "platform_heading_deg",
                      "torch_in_platform"])
        off = o.table.get("offset", [0.0, 0.0])
        tip = o.table.get("torch_in_platform", list(arm.forward(*contract.THETA_0, l1, l2, l3)[:2]))
        for key, val in (("offset", off), ("torch_in_platform", tip)):
            if not _numbers(val, 2):
                raise o.err(key, f"expected [x, y] in m (finite numbers), found {val!r}")
        torch_angle = o.angle("torch_angle", 0.5 * math.pi)
        heading = o.angle("platform_heading", 0.0)
        x_R, y_R, phi_R, _ = seam.at(s_0)
        c, s = math.cos(phi_R), math.sin(phi_R)
        # torch tip: R + offset (along, left) in the seam frame
        x_E, y_E = x_R + c * off[0] - s * off[1], y_R + s * off[0] + c * off[1]
        phi_P = phi_R + heading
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
        if "theta" in r.table and "theta_deg" in r.table:
            raise r.err("theta", "give either theta [rad] or theta_deg [deg], not both")
        key = "theta_deg" if "theta_deg" in r.table else "theta"
        th = r.table.get(key)
        if not _numbers(th, 3):
            raise r.err(key, f"expected three finite joint angles [theta_1, theta_2, theta_3], found {th!r}")
        theta = tuple(math.radians(x) if key == "theta_deg" else float(x) for x in th)
    if not 0.0 < theta[1] < math.pi:
        raise r.err("", f"theta_2 = {math.degrees(theta[1]):.2f} deg: the arm starts at or beyond the "
                        f"singularity (expected 0 < theta_2 < 180 deg)")
    return {"x_P": x_P, "y_P": y_P, "phi_P": phi_P, "theta": tuple(theta)}
