"""Loading a scenario: the file's tables checked and assembled into a :class:`Scenario`.

:func:`load` reads a TOML file; :meth:`Scenario.with_overrides` changes
dotted keys of the same tables (``"run.step"``,
``"components.platform_controller.parameters.k_phi"``) and checks the result
exactly as a file, with the same messages.  The command line's ``--step``,
``--stop``, ``--scheme`` and ``--set KEY=VALUE``, the benchmarks and the
tests all override scenarios this way.
"""
from __future__ import annotations

import copy
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from .. import contract
from ..build import shipped_components
from ..laws.seam import Seam
from ..laws.standoff import THETA_1_LIMITS
from ..laws.timing import DWELL_SETTLE, OMEGA_DWELL, TimeLaw, default_omega_dwell
from ..observers import interval_steps
from ..paths import SCENARIO_DIR
from ..schemes import SCHEMES
from ..system import System
from .case2_check import check_case2_path
from .errors import Reader, ScenarioError, parse_toml
from .seams import MAX_SEAM_LENGTH, MIN_SEAM_LENGTH, read_seam
from .start import check_start_in_range, check_start_side, read_start
from .tables import read_events, read_quality
from .wiring import Component, build_system, check_parameters, role_parameters

__all__ = ["Scenario", "load", "from_data", "shipped_names", "shipped_or_path", "TOP_KEYS", "ROBOT_KEYS",
           "ROBOT_RANGE_M"]

TOP_KEYS = ("name", "description", "seam", "weld", "start", "robot", "components", "connections", "run", "quality",
            "events")
"""The top-level keys a scenario file may have."""
OMEGA_DWELL_MAX = 5.0              # rad/s: ten times the default; more is deg/s given as rad/s
"""The fastest turn of the reference a scenario may set [rad/s] (``weld.omega_dwell``)."""
DWELL_SETTLE_MAX = 60.0            # s: a minute's stop at each corner; more is ms given as s
"""The longest stop after a corner's turn a scenario may set [s] (``weld.dwell_settle``)."""
WELD_SPEED_MAX = 0.05              # m/s: 3 m/min, beyond mechanised arc welding; more is a units typo
"""The fastest welding speed a scenario may set [m/s] (``weld.speed``)."""
ROBOT_LENGTHS = ("l_1", "l_2", "l_3", "b", "r")
"""The lengths of the ``[robot]`` table [m]."""
ROBOT_KEYS = ROBOT_LENGTHS + ("omega_W_max",)
"""The keys of the ``[robot]`` table (lengths [m]; ``omega_W_max``: the wheels' speed limit [rad/s])."""
ROBOT_RANGE_M = (0.001, 10.0)
"""The plausible range of every ``[robot]`` length [m]."""
_ROBOT_DEFAULTS = {"l_1": contract.L_1, "l_2": contract.L_2, "l_3": contract.L_3, "b": contract.B,
                   "r": contract.R_WHEEL, "omega_W_max": contract.OMEGA_W_MAX}


