"""The FMI Cross-Check folders of a scenario (``weldcosim export SCENARIO --format cross-check``).

Per FMU, the FMI Cross-Check rules (version 4.1, §9.1.4-9.1.5) ask for
``fmus/2.0/cs/<platform>/<tool>/<version>/<Model>/`` with ``<Model>.fmu``, ``<Model>_in.csv``
(its inputs), ``<Model>_ref.csv`` (the reference results), ``<Model>_ref.opt`` (start, stop,
step, tolerance) and a ReadMe, every CSV at most 1 MB, quoted variable names as in the
modelDescription, time first, Booleans as 0 and 1.

A cross-check replays an FMU alone with its own start values, so each component folder holds
the component configured with the scenario's values: a one-FMU container
(:func:`weldcosim.export.container.build_container`, the FMU's own variable names, every
parameter and input start value of the scenario set inside), whose modelIdentifier is the
component's model name.  A ``WeldingSystem`` folder holds the whole closed loop (no inputs).

The reference is one run of the scenario by this project's master under the Jacobi scheme,
recorded every step: there every input over step [t_k, t_k + H] is its source's output at
t_k, so ``_in.csv`` (sampled at every communication point, where linear interpolation gives
the sample itself) feeds each FMU exactly what it saw in the closed loop, and the replay
reproduces ``_ref.csv``.  The stop time is the scenario's, cut where a file would pass 1 MB.
"""
from __future__ import annotations

import math
import shutil
from pathlib import Path
from typing import cast

import numpy as np

from .. import __version__
from ..master import Master
from ..system import MasterError, System
from . import ExportedSystem
from .container import build_container

__all__ = ["MAX_CSV_BYTES", "PLATFORM", "TOOL", "SYSTEM_MODEL", "SYSTEM_COLUMNS", "model_dir", "csv_text",
           "write_cross_check"]

MAX_CSV_BYTES = 1_000_000
"""The rules' limit of a CSV file (fmpy's checker: larger than 1e6 bytes fails)."""
PLATFORM = "linux64"
TOOL = "weldcosim"
"""Tool_Name of the folders (not a tool ID of fmi-standard.org's tools.csv)."""
SYSTEM_MODEL = "WeldingSystem"
SYSTEM_COLUMNS = ("plant.x_E", "plant.y_E", "sensor.x_R", "sensor.y_R", "plant.x_P", "plant.y_P", "plant.phi_P",
                  "plant.theta_2", "platform_controller.omega_rW", "platform_controller.omega_lW")
"""The whole system's reference: at most 10 important variables, as the rules recommend."""


def model_dir(root: str | Path, model: str, version: str) -> Path:
    """``root/fmus/2.0/cs/linux64/weldcosim/<version>/<model>``.

    Parameters
    ----------
    root : str or Path
        The ``-o`` directory.
    model : str
        Model_Name (the FMU's file stem).
    version : str
        Tool_Version.

    Returns
    -------
    Path
    """
    return Path(root) / "fmus" / "2.0" / "cs" / PLATFORM / TOOL / version / model


def _cell(value: object) -> str:
    if isinstance(value, (bool, np.bool_)):
        return "1" if value else "0"
    v = float(cast(float, value))          # a number: the recorded columns hold nothing else
    if not math.isfinite(v):
        raise MasterError(f"a non-finite value ({v}) cannot go into a cross-check CSV")
    return repr(v)                                     # every digit, a C floating-point literal


def csv_text(time: np.ndarray, columns: dict, max_bytes: int | None = None) -> list[str]:
    """The lines of a cross-check CSV: the quoted header, then one row per time.

    Parameters
    ----------
    time : numpy.ndarray
        Times [s], increasing.
    columns : dict
        Variable name -> values (a bool array is written as 0/1); every number with all its digits.
    max_bytes : int, optional
        Stop before the row that would take the file past this size (bounded work).

    Returns
    -------
    list of str
        Lines, each ending in a newline.

    Raises
    ------
    MasterError
        For a non-finite value.
    """
    names = list(columns)
    lines = [",".join(f'"{n}"' for n in ["time", *names]) + "\n"]
    size = len(lines[0].encode())
    data = [np.asarray(columns[n]) for n in names]
    for k, t in enumerate(time):
        line = ",".join([_cell(t)] + [_cell(d[k]) for d in data]) + "\n"
        size += len(line.encode())
        if max_bytes is not None and size > max_bytes:
            break
        lines.append(line)
    return lines


def _opt(start: float, stop: float, step: float, interval: float) -> str:
    return (f"StartTime, {start!r}\nStopTime, {stop!r}\nStepSize, {step!r}\nRelTol, 1e-06\n"
            f"OutputIntervalLength, {interval!r}\n")


def _readme(model: str, what: str, name: str, step: float, stop: float, inputs: bool) -> str:
    return f"""# {model}

{what}, exported by weldcosim {__version__} from the scenario `{name}` as an FMI 2.0
co-simulation FMU (platform {PLATFORM}).

* **FMU.** A container built by fmu-manipulation-toolbox 2.0 around this project's pythonfmu
  FMU(s), with every parameter and input start value of the scenario set inside, so that the
  FMU replays the scenario with its own start values.
* **Needs.** The embedded FMUs run Python code: the importing process needs a Python 3.11
  interpreter, loaded (a Python host) or preloaded (`LD_PRELOAD` of libpython, and
  `PYTHONPATH` with numpy), as weldcosim's docs/hosts.md says.
* **Reference.** `{model}_ref.csv`: this FMU's outputs in the closed loop, run by weldcosim's
  master with the Jacobi scheme at the step H = {step!r} s to t = {stop!r} s, recorded every step.
* **Inputs.** {"`" + model + "_in.csv`: the values the FMU's inputs held over each step, at every communication point (linear interpolation between the points gives the same values there); each is its source's output at the start of the step." if inputs else "None: the closed loop has no inputs."}
* **Replay.** Simulate with the communication step `StepSize` of `{model}_ref.opt`; the
  results equal the reference to round-off (checked by weldcosim's tests/test_crosscheck.py).
* **Tool ID.** `{TOOL}` is not listed in fmi-standard.org's tools.csv.
"""


