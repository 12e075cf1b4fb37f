"""``weldcosim check-fmu ROLE FMU``: whether a replacement FMU can play a role, and how it differs.

Beyond the static contract check that ``validate`` and ``run`` apply
(:func:`weldcosim.scenario.wiring.contract_problems`), it checks what only a
live instance shows:

* **dependencies measured** by perturbing each input and watching the
  outputs, before the first step and again after steps: an output that changes with an input it does not declare would
  read a one-step-old value in the loop (an error);
* **module collisions**: the Python module a pythonfmu FMU loads must not be
  one that the other FMUs or the host already hold (the second FMU would
  silently run the first one's code);
* **initialization mode**: outputs read in initialization mode equal those
  after it with the same inputs;
* **FMU state**: a saved state, restored, replays the same outputs bit for bit;
* **instantiation beside the other roles' FMUs** and a short closed-loop run
  against the built-in component, reporting the difference.

How to write a replacement that passes: ``docs/replacing.md``.
"""
from __future__ import annotations

import ctypes
import hashlib
import math
import shutil
import sys
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

from . import contract
from .laws import arm
from .paths import default_fmu_dir
from .safeio import ZIP_ERRORS, temp_dir

__all__ = ["Finding", "CheckReport", "measured_dependencies", "check_fmu"]


@dataclass
class Finding:
    """One result of a check.

    Attributes
    ----------
    level : str
        ``"error"``, ``"warning"`` or ``"ok"``.
    check : str
        Which check (``"contract"``, ``"dependencies"``, ``"modules"``, ...).
    message : str
        What was found, naming the variable.
    """
    level: str
    check: str
    message: str


@dataclass
class CheckReport:
    """Everything :func:`check_fmu` found.

    Attributes
    ----------
    role : str
    path : Path
    findings : list of Finding
    difference : dict
        From the closed-loop run: max |difference| of each compared output
        against the built-in component, and of the tracking distance [SI units].
    """
    role: str
    path: Path
    findings: list = field(default_factory=list)
    difference: dict = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """No errors.

        Returns
        -------
        bool
        """
        return not any(f.level == "error" for f in self.findings)

    def add(self, level: str, check: str, message: str) -> None:
        """Record a finding.

        Parameters
        ----------
        level : str
            ``"error"``, ``"warning"`` or ``"ok"``.
        check : str
            Which check.
        message : str
            What was found.
        """
        self.findings.append(Finding(level, check, message))

    def format(self) -> str:
        """The report as text, one line per finding.

        Returns
        -------
        str
        """
        lines = [f"check-fmu {self.role} {self.path}"]
        lines += [f"  {f.level.upper():7s} {f.check:14s} {f.message}" for f in self.findings]
        errors = sum(f.level == "error" for f in self.findings)
        warnings = sum(f.level == "warning" for f in self.findings)
        lines.append(f"{'FAILED' if errors else 'passed'}: {errors} error(s), {warnings} warning(s)")
        return "\n".join(lines)