@dataclass
class Scenario:
    """Everything about a run, checked.

    Attributes
    ----------
    name : str
        Names the output directory.
    path : Path
        The scenario file (relative files in it are resolved against its folder).
    description : str
    seam : Seam
    v_weld : float
        Welding speed [m/s].
    s_0 : float
        Arc length of the reference point at t = 0 [m].
    robot : dict
        l_1, l_2, l_3, b, r [m].
    start : dict
        x_P, y_P [m], phi_P [rad], theta (3 joint angles [rad]).
    components : dict
        role -> :class:`~weldcosim.scenario.wiring.Component`.
    connections : list
        Extra connections (src 'inst.var', dst 'inst.var', delayed).
    step, stop : float
        Communication step H and stop time [s].
    scheme : str
        A name in :data:`weldcosim.schemes.SCHEMES`.
    output_interval : float or None
        Recording interval [s] (None: the runner's default).
    outputs : list or None
        Outputs to record (None: all).
    seam_fit : dict or None
        For measured seams: how well the curve fits the points.
    quality : Quality or None
        The weld tolerances (``[quality]``, :mod:`weldcosim.verdict`; None: the defaults).
    events : list of Event
        Faults and events during the run (``[[events]]``, :mod:`weldcosim.events`).
    data : dict
        The tables as read (what :meth:`with_overrides` changes).
    overrides : dict
        The dotted keys changed since the file was read.
    """
    name: str
    path: Path
    description: str
    seam: Seam
    v_weld: float
    s_0: float
    robot: dict
    start: dict
    components: dict
    connections: list
    step: float
    stop: float
    scheme: str
    output_interval: float | None
    outputs: list | None
    seam_fit: dict | None = None
    quality: Any = None
    events: list = field(default_factory=list)
    data: dict = field(default_factory=dict, repr=False)
    overrides: dict = field(default_factory=dict)
    omega_dwell: float = OMEGA_DWELL
    dwell_settle: float = DWELL_SETTLE

    @property
    def time_law(self) -> TimeLaw:
        """The reference's time law s(t) of this run (docs/model.md §7.2).

        Returns
        -------
        TimeLaw
        """
        return self.seam.time_law(self.s_0, self.v_weld, self.omega_dwell, self.dwell_settle)

    @property
    def label(self) -> str:
        """How messages name this scenario: the file, and the keys overridden.

        Returns
        -------
        str
        """
        if not self.overrides:
            return str(self.path)
        return f"{self.path} (overridden: {', '.join(self.overrides)})"

    def with_overrides(self, overrides: Mapping[str, Any]) -> "Scenario":
        """A new scenario with dotted keys of its tables changed, checked like a file.

        Parameters
        ----------
        overrides : mapping of str to value
            ``{"run.step": 0.001, "components.platform_controller.parameters.k_phi": 0.4,
            "seam.segments[1].radius": 0.05}``; a value None removes the key
            (its default applies).  Values have the types a TOML file would give.

        Returns
        -------
        Scenario

        Raises
        ------
        ScenarioError
            Naming the file, the overridden keys, and what is wrong — the
            same message the file itself would give.
        """
        data = copy.deepcopy(self.data)
        done = dict(self.overrides)
        for key, value in overrides.items():
            _set_dotted(data, key, value, self.path)
            done[key] = value
        return from_data(data, self.path, done)

    def curvature_jump_times(self) -> list[float]:
        """Times at which the reference point passes a jump of the seam's curvature.

        Returns
        -------
        list of float
            [s], after the start.
        """
        times = []
        for (_, _, k_end), (_, k_start, _), s in zip(self.seam.segments, self.seam.segments[1:],
                                                      self.seam.junctions[1:]):
            if abs(k_end - k_start) > 1e-9 and s > self.s_0:
                times.append(self.time_law.time_at(s))
        return times

    def derived_values(self) -> dict:
        """The values the contract's derived parameters take.

        Returns
        -------
        dict
            ``Variable.source`` (``"robot.l_1"``, ``"start.x_P"``, ``"seam"``, ...) -> value.
        """
        th = self.start["theta"]
        values = {f"robot.{k}": v for k, v in self.robot.items()}
        values.update({"start.x_P": self.start["x_P"], "start.y_P": self.start["y_P"],
                       "start.phi_P": self.start["phi_P"], "start.theta_1": th[0], "start.theta_2": th[1],
                       "start.theta_3": th[2], "seam": self.seam.to_json(), "weld.speed": self.v_weld,
                       "weld.s0": self.s_0, "weld.omega_dwell": self.omega_dwell,
                       "weld.dwell_settle": self.dwell_settle, "run.step": self.step,
                       "run.scheme": self.scheme})
        values.update(zip(("quality.theta_1_min", "quality.theta_1_max"), self.theta_1_verdict_range()))
        return values

    def theta_1_verdict_range(self) -> tuple[float, float]:
        """The joint-1 range the verdict checks [rad]: the tighter of ``quality.theta_1_limits_deg`` and
        the plant's ``theta_1_min``/``theta_1_max`` (as ``results.ReportContext.joint_limits_deg``).

        Returns
        -------
        (float, float)
        """
        plant = {**contract.ROLES["plant"].defaults(), **self.components["plant"].parameters}
        q_lo, q_hi = THETA_1_LIMITS if self.quality is None else (math.radians(a) for a in self.quality.theta_1_limits_deg)
        return max(float(plant["theta_1_min"]), q_lo), min(float(plant["theta_1_max"]), q_hi)

    def parameters(self, role: str, declared: set[str] | None = None) -> dict:
        """FMU parameters of ``role`` (see :func:`~weldcosim.scenario.wiring.role_parameters`).

        Parameters
        ----------
        role : str
            A role of the contract.
        declared : set of str, optional
            The parameters a replacement FMU declares.

        Returns
        -------
        dict
            Parameter name -> value.
        """
        return role_parameters(self, role, declared)

    def system(self, fmu_dir: str | Path | None = None) -> System:
        """The connected :class:`~weldcosim.system.System` of this scenario.

        Parameters
        ----------
        fmu_dir : str or Path, optional
            Where the built-in FMUs are.

        Returns
        -------
        System

        Raises
        ------
        ScenarioError
            See :func:`~weldcosim.scenario.wiring.build_system`.
        """
        return build_system(self, fmu_dir)


