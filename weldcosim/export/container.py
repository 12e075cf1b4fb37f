"""The whole closed loop as one co-simulation FMU, for tools that import FMUs but are not
co-simulation masters (``weldcosim export SCENARIO --format fmu [--fmi 3]``): an FMI 2.0 FMU,
or an FMI 3.0 interface around the same FMI 2.0 FMUs.

The FMU is built by fmu-manipulation-toolbox's container (:class:`FMUContainer`, used as it
is): its runtime embeds the four FMUs and steps them in parallel on the previous step's values
(its default "parallel, mono-thread" mode), which is this project's Jacobi scheme
(docs/model.md §8.4), at the exported step H.  The toolbox does not read an SSD's parameter
bindings, so every value the SSP export binds is given to it here as an embedded FMU's start
value (:func:`weldcosim.export.ssp.parameter_values`: every parameter, Strings included, and
every input's consistent initial value).  The container sets input start values again at
initialization and propagates nothing before the first step, which is the "inputs held at
their start values" host of docs/model.md §8.6: with consistent start values, the same start
as our Jacobi.

Exposed: the signals a user plots (:data:`OUTPUTS`), named ``<instance>.<variable>`` as in
this project's ``results.csv``, and the gains and the weld speed (:data:`TUNABLES`) as
container parameters.  These keep the embedded FMUs' variability: the tracking gains and
the weld speed are ``tunable`` (the container forwards a value set between its steps to the
embedded FMU before its next step), the platform gains ``fixed``.  The inputs' start values stay those of the exported values, so a
changed gain starts as a host that holds start values would (docs/hosts.md).
"""
from __future__ import annotations

import logging
import os
import re
import shutil
import tempfile
import zipfile
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator
from xml.etree import ElementTree as ET

from fmpy import read_model_description

from ..choices import JACOBI
from ..contract import DERIVED_SOURCES
from ..system import MasterError, System
from . import ExportedSystem
from .ssp import SSD, format_value, parameter_values, write_ssp

__all__ = ["OUTPUTS", "TUNABLES", "LINK_PREFIX", "DEFAULT_IDENTIFIER", "COUPLING_PARAMETERS", "container_variable",
           "check_told_jacobi", "build_container", "one_component_ssp"]

OUTPUTS = {
    "plant": ("x_E", "y_E", "phi_E", "x_P", "y_P", "phi_P", "theta_1", "theta_2", "theta_3", "det_J"),
    "sensor": ("x_R", "y_R", "phi_R", "s_R", "v_R", "e_1", "e_2", "e_3", "seam_end"),
    "manipulator_controller": ("dtheta_1", "dtheta_2", "dtheta_3"),
    "platform_controller": ("omega_rW", "omega_lW"),
}
"""Role -> the outputs the container exposes (torch and reference, platform pose, joint angles
and rates, errors, wheel speeds, seam_end)."""

TUNABLES = {
    "manipulator_controller": ("k_1", "k_3"),
    "platform_controller": ("k_phi", "k_b"),
    "sensor": ("v_weld",),
}
"""Role -> the parameters exposed as container parameters: the gains and the weld speed."""

LINK_PREFIX = "links"
"""The container's local variable of a link is ``links.<instance>.<output>``."""

DEFAULT_IDENTIFIER = "WeldingSystem"
"""The container's modelIdentifier when the output file's name is not a C identifier."""


COUPLING_PARAMETERS = frozenset(name for name, source in DERIVED_SOURCES.items() if source == "run.scheme")
"""The parameters that tell a controller the master's coupling (the scenario's ``run.scheme``,
docs/model.md §8.9)."""


def check_told_jacobi(exported: ExportedSystem, what: str) -> None:
    """Refuse a system whose controllers are told a coupling other than Jacobi, for an export that
    always steps its FMUs in parallel (the one FMU).

    A controller told Gauss–Seidel reconstructs the present wrongly under Jacobi: on the
    seam_standoff seams the platform loop then passes a limit cycle at 4.5–5.4 s that amplifies
    rounding about 1e12-fold (docs/model.md §8.9, docs/hosts.md).

    Parameters
    ----------
    exported : ExportedSystem
        The system to be exported.
    what : str
        The file or folder being written, for the message.

    Raises
    ------
    MasterError
        Naming every ``instance.parameter`` set otherwise (its binding, else the FMU's start
        value) and what to do.
    """
    wrong = [f"{name}.{var} = {value!r}" for name in exported.system.instances
             for var, (_, value) in parameter_values(exported, name).items()
             if var in COUPLING_PARAMETERS and value != JACOBI]
    if wrong:
        raise MasterError(f"{what}: this export steps its FMUs in parallel (the Jacobi scheme), but "
                          f"{', '.join(wrong)} tells the controllers otherwise; expected {JACOBI!r}: export the "
                          f"scenario with run.scheme = {JACOBI!r} (weldcosim export --scheme {JACOBI}, or "
                          f"Scenario.with_overrides({{'run.scheme': {JACOBI!r}}}) and any_coupling=False in the API)")