class _Live:
    """One instance of an FMU through fmpy, for the live checks (FMI 3.0: through ``running3.Slave3``;
    the version's function names are :class:`~weldcosim.running.RunningFMU`'s)."""

    def __init__(self, inst, parameters=None):

        # fmpy: 0.2 s CPU (benchmarks/bench_imports.py), not for `check-fmu --help`
        from fmpy import calloc, extract, free
        from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                               fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)

        from .running import RunningFMU, fmpy_method
        self.method = fmpy_method
        self.md = inst.md
        self.unzip = extract(str(inst.path), unzipdir=temp_dir("fmu"))   # named: removed after a SIGKILL
        self.messages: list[str] = []       # the FMU's log: why a step was refused
        self.names = RunningFMU
        if inst.fmi_version == 3:
            from .running3 import RunningFMU3, Slave3  # fmpy: 0.2 s CPU, as above
            self.names = RunningFMU3
            self.fmu = Slave3(guid=self.md.guid, unzipDirectory=self.unzip,
                              modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName="check")
            self.fmu.instantiate(loggingOn=True, logMessage=lambda env, status, cat, msg: self.messages.append(
                msg.decode(errors="replace") if msg else ""))
            self._variables(parameters)
            return
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzip,
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName="check")
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = fmi2CallbackLoggerTYPE(
            lambda env, name, status, cat, msg: self.messages.append(msg.decode(errors="replace") if msg else ""))
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        try:
            from fmpy.logging import addLoggerProxy
            addLoggerProxy(ctypes.byref(self.callbacks))
        except Exception:
            pass
        self.fmu.instantiate(callbacks=self.callbacks, loggingOn=True)
        self._variables(parameters)

    def _variables(self, parameters):
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.outputs = [v.name for v in self.md.modelVariables if v.causality == "output" and v.type == "Real"]
        self.inputs = [v.name for v in self.md.modelVariables if v.causality == "input" and v.type == "Real"]
        types = {v.name: v.type for v in self.md.modelVariables}
        for name, value in (parameters or {}).items():     # the scenario's values for this role
            if name in self.vr:
                self.call("Set", types[name])([self.vr[name]], [value])

    def why(self):
        """The FMU's last log message ('' when it said nothing)."""
        useful = [m for m in self.messages if m and not m.startswith("Fatal py exception")] or self.messages
        return useful[-1] if useful else ""

    def call(self, verb, kind):
        """fmpy's typed get or set call (``verb`` ``"Get"``/``"Set"``) of a contract type."""
        return self.method(self.fmu, f"{self.names.FMI}{verb}{self.names.TYPES[kind][0]}")

    def state(self, op, *args):
        """An FMU-state call (``op`` a key of :attr:`RunningFMU.STATE`)."""
        return self.method(self.fmu, self.names.STATE[op])(*args)

    def get(self, names):
        return self.call("Get", "Real")([self.vr[n] for n in names])

    def set(self, values):
        self.call("Set", "Real")([self.vr[n] for n in values], list(values.values()))

    def close(self):
        try:
            self.fmu.terminate()
        finally:
            self.fmu.freeInstance()
            shutil.rmtree(self.unzip, ignore_errors=True)


def _operating_point(role):
    """Input values where every role's law is regular: the Table 2 start, errors of a few mm."""
    point = {v.name: float(v.start or 0.0) for v in contract.ROLES[role].by_causality("input")}
    point.update({"x_E": contract.E_0[0], "y_E": contract.E_0[1], "phi_E": math.radians(15.0),
                  "e_1": 0.003, "e_2": 0.002, "e_3": 0.05, "v_R": 0.0075, "omega_R": 0.01,
                  "v_P": 0.005, "omega_P": 0.01, "omega_rW": 0.2, "omega_lW": 0.3,
                  "dtheta_1": 0.01, "dtheta_2": 0.02, "dtheta_3": -0.01})
    return point


def measured_dependencies(live: "_Live", point: dict) -> dict[str, set[str]]:
    """Which inputs each output changes with, by perturbing each input in a live instance.

    Parameters
    ----------
    live : _Live
        An instance out of initialization mode, at the operating point.
    point : dict
        Input name -> value [SI units] to perturb around.

    Returns
    -------
    dict of str to set of str
        Output -> the inputs whose perturbation changed it.
    """
    deps: dict[str, set[str]] = {o: set() for o in live.outputs}
    base = live.get(live.outputs)
    for name in live.inputs:
        x = point.get(name, 0.0)
        live.set({name: x + 1e-4 * max(1.0, abs(x))})
        moved = live.get(live.outputs)
        live.set({name: x})
        for o, a, b in zip(live.outputs, base, moved):
            if a != b:
                deps[o].add(name)
    return deps


def _scenario_point(scenario):
    """The torch's start pose of a scenario, as the sensor's inputs (x_E, y_E [m], phi_E [rad])."""
    st, rb = scenario.start, scenario.robot
    x, y, _ = arm.forward(*st["theta"], rb["l_1"], rb["l_2"], rb["l_3"])
    c, s = math.cos(st["phi_P"]), math.sin(st["phi_P"])
    return {"x_E": st["x_P"] + c * x - s * y, "y_E": st["y_P"] + s * x + c * y,
            "phi_E": st["phi_P"] + sum(st["theta"]) - 0.5 * math.pi}