_PART = re.compile(r"^([A-Za-z0-9_\-]+)((?:\[\d+\])*)$")


def _set_dotted(data: dict, key: str, value: Any, path: Path) -> None:
    """Set ``data[a][b][i]...`` for the dotted key ``a.b[i]``; None removes it."""
    if not isinstance(key, str) or not key:
        raise ScenarioError(f"{path}: override {key!r}: expected a dotted key such as 'run.step'")
    steps: list[str | int] = []
    for part in key.split("."):
        m = _PART.match(part)
        if not m:
            raise ScenarioError(f"{path}: override '{key}': '{part}' is not a key (expected names and [index])")
        steps.append(m.group(1))
        steps += [int(i) for i in re.findall(r"\[(\d+)\]", m.group(2))]
    node: Any = data
    for i, step in enumerate(steps[:-1]):
        where = key if i == len(steps) - 2 else ".".join(str(s) for s in steps[:i + 1])
        if isinstance(step, int):
            if not isinstance(node, list) or step >= len(node):
                raise ScenarioError(f"{path}: override '{key}': no element [{step}] "
                                    f"({'not a list' if not isinstance(node, list) else f'{len(node)} elements'})")
            node = node[step]
        else:
            if not isinstance(node, dict):
                raise ScenarioError(f"{path}: override '{key}': {where} is not a table")
            node = node.setdefault(step, {}) if not isinstance(steps[i + 1], int) else node.get(step)
            if node is None:
                raise ScenarioError(f"{path}: override '{key}': {step} is not set, so it has no elements")
    last = steps[-1]
    if isinstance(last, int):
        if not isinstance(node, list) or last >= len(node):
            raise ScenarioError(f"{path}: override '{key}': no element [{last}]")
        node[last] = value
    elif not isinstance(node, dict):
        raise ScenarioError(f"{path}: override '{key}': its parent is not a table")
    elif value is None:
        node.pop(last, None)
    else:
        node[last] = value


def shipped_names() -> list[str]:
    """The names of the shipped scenarios (``weldcosim scenarios`` lists them).

    Returns
    -------
    list of str
        Sorted, without ``.toml``.
    """
    return sorted(p.stem for p in Path(SCENARIO_DIR).glob("*.toml"))


def shipped_or_path(text: str | Path) -> Path:
    """A scenario file, or the shipped scenario of that name when no such file exists.

    Parameters
    ----------
    text : str or Path
        A path, or a shipped scenario's name (``paper_case1``).

    Returns
    -------
    Path
        The file (a path that does not exist stays as given; the loader says so).
    """
    path = Path(text)
    if path.is_file() or path.parent != Path(".") or path.suffix:
        return path
    shipped = Path(SCENARIO_DIR) / f"{path.name}.toml"
    return shipped if shipped.is_file() else path


def load(path: str | Path, pre_run: bool = True) -> Scenario:
    """Read and check a scenario file (or a shipped scenario given by name).

    Parameters
    ----------
    path : str or Path
        A TOML file (format: ``docs/scenarios.md``), or the name of a shipped scenario
        (``paper_case1``) when no file of that name exists.
    pre_run : bool
        Also the pre-run checks (:func:`from_data`); False: its tables only (a listing).

    Returns
    -------
    Scenario

    Raises
    ------
    ScenarioError
        Naming the file, the key, what was expected and what was found.
    """
    path = shipped_or_path(path)
    if not path.is_file():
        raise ScenarioError(f"{path}: scenario file not found (nor is it a shipped scenario's name: "
                            f"weldcosim scenarios lists them)")
    try:
        data = parse_toml(path.read_text(encoding="utf-8-sig"), path)     # a BOM is accepted
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"{path}: not a UTF-8 text file ({exc.reason} at byte {exc.start}); "
                            f"expected a TOML scenario") from None
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read the scenario file ({exc.strerror or exc})") from None
    return from_data(data, path, pre_run=pre_run)