def container_variable(instance: str, variable: str) -> str:
    """The container's name of an embedded FMU's variable (``plant.x_E``, as in ``results.csv``).

    Parameters
    ----------
    instance : str
        Instance name in the exported system.
    variable : str
        The embedded FMU's variable.

    Returns
    -------
    str
    """
    return f"{instance}.{variable}"


def _identifier(path: Path) -> str:
    stem = path.stem
    return stem if re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", stem) else DEFAULT_IDENTIFIER


@contextmanager
def _toolbox_log() -> Iterator[list]:
    """The toolbox's log records of ERROR and above, collected (its INFO/WARNING lines are
    about auto-wiring this module does not use, and its ALPHA notice about SSP input)."""
    records: list[str] = []

    class _Keep(logging.Handler):
        def emit(self, record):
            records.append(record.getMessage())

    log = logging.getLogger("fmu_manipulation_toolbox")
    handler, level, propagate = _Keep(logging.ERROR), log.level, log.propagate
    log.addHandler(handler)
    log.setLevel(logging.ERROR)
    log.propagate = False
    try:
        yield records
    finally:
        log.removeHandler(handler)
        log.setLevel(level)
        log.propagate = propagate


def _start(kind: str, value: object, where: str) -> str:
    text = format_value(kind, value)
    # the toolbox splits a start value on spaces (array elements) and writes Strings one line
    # each: a String with white space would be cut; the exported JSON is compact
    if kind == "String" and re.search(r"\s", text):
        raise MasterError(f"{where}: the container cannot carry a String start value with white space "
                          f"(found {text[:60]!r}); write it without spaces")
    return text


def build_container(exported: ExportedSystem, out: str | Path, outputs: dict | None = None,
                    tunables: dict | None = None, prefixed: bool = True, fmi_version: int = 2,
                    any_coupling: bool = False) -> Path:
    """Build the exported system as one FMI 2.0 co-simulation FMU.

    Parameters
    ----------
    exported : ExportedSystem
        See :func:`weldcosim.export.export_system` (or :func:`weldcosim.export.ssp.open_ssp`).
    out : str or Path
        The ``.fmu`` file to write (replaced if it exists); its stem is the modelIdentifier
        when it is a C identifier, else :data:`DEFAULT_IDENTIFIER`.
    outputs : dict, optional
        Instance -> its outputs to expose (default :data:`OUTPUTS`, for the instances present).
    tunables : dict, optional
        Instance -> its parameters to expose (default :data:`TUNABLES`, those the FMUs have).
    prefixed : bool, optional
        Name the container's variables ``<instance>.<variable>`` (default); False: the embedded
        FMU's own names (one instance only: a configured copy of one FMU).
    fmi_version : int, optional
        FMI version of the container's interface: 2 (default) or 3.  The embedded FMUs stay
        FMI 2.0; the toolbox cannot expose their Boolean outputs through an FMI 3.0 interface,
        so the default outputs leave ``seam_end`` out there.
    any_coupling : bool, optional
        Build it even when the controllers are told a coupling other than Jacobi
        (:func:`check_told_jacobi`; default False: refused), to study such a host.

    Inputs no connection feeds are exposed as container inputs (starting at their start
    values); outputs neither linked nor exposed are dropped.

    Returns
    -------
    Path
        ``out``.

    Raises
    ------
    MasterError
        When fmu-manipulation-toolbox is missing, a named variable does not exist, a String
        value cannot be carried, the controllers are told another coupling than Jacobi, or the
        toolbox refuses the system (its message, with the file).
    """
    try:
        from fmu_manipulation_toolbox.container import FMUContainer, FMUContainerError
    except ImportError:
        raise MasterError("export --format fmu needs fmu-manipulation-toolbox: pip install "
                          "fmu-manipulation-toolbox (a weldcosim dependency)") from None
    out = Path(out)
    if out.suffix != ".fmu":
        raise MasterError(f"{out}: the container is an FMU: expected a file name ending in .fmu")
    if fmi_version not in (2, 3):
        raise MasterError(f"{out}: FMI version {fmi_version!r}: expected 2 or 3")
    if not any_coupling:
        check_told_jacobi(exported, str(out))
    system = exported.system
    if outputs is None:
        outputs = {role: tuple(v for v in names if fmi_version == 2 or not (
            role in system.instances and v in system.instances[role].variables
            and system.instances[role].variables[v].type == "Boolean")) for role, names in OUTPUTS.items()}
    tunables = TUNABLES if tunables is None else tunables
    identifier = _identifier(out)
    if not prefixed and len(system.instances) != 1:
        raise MasterError(f"{out}: unprefixed names need a system of one FMU, not {len(system.instances)}")

    def cname(name, var):
        return container_variable(name, var) if prefixed else var
    tmp = Path(tempfile.mkdtemp(prefix="weldcosim-container-"))
    try:
        src = tmp / "fmus"
        src.mkdir()
        files = {}
        for name, inst in system.instances.items():
            # one file per instance: the toolbox names an FMU by its file, and the container's
            # local variable of each link by that name's stem ("links.plant.x_E"), which must
            # not clash with the outputs' names ("plant.x_E")
            files[name] = f"{LINK_PREFIX}.{name}.fmu"
            shutil.copyfile(inst.path, src / files[name])
        with _toolbox_log() as errors:
            try:
                c = FMUContainer(identifier, src, fmi_version=fmi_version)
                c.start_time, c.stop_time = exported.start, exported.stop
                for name in system.instances:
                    c.get_fmu(files[name])
                for conn in system.connections:
                    # every link is one step late in the container, as in our Jacobi
                    c.add_link(files[conn.src], conn.src_var, files[conn.dst], conn.dst_var)
                for name, inst in system.instances.items():
                    exposed = set(tunables.get(name, ())) & {v for v, var in inst.variables.items()
                                                             if var.causality == "parameter"}
                    fed = {k.dst_var for k in system.connections if k.dst == name}
                    exposed |= {v for v, var in inst.variables.items() if var.causality == "input" and v not in fed}
                    values = parameter_values(exported, name)
                    for var in sorted(exposed):
                        c.add_input(cname(name, var), files[name], var)
                    for var, (kind, value) in values.items():
                        c.add_start_value(files[name], var, _start(kind, value, f"{name}.{var}"))
                    wanted = set(outputs.get(name, ()))
                    unknown = wanted - {v for v, var in inst.variables.items() if var.causality == "output"}
                    if unknown:
                        raise MasterError(f"{out}: {name} has no output {', '.join(sorted(unknown))} "
                                          f"({inst.path.name})")
                    for var, v in inst.variables.items():
                        if v.causality != "output":
                            continue
                        if var in wanted:
                            c.add_output(files[name], var, cname(name, var))
                        elif not any(k.src == name and k.src_var == var for k in system.connections):
                            c.drop_port(files[name], var)      # neither linked nor exposed: on purpose
                built = tmp / f"{identifier}.fmu"
                c.make_fmu(built, step_size=exported.step)
            except FMUContainerError as exc:
                raise MasterError(f"{out}: fmu-manipulation-toolbox refused the system: {exc}") from None
        if errors or not built.is_file():
            raise MasterError(f"{out}: fmu-manipulation-toolbox failed: {'; '.join(errors) or 'no FMU written'}")
        out.parent.mkdir(parents=True, exist_ok=True)
        # a new file beside the target, then renamed over it: never written through a link
        fd, part = tempfile.mkstemp(prefix=out.name + ".", suffix=".part", dir=out.parent)
        os.close(fd)
        try:
            shutil.copyfile(built, part)
            os.chmod(part, 0o644)                      # mkstemp's 0600 is for the half-written file
            os.replace(part, out)
        except BaseException:
            Path(part).unlink(missing_ok=True)
            raise
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return out