def _live_checks(report, inst, role, scenario=None):
    # fmpy: 0.2 s CPU (benchmarks/bench_imports.py) that `check-fmu --help` (it imports this module) does not pay
    from fmpy.fmi1 import FMICallException
    spec = contract.ROLES[role]
    point = _operating_point(role)
    params = None
    if scenario is not None:
        point.update(_scenario_point(scenario))
        declared = {n for n, v in inst.variables.items() if v.causality == "parameter"}
        params = scenario.parameters(role, declared)
    point = {k: v for k, v in point.items() if k in inst.variables}
    live = _Live(inst, params)
    try:
        _live_body(report, inst, spec, point, live)
    except FMICallException as exc:          # say why: the FMU's own message
        why = live.why()
        raise RuntimeError(f"{exc}" + (f"; the FMU says: {why}" if why else "") +
                           ("" if scenario is not None else " (checked with the FMU's own default parameters and "
                            "Table 2's operating point: --scenario checks it with a scenario's)")) from None
    finally:
        live.close()


def _live_body(report, inst, spec, point, live):
    """The live checks on an instance at the operating point (initialization, dependencies, FMU state)."""
    live.fmu.setupExperiment(startTime=0.0)
    live.fmu.enterInitializationMode()
    live.set({k: v for k, v in point.items() if k in live.inputs})
    in_init = live.get(live.outputs)
    live.fmu.exitInitializationMode()
    after = live.get(live.outputs)
    bad = [o for o, a, b in zip(live.outputs, in_init, after) if not (a == b or (math.isnan(a) and math.isnan(b)))]
    if bad:
        report.add("error", "initialization", f"outputs {', '.join(bad)} differ between initialization mode and "
                                              f"after it with the same inputs")
    else:
        report.add("ok", "initialization", "outputs in initialization mode equal those after it")
    measured = measured_dependencies(live, point)
    _state_replay(report, live)      # steps the instance: a dependency may appear only once it runs
    after_steps = measured_dependencies(live, point)
    later = {o: after_steps[o] - measured[o] for o in measured}
    measured = {o: measured[o] | after_steps[o] for o in measured}
    declared = inst.feedthrough
    for v in spec.by_causality("output"):
        if v.type != "Real" or v.name not in measured:
            continue
        hidden = sorted(measured[v.name] - declared.get(v.name, set()))
        if hidden:
            when = " after steps" if set(hidden) <= later[v.name] else ""
            report.add("error", "dependencies", f"output {v.name} changes when input(s) {', '.join(hidden)} "
                                                f"change{when}, but does not declare it (ModelStructure/"
                                                f"Outputs): in the loop it would read values one step old")
        unseen = sorted(set(v.depends) - measured[v.name])
        if unseen:
            report.add("warning", "dependencies", f"output {v.name}: no change measured with {', '.join(unseen)} "
                                                  f"at the operating point (the contract has the dependency)")
    if not any(f.check == "dependencies" and f.level == "error" for f in report.findings):
        report.add("ok", "dependencies", "every dependency measured by perturbing the inputs (before the "
                                         "first step and after steps) is declared")


def _state_replay(report, live, steps=20, h=0.01):
    if not live.md.coSimulation.canGetAndSetFMUstate:
        report.add("warning", "fmu-state", "canGetAndSetFMUstate is false: state save/restore not checked")
        return
    t = 0.0
    for _ in range(steps):
        live.fmu.doStep(t, h)
        t += h
    state = live.state("get")
    first = []
    for i in range(steps):
        live.fmu.doStep(t + i * h, h)
        first.append(live.get(live.outputs))
    live.state("set", state)
    again = []
    for i in range(steps):
        live.fmu.doStep(t + i * h, h)
        again.append(live.get(live.outputs))
    live.state("free", state)
    bad = sorted({o for a, b in zip(first, again) for o, x, y in zip(live.outputs, a, b) if x != y})
    if bad:
        report.add("error", "fmu-state", f"after restoring a saved state, outputs {', '.join(bad)} replay differently "
                                         f"(the state is incomplete, or the outputs depend on more than it)")
    else:
        report.add("ok", "fmu-state", f"a restored state replays {steps} steps bit for bit")