def from_data(data: dict, path: str | Path, overrides: Mapping[str, Any] | None = None,
              pre_run: bool = True) -> Scenario:
    """Check the tables of a scenario (as :func:`load` reads them) and assemble it.

    Parameters
    ----------
    data : dict
        The TOML tables.
    path : str or Path
        The file they come from (messages name it; relative files are resolved against its folder).
    overrides : mapping, optional
        The dotted keys changed from the file (named in messages).
    pre_run : bool
        Also the pre-run checks: every component's parameters (the seam_standoff plan among them), the
        start, and the platform's predicted path (docs/model.md §6.8, §6.9). False: the tables read and
        assembled only, seconds less for a scenario whose platform plans (a listing; not for a run).

    Returns
    -------
    Scenario

    Raises
    ------
    ScenarioError
        Naming the file, the key, what was expected and what was found.
    """
    path = Path(path)
    overrides = dict(overrides or {})
    label = f"{path} (overridden: {', '.join(overrides)})" if overrides else str(path)
    top = Reader(path, data, label=label)
    top.check_keys(TOP_KEYS)
    name = top.string("name", path.stem)
    if not re.fullmatch(r"[A-Za-z0-9_][A-Za-z0-9_.-]*", name):
        raise top.err("name", f"expected letters, digits, '_', '-' or '.' (it names the output "
                              f"directory), found {name!r}")
    description = top.string("description", "")

    seam, fit = read_seam(top.sub("seam", required=True))

    weld = top.sub_or_empty("weld")
    _check_seam_length(top, seam)
    weld.check_keys(["speed", "s0", "omega_dwell", "dwell_settle"])
    v_weld = weld.number("speed", contract.V_WELD, positive=True)
    if v_weld > WELD_SPEED_MAX:
        raise weld.err("speed", f"expected a welding speed in m/s, at most {WELD_SPEED_MAX:g} m/s "
                                f"({1e3 * WELD_SPEED_MAX:g} mm/s), found {v_weld:g} m/s: is it in mm/s? "
                                f"{v_weld:g} mm/s is {v_weld / 1e3:g} m/s")
    s_0 = weld.number("s0", 0.0, nonneg=True)
    omega_dwell = weld.number("omega_dwell", OMEGA_DWELL, positive=True)
    if omega_dwell > OMEGA_DWELL_MAX:
        raise weld.err("omega_dwell", f"expected a yaw rate in rad/s, at most {OMEGA_DWELL_MAX:g} rad/s "
                                      f"(docs/model.md §7.2), found {omega_dwell:g}: is it in deg/s?")
    dwell_settle = weld.number("dwell_settle", DWELL_SETTLE, nonneg=True)
    if dwell_settle > DWELL_SETTLE_MAX:
        raise weld.err("dwell_settle", f"expected a stop in s of at most {DWELL_SETTLE_MAX:g} s at each corner, "
                                       f"found {dwell_settle:g}")
    if s_0 >= seam.length:
        raise weld.err("s0", f"expected an arc length before the seam end ({seam.length:.4f} m), found {s_0}")

    robot_r = top.sub_or_empty("robot")
    robot_r.check_keys(list(ROBOT_KEYS))
    robot = {k: robot_r.number(k, _ROBOT_DEFAULTS[k], positive=True) for k in ROBOT_KEYS}
    for k in ROBOT_LENGTHS:
        v = robot[k]
        if not ROBOT_RANGE_M[0] <= v <= ROBOT_RANGE_M[1]:
            raise robot_r.err(k, f"expected a length of {1e3 * ROBOT_RANGE_M[0]:g} mm to {ROBOT_RANGE_M[1]:g} m "
                                 f"(a mobile manipulator), found {v!r} m")

    start = read_start(top.sub("start", required=True), seam, s_0, robot)
    components = _components(top)
    connections = _connections(top, data)

    run = top.sub_or_empty("run")
    run.check_keys(["step", "stop", "scheme", "output_interval", "outputs"])
    step = run.number("step", 0.01, positive=True)
    scheme = run.string("scheme", "gauss-seidel", list(SCHEMES))
    if "omega_dwell" not in weld.table:       # the step's and coupling's default (docs/model.md §7.2)
        omega_dwell = default_omega_dwell(step, scheme == "jacobi", bool(seam.corners))
    stop = run.number("stop", seam.time_law(s_0, v_weld, omega_dwell, dwell_settle).end_time, positive=True)
    interval = run.number("output_interval", None, positive=True) if "output_interval" in run.table else None
    outputs = run.table.get("outputs")
    if outputs is not None and (not isinstance(outputs, list) or not all(isinstance(o, str) for o in outputs)):
        raise run.err("outputs", f"expected a list of 'instance.variable' strings, found {outputs!r}")
    if interval is not None:
        try:
            interval_steps(interval, step)
        except ValueError as exc:
            raise run.err("output_interval", str(exc)) from None
    quality = read_quality(top.sub_or_empty("quality"))
    events = read_events(top, data.get("events", []))
    for i, ev in enumerate(events):
        if ev.at >= stop:
            raise top.err(f"events[{i}].at", f"expected a time before the stop time {stop:g} s, found {ev.at:g}")
    sc = Scenario(name, path, description, seam, v_weld, s_0, robot, start, components, connections,
                  step, stop, scheme, interval, outputs, fit, quality, events, data, overrides, omega_dwell,
                  dwell_settle)
    if pre_run:
        check_parameters(sc)
        check_start_in_range(sc)
        check_start_side(sc)
        check_case2_path(sc)
    return sc