def one_component_ssp(fmu: str | Path, path: str | Path, step: float, stop: float,
                      instance: str = "welding") -> Path:
    """An SSP 1.0 archive with the container as its only component, for SSP hosts (ecos, libcosim).

    For an FMI 2.0 container the archive also binds its parameters' start values (the
    ``initialValues`` set); an FMI 3.0 one is written as the bare component.

    Parameters
    ----------
    fmu : str or Path
        The container FMU (:func:`build_container`).
    path : str or Path
        The ``.ssp`` file to write.
    step, stop : float
        Communication step and stop time [s] the archive records.
    instance : str, optional
        The component's name (the hosts' variables are ``<instance>.plant.x_E`` or
        ``<instance>::plant.x_E``).

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    MasterError
        When the FMU cannot be read.
    """
    fmu, path = Path(fmu), Path(path)
    try:
        version = read_model_description(str(fmu), validate=False).fmiVersion
    except Exception as exc:                            # fmpy raises bare Exceptions for a bad FMU
        raise MasterError(f"{fmu}: not a readable FMU ({exc})") from None
    if version == "2.0":
        system = System()
        system.add(instance, fmu)
        return write_ssp(ExportedSystem(fmu.stem, system, 0.0, stop, step, "jacobi", {}), path)
    # FMI 3.0: the component alone, its values are inside (written before System read FMI 3.0; ecos runs it so)
    root = ET.Element(f"{{{SSD}}}SystemStructureDescription", name=fmu.stem, version="1.0")
    sys_el = ET.SubElement(root, f"{{{SSD}}}System", name=fmu.stem)
    ET.SubElement(ET.SubElement(sys_el, f"{{{SSD}}}Elements"), f"{{{SSD}}}Component", name=instance,
                  source=f"resources/{fmu.name}", type="application/x-fmu-sharedlibrary")
    ET.SubElement(root, f"{{{SSD}}}DefaultExperiment", startTime="0.0", stopTime=format_value("Real", stop))
    path.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("SystemStructure.ssd", ET.tostring(root, encoding="utf-8", xml_declaration=True))
        z.write(fmu, f"resources/{fmu.name}")
    return path