def _initial_checks(report, inst, role):
    """InitialUnknowns against the contract's initialization dependencies (``Variable.initial_depends``)."""
    spec = contract.ROLES[role]
    inputs = {v.name for v in spec.by_causality("input")}
    listed = {u.variable.name: {d.name for d in (u.dependencies or ())}
              for u in inst.md.initialUnknowns if u.variable is not None}
    bad = 0
    for v in spec.by_causality("output"):
        if v.name not in listed:
            continue
        allowed = set(v.depends if v.initial_depends is None else v.initial_depends)
        extra = sorted((listed[v.name] & inputs) - allowed)
        if extra:
            bad += 1
            report.add("error", "initialization", f"output {v.name} lists input(s) {', '.join(extra)} in its "
                                                  f"InitialUnknowns, which the contract leaves out at initialization "
                                                  f"(docs/interfaces.md): it closes a loop there, so a host that "
                                                  f"iterates the initialization (export, --scheme jacobi) finds no "
                                                  f"fixed point")
    if not bad:
        report.add("ok", "initialization", "InitialUnknowns list no input the contract leaves out at initialization")


def _module_checks(report, path, role, fmu_dir):
    from .build import built_module, fmu_path  # pythonfmu: 0.08 s CPU, not for `check-fmu --help`
    module = built_module(path)
    if module is None:
        report.add("ok", "modules", "not a pythonfmu FMU: no Python module to collide")
        return
    # every built-in, the role's own included: an edited copy under the built-in's module name would run
    # whichever code loaded first; the same name with the same content is the built-in itself
    own = _fmu_source(path, module)
    clash, same = [], []
    for r in contract.ROLES:
        p = fmu_path(r, fmu_dir)
        if built_module(p) == module:
            (same if _fmu_source(p, module) == own and r == role else clash).append((r, _fmu_source(p, module)))
    held = sys.modules.get(module)
    if clash:
        names = ", ".join(r for r, _ in clash)
        digests = ", ".join(_digest(src) for _, src in clash)
        report.add("error", "modules", f"its Python module '{module}' is also the one of the built-in {names} FMU, "
                                       f"with other code (module source sha256 {_digest(own)}, the built-in's "
                                       f"{digests}): in one process the second FMU silently runs the first one's "
                                       f"code (build it with 'weldcosim build-component', which names the module "
                                       f"after its content)")
    elif same:
        report.add("warning", "modules", f"its Python module '{module}' is the built-in {role}'s, with the same "
                                         f"code (sha256 {_digest(own)}): it is the built-in FMU")
    elif held is not None and _held_source(held) is None:      # an earlier FMU's extraction, since removed
        report.add("warning", "modules", f"its Python module '{module}' is already loaded in this process from "
                                         f"{getattr(held, '__file__', '(built in)')}, which is gone: its code "
                                         f"cannot be compared (the FMU runs the loaded one)")
    elif held is not None and _held_source(held) != _fmu_source(path, module):
        report.add("error", "modules", f"its Python module '{module}' is already loaded in this process from "
                                       f"{getattr(held, '__file__', '(built in)')} with other code: the FMU would "
                                       f"silently run that code (build it with 'weldcosim build-component')")
    else:
        report.add("ok", "modules", f"its Python module '{module}' collides with no other FMU's")


def _digest(source):
    return "unreadable" if source is None else hashlib.sha256(source).hexdigest()[:12]


def _held_source(module):
    try:
        return Path(module.__file__).read_bytes()
    except (AttributeError, TypeError, OSError):
        return None


def _fmu_source(path, module):
    try:
        with zipfile.ZipFile(path) as z:
            return z.read(f"resources/{module}.py")
    except ZIP_ERRORS:
        return None