def _check_seam_length(top: Reader, seam: Seam) -> None:
    """Refuse a seam whose length is a units typo (mm given as m, or m read as mm), naming the key."""
    if MIN_SEAM_LENGTH <= seam.length <= MAX_SEAM_LENGTH:
        return
    table = top.table.get("seam", {})
    segs = table.get("segments") if isinstance(table, dict) else None
    key = "seam"
    if isinstance(segs, list) and segs and seam.length > MAX_SEAM_LENGTH:
        lengths = [abs(float(g.get("length", 0.0))) if isinstance(g, dict) and isinstance(g.get("length"), (int, float))
                   else 0.0 for g in segs]
        key = f"seam.segments[{int(max(range(len(lengths)), key=lengths.__getitem__))}].length"
    if seam.length > MAX_SEAM_LENGTH:
        msg = (f"the seam is {seam.length:g} m long, more than {MAX_SEAM_LENGTH:g} m: lengths are in metres "
               f"(is it in mm? {seam.length:g} mm is {seam.length / 1e3:g} m)")
    else:
        msg = (f"the seam is {1e3 * seam.length:.3g} mm long, shorter than {1e3 * MIN_SEAM_LENGTH:g} mm: lengths "
               f"are in metres (a measured file in metres declared unit = \"mm\"?)")
    raise ScenarioError(f"{top.label}: {key}: {msg}")


def _components(top: Reader) -> dict:
    components = {role: Component(role, None) for role in contract.ROLES}
    comps_r = top.sub("components")
    if comps_r is not None:
        comps_r.check_keys(list(contract.ROLES))
        for role in comps_r.table:
            c = comps_r.sub(role, required=True)
            c.check_keys(["fmu", "component", "parameters"])
            fmu = c.file("fmu") if "fmu" in c.table else None
            shipped = _shipped(c, role) if "component" in c.table else None
            if fmu is not None and shipped is not None:
                raise c.err("component", "give either fmu (a file) or component (a shipped one), not both")
            params = c.sub("parameters")
            components[role] = Component(role, fmu, _degrees_to_radians(params, role) if params else {}, shipped)
    return components


def _degrees_to_radians(params: Reader, role: str) -> dict:
    # a parameter in rad may be given as NAME_deg (theta_1_max_deg = 170): converted here, once
    rad = {v.name for v in contract.ROLES[role].variables if v.causality == "parameter" and v.unit == "rad"}
    out = {}
    for k, v in params.table.items():
        base = k[:-4] if k.endswith("_deg") else None
        if base is not None and base in rad:
            out[base] = params.angle(base)       # raises when NAME is given too
        else:
            out[k] = v
    return out


def _shipped(c: Reader, role: str) -> str:
    name = c.string("component")
    found = shipped_components()
    if found.get(name) != role:
        fits = [n for n, r in found.items() if r == role]
        what = "is no shipped component" if name not in found else f"plays the role '{found[name]}'"
        raise c.err("component", f"'{name}' {what}; shipped for '{role}': {', '.join(fits)}")
    return name


def _connections(top: Reader, data: dict) -> list:
    connections: list[tuple[str, str, bool]] = []
    conns = data.get("connections", [])
    if not isinstance(conns, list):
        raise top.err("connections", "expected an array of tables [[connections]] with from, to, delayed")
    for i, c in enumerate(conns):
        if not isinstance(c, dict):
            raise top.err(f"connections[{i}]", f"expected a table, found {c!r}")
        r = Reader(top.path, c, f"connections[{i}]", top.label)
        r.check_keys(["from", "to", "delayed"])
        delayed = c.get("delayed", False)
        if not isinstance(delayed, bool):
            raise r.err("delayed", f"expected true or false, found {delayed!r}")
        to = r.string("to")
        if any(existing[1] == to for existing in connections):
            raise r.err("to", f"a second connection into {to}: an input takes one connection")
        connections.append((r.string("from"), to, delayed))
    return connections