def _values(column, kind: str) -> np.ndarray:
    values = column.to_numpy()
    return values.astype(bool) if kind == "Boolean" else values


def write_cross_check(exported: ExportedSystem, out: str | Path, stop_given: bool = False) -> list[Path]:
    """Write the cross-check folders of an exported system.

    Parameters
    ----------
    exported : ExportedSystem
        See :func:`weldcosim.export.export_system`.
    out : str or Path
        The directory (created; an existing folder of the same model is replaced).
    stop_given : bool, optional
        The stop time was asked for explicitly: refuse rather than shorten it when a CSV
        would pass 1 MB.

    Returns
    -------
    list of Path
        The model folders written.

    Raises
    ------
    MasterError
        When the reference run stops early, a CSV cannot fit in 1 MB at the asked stop time,
        or a container cannot be built.
    """
    system, step = exported.system, exported.step
    res = Master(system, step, scheme="jacobi").run(exported.stop, exported.start)
    if not res.completed:
        raise MasterError(f"{out}: the reference run of {exported.name} stopped early: {res.reason}")
    data = res.data
    assert data is not None                 # the master's recorder is on
    time = data["time"].to_numpy()

    files = {}                                          # model -> (FMU builder, {suffix: lines})
    for name, inst in system.instances.items():
        model = Path(inst.path).stem
        ins = {c.dst_var: data[f"{c.src}.{c.src_var}"].to_numpy() for c in system.connections if c.dst == name}
        outs = {v: _values(data[f"{name}.{v}"], var.type) for v, var in inst.variables.items()
                if var.causality == "output"}
        one = System()
        one.add(name, inst.path, dict(inst.parameters))
        inputs = {(n, v): value for (n, v), value in exported.inputs.items() if n == name}
        sub = ExportedSystem(model, one, exported.start, exported.stop, step, "jacobi", inputs)
        files[model] = (sub, {"_in.csv": csv_text(time, ins, MAX_CSV_BYTES),
                              "_ref.csv": csv_text(time, outs, MAX_CSV_BYTES)}, name)

    # one stop time for every folder: the longest at which every component CSV fits
    n = min(len(lines) - 1 for _, csvs, _ in files.values() for lines in csvs.values())
    sys_lines = csv_text(time[:n], {c: data[c].to_numpy()[:n] for c in SYSTEM_COLUMNS})
    if n < len(time) and stop_given:
        raise MasterError(f"{out}: at H = {step:g} s the cross-check CSVs pass 1 MB after t = "
                          f"{time[n - 1]:g} s; give --stop {time[n - 1]:g} or less, or a larger --step")
    if n < 2:
        raise MasterError(f"{out}: not even two rows fit in 1 MB")
    stop = float(time[n - 1])
    header = len(sys_lines[0].encode())
    every = next(e for e in range(1, n) if (n - 1) % e == 0 and    # the last row is the stop time
                 header + sum(len(line.encode()) for line in sys_lines[1:n + 1:e]) <= MAX_CSV_BYTES)

    written = []
    out = Path(out)
    for model, (sub, csvs, name) in files.items():
        d = model_dir(out, model, __version__)
        if d.exists():
            shutil.rmtree(d)
        d.mkdir(parents=True)
        sub.stop = stop
        build_container(sub, d / f"{model}.fmu", outputs={name: [v for v, var in sub.system.instances[name]
                                                                 .variables.items() if var.causality == "output"]},
                        tunables={}, prefixed=False, any_coupling=True)   # the scenario's coupling: docs/hosts.md
        for suffix, lines in csvs.items():
            (d / f"{model}{suffix}").write_text("".join(lines[:n + 1]), encoding="utf-8")
        (d / f"{model}_ref.opt").write_text(_opt(exported.start, stop, step, step), encoding="utf-8")
        (d / "ReadMe.md").write_text(_readme(model, f"The {name.replace('_', ' ')} of the welding mobile manipulator",
                                             exported.name, step, stop, True), encoding="utf-8")
        written.append(d)
    d = model_dir(out, SYSTEM_MODEL, __version__)
    if d.exists():
        shutil.rmtree(d)
    d.mkdir(parents=True)
    whole = ExportedSystem(exported.name, system, exported.start, stop, step, exported.scheme, exported.inputs)
    build_container(whole, d / f"{SYSTEM_MODEL}.fmu", any_coupling=True)
    (d / f"{SYSTEM_MODEL}_ref.csv").write_text("".join(sys_lines[:1] + sys_lines[1:n + 1:every]), encoding="utf-8")
    (d / f"{SYSTEM_MODEL}_ref.opt").write_text(_opt(exported.start, stop, step, step * every), encoding="utf-8")
    (d / "ReadMe.md").write_text(_readme(SYSTEM_MODEL, "The whole closed loop of the welding mobile manipulator "
                                                       "(plant, sensor and both controllers)",
                                         exported.name, step, stop, False), encoding="utf-8")
    written.append(d)
    return written