def _closed_loop(report, role, path, fmu_dir, stop, scenario=None):
    # the master, the scenario package: 0.7 s CPU (benchmarks/bench_imports.py), not for `check-fmu --help`
    import numpy as np

    from . import scenario as sc
    from .assembly import assemble
    from .master import Master
    from .results import tracking_distance
    base = (scenario or sc.load(sc.DEFAULT_SCENARIO)).with_overrides({"run.stop": stop})
    swapped = base.with_overrides({f"components.{role}.fmu": str(path.resolve())})
    runs = {}
    for label, s in (("built-in", base), ("replacement", swapped)):
        try:
            res = Master(assemble(s, fmu_dir), s.step, scheme=s.scheme).run(s.stop)
        except (sc.ScenarioError, Exception) as exc:      # any failure is the finding
            report.add("error", "closed-loop",
                       f"{label}: cannot run beside the other {len(contract.ROLES) - 1}: {exc}")
            return
        if not res.completed:
            report.add("error", "closed-loop", f"{label}: the run stopped at {res.time:g} s: {res.reason}")
            return
        runs[label] = res.data
    a, b = runs["built-in"], runs["replacement"]
    cols = [f"{role}.{v.name}" for v in contract.ROLES[role].by_causality("output") if v.type == "Real"]
    report.difference = {c: float(np.max(np.abs(a[c].to_numpy() - b[c].to_numpy()))) for c in cols if c in b}
    d = np.abs(tracking_distance(a) - tracking_distance(b))
    report.difference["|R-E|"] = float(d.max())
    da, db = tracking_distance(a)[-1], tracking_distance(b)[-1]
    report.add("ok", "closed-loop", f"ran {stop:g} s of {base.name} beside the other {len(contract.ROLES) - 1} FMUs; |R-E| at the end "
                                    f"{1e3 * db:.4f} mm (built-in {1e3 * da:.4f} mm), max difference "
                                    f"{1e3 * d.max():.4f} mm")


def check_fmu(role: str, path: str | Path, fmu_dir: str | Path | None = None,
              closed_loop_s: float = 5.0, scenario: "object | None" = None) -> CheckReport:
    """Check that the FMU at ``path`` can play ``role``, statically and live.

    Parameters
    ----------
    role : str
        A role of the contract.
    path : str or Path
        The replacement FMU.
    fmu_dir : str or Path, optional
        Where the built-in FMUs are (built there if missing; default:
        :func:`weldcosim.paths.default_fmu_dir`).
    closed_loop_s : float
        Simulated time of the closed-loop comparison [s] (0: skip it).
    scenario : Scenario, optional
        The live checks set the role's parameters from it and perturb around its torch start,
        and the closed loop runs it (default: the FMU's own parameters, Table 2's operating
        point and the paper's Case 1).

    Returns
    -------
    CheckReport
        Its ``ok`` is False when any check found an error.
    """
    from .assembly import build_shipped  # fmpy, the scenario package: 0.7 s CPU, not for --help
    from .scenario.wiring import contract_problems
    from .system import Instance, MasterError
    path = Path(path)
    report = CheckReport(role, path)
    if role not in contract.ROLES:
        report.add("error", "role", f"no role '{role}'; roles: {', '.join(contract.ROLES)}")
        return report
    try:
        inst = Instance(role, path)
    except MasterError as exc:
        report.add("error", "load", str(exc))
        return report
    errors, warnings = contract_problems(inst, role)
    for e in errors:
        report.add("error", "contract", e)
    for w in warnings:
        report.add("warning", "contract", w)
    if not errors:
        report.add("ok", "contract", "every input and output of the role with its causality, type, unit and "
                                     "dependencies")
    _initial_checks(report, inst, role)
    fmu_dir = Path(fmu_dir or default_fmu_dir())
    build_shipped(fmu_dir)          # the module checks look at every shipped FMU
    _module_checks(report, path, role, fmu_dir)
    if any(f.check in ("contract", "modules") and f.level == "error" for f in report.findings):
        return report          # a live instance would run the wrong code or not connect
    try:
        _live_checks(report, inst, role, scenario)
    except Exception as exc:   # an FMU that fails an FMI call: the finding, not a traceback
        report.add("error", "live", f"an FMI call failed in a live instance: {exc}")
        return report
    if closed_loop_s > 0 and report.ok:
        _closed_loop(report, role, path, fmu_dir, closed_loop_s, scenario)
    return report
