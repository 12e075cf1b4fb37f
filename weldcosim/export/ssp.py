"""SSP 1.0 archives: write a scenario as one, read one back and run it.

The archive holds ``SystemStructure.ssd`` at its root and the FMUs under
``resources/``.  Each component gets a bound SSV parameter set
(``ssv:ParameterSet`` inline in its ``ssd:ParameterBinding``) with every
parameter — Strings included — and every Real input's consistent initial
value (:func:`weldcosim.export.consistent_inputs`).  The DefaultExperiment
holds the start and stop time; the step is in its annotations, both as
libcosim reads it (``osp:FixedStepAlgorithm baseStepSize``) and in this
project's namespace (:data:`NAMESPACE`), which also holds the coupling: the
scheme, the Gauss–Seidel step order and the delayed connections (an input
that reads its source's value of the previous macro step).
"""
from __future__ import annotations

import io
import json
import math
import os
import shutil
import zipfile
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator, cast
from xml.etree import ElementTree as ET

from ..limits import MAX_ARCHIVE_BYTES, MAX_ARCHIVE_MEMBERS
from ..safeio import ZIP_ERRORS, ArchiveError, check_zip, output_dir, temp_dir, write_bytes
from ..system import MasterError, System
from . import ExportedSystem

__all__ = ["PARAMETER_SET", "NAMESPACE", "SSD", "SSC", "SSV", "OSP", "write_ssp", "ssd_text", "open_ssp", "parameter_values",
           "format_value"]

SSD = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
OSP = "http://opensimulationplatform.com/SSP/OSPAnnotations"
NAMESPACE = "https://weldcosim.invalid/SSP/coupling/1"
"""This project's annotation namespace (annotation type ``org.weldcosim.coupling``)."""
_TYPE = "org.weldcosim.coupling"
PARAMETER_SET = "initialValues"
"""The name of every component's parameter set (ecos applies a parameter set by name at init)."""
for _p, _u in (("ssd", SSD), ("ssc", SSC), ("ssv", SSV), ("osp", OSP), ("wc", NAMESPACE)):
    ET.register_namespace(_p, _u)


def format_value(kind: str, value: object) -> str:
    """A value as SSP writes it (a Real keeps every bit: ``repr``).

    Parameters
    ----------
    kind : str
        FMI type: Real, Integer, Boolean or String.
    value : object
        The value.

    Returns
    -------
    str
    """
    if kind == "Real":
        return repr(float(cast(float, value)))       # the caller's value of this FMI type
    if kind == "Boolean":
        return "true" if value else "false"
    if kind == "Integer":
        return str(int(cast(int, value)))
    return str(value)


def _parse_value(kind: str, text: str) -> object:
    if kind == "Real":
        return float(text)
    if kind == "Integer":
        return int(text)
    if kind == "Boolean":
        return text.strip().lower() in ("true", "1")
    return text


def _md_start(v) -> object:
    return None if v.start is None else _parse_value(v.type, v.start)


def parameter_values(exported: ExportedSystem, name: str) -> dict:
    """Every parameter and Real input start value of instance ``name``, as the exports write them.

    Parameters
    ----------
    exported : ExportedSystem
        The exported system.
    name : str
        Instance name.

    Returns
    -------
    dict
        Variable name -> (FMI type, value): parameters as the scenario sets
        them, else the FMU's start value; inputs at their consistent initial value.
    """
    inst = exported.system.instances[name]
    out = {}
    for vname, v in inst.variables.items():
        if v.causality == "parameter":
            value = inst.parameters.get(vname, _md_start(v))
            if value is not None:
                out[vname] = (v.type, value)
        elif v.causality == "input" and (name, vname) in exported.inputs:
            out[vname] = (v.type, exported.inputs[(name, vname)])
    return out


def _q(ns: str, tag: str) -> str:
    return f"{{{ns}}}{tag}"


def ssd_text(exported: ExportedSystem, sources: dict) -> bytes:
    """The ``SystemStructure.ssd`` of an exported system.

    Parameters
    ----------
    exported : ExportedSystem
        The system, times, step and consistent inputs.
    sources : dict
        Instance name -> the FMU's path inside the archive (``resources/Plant.fmu``).

    Returns
    -------
    bytes
        UTF-8 XML.
    """
    system = exported.system
    root = ET.Element(_q(SSD, "SystemStructureDescription"), name=exported.name, version="1.0")
    sys_el = ET.SubElement(root, _q(SSD, "System"), name=exported.name)
    elements = ET.SubElement(sys_el, _q(SSD, "Elements"))
    for name, inst in system.instances.items():
        comp = ET.SubElement(elements, _q(SSD, "Component"), name=name, source=sources[name],
                             type="application/x-fmu-sharedlibrary")
        conns = ET.SubElement(comp, _q(SSD, "Connectors"))
        for vname, v in inst.variables.items():
            if v.causality in ("input", "output", "parameter"):
                c = ET.SubElement(conns, _q(SSD, "Connector"), name=vname, kind=v.causality)
                ET.SubElement(c, _q(SSC, v.type))
        values = parameter_values(exported, name)
        if values:
            bindings = ET.SubElement(comp, _q(SSD, "ParameterBindings"))
            pv = ET.SubElement(ET.SubElement(bindings, _q(SSD, "ParameterBinding")), _q(SSD, "ParameterValues"))
            pset = ET.SubElement(pv, _q(SSV, "ParameterSet"), version="1.0", name=PARAMETER_SET)
            params = ET.SubElement(pset, _q(SSV, "Parameters"))
            for vname, (kind, value) in values.items():
                p = ET.SubElement(params, _q(SSV, "Parameter"), name=vname)
                ET.SubElement(p, _q(SSV, kind), value=format_value(kind, value))
    connections = ET.SubElement(sys_el, _q(SSD, "Connections"))
    for conn in system.connections:
        ET.SubElement(connections, _q(SSD, "Connection"), startElement=conn.src, startConnector=conn.src_var,
                      endElement=conn.dst, endConnector=conn.dst_var)
    ann = ET.SubElement(ET.SubElement(sys_el, _q(SSD, "Annotations")), _q(SSC, "Annotation"), type=_TYPE)
    coupling = ET.SubElement(ann, _q(NAMESPACE, "Coupling"), scheme=exported.scheme,
                             stepSize=format_value("Real", exported.step))
    order = ET.SubElement(coupling, _q(NAMESPACE, "GaussSeidelOrder"))
    for n in system.order():
        ET.SubElement(order, _q(NAMESPACE, "Component"), name=n)
    for conn in system.connections:
        if conn.delayed:
            ET.SubElement(coupling, _q(NAMESPACE, "DelayedConnection"), startElement=conn.src,
                          startConnector=conn.src_var, endElement=conn.dst, endConnector=conn.dst_var)
    if exported.scenario is not None:     # what weldcosim run system.ssp needs for the summary and the verdict
        ET.SubElement(coupling, _q(NAMESPACE, "Scenario")).text = json.dumps(exported.scenario, default=str)
    exp = ET.SubElement(root, _q(SSD, "DefaultExperiment"), startTime=format_value("Real", exported.start),
                        stopTime=format_value("Real", exported.stop))
    anns = ET.SubElement(exp, _q(SSD, "Annotations"))
    osp = ET.SubElement(ET.SubElement(anns, _q(SSC, "Annotation"), type="com.opensimulationplatform"),
                        _q(OSP, "Algorithm"))
    ET.SubElement(osp, _q(OSP, "FixedStepAlgorithm"), baseStepSize=format_value("Real", exported.step))
    ET.indent(root)
    return ET.tostring(root, encoding="utf-8", xml_declaration=True)


def write_ssp(exported: ExportedSystem, path: str | Path) -> Path:
    """Write ``exported`` as an SSP 1.0 archive at ``path``.

    Parameters
    ----------
    exported : ExportedSystem
        See :func:`weldcosim.export.export_system`.
    path : str or Path
        The ``.ssp`` file to write (replaced if it exists).

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    MasterError
        When two instances use different FMU files of the same name.
    """
    path = Path(path)
    sources: dict[str, str] = {}
    files: dict[str, Path] = {}
    for name, inst in exported.system.instances.items():
        arc = f"resources/{inst.path.name}"
        if files.setdefault(arc, inst.path.resolve()) != inst.path.resolve():
            raise MasterError(f"{path}: two different FMUs named {inst.path.name} ({files[arc]}, {inst.path})")
        sources[name] = arc
    output_dir(path.parent)
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("SystemStructure.ssd", ssd_text(exported, sources))
        for arc, src in files.items():
            z.write(src, arc)
    return write_bytes(path, buf.getvalue())


@contextmanager
def open_ssp(path: str | Path, allow_external: bool = False) -> Iterator[ExportedSystem]:
    """Read an SSP archive (written here or elsewhere) into a runnable system.

    The archive is extracted to a temporary directory, removed when the
    ``with`` block ends.  Components, their parameter sets (inline or in
    ``.ssv`` files) and connections are read; the step, scheme and delayed
    connections come from this project's annotation, else the libcosim
    step annotation and Gauss–Seidel with no delayed connection.

    Parameters
    ----------
    path : str or Path
        The ``.ssp`` file.
    allow_external : bool
        Load a component whose ``source`` lies outside the archive (absolute, or with ``..``),
        relative to the archive's folder; refused by default.

    Yields
    ------
    ExportedSystem
        ``inputs`` holds the Real input start values the archive sets.

    Raises
    ------
    MasterError
        Naming the file and what is wrong (not a zip, no SystemStructure.ssd,
        a missing FMU, an unknown variable, no step size).
    """
    path = Path(path)
    if not path.is_file():
        raise MasterError(f"{path}: SSP file not found")
    try:
        if not zipfile.is_zipfile(path):
            raise MasterError(f"{path}: not an SSP archive (expected a zip with SystemStructure.ssd)")
        # the members' sizes and count before a byte is extracted (a 2 MB zip bomb made 1 GB)
        check_zip(path, "SSP archive", MAX_ARCHIVE_BYTES, MAX_ARCHIVE_MEMBERS)
    except (ArchiveError, OSError) as exc:
        raise MasterError(str(exc)) from None
    tmp = temp_dir("ssp")        # a SIGKILL leaves it behind: the next start removes it
    try:
        try:
            with zipfile.ZipFile(path) as z:
                z.extractall(tmp)
        except ZIP_ERRORS as exc:
            raise MasterError(f"{path}: not a readable SSP archive (a corrupt zip: {type(exc).__name__}: "
                              f"{exc})") from None
        yield _read(path, tmp, allow_external)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _source(path: Path, tmp: Path, name: str, source: str, allow_external: bool, what: str) -> Path:
    """A component's ``source`` (or a parameter set's) inside the extracted archive; outside only if allowed."""
    target = Path(os.path.normpath(tmp / source))        # an absolute source replaces tmp here
    inside = target == tmp or tmp in target.parents
    if not inside and not allow_external:
        raise MasterError(f"{path}: component '{name}': {what} source {source!r} lies outside the archive: "
                          f"refused (an archive must not load files from elsewhere on disk; "
                          f"--allow-external-fmus allows it)")
    if not inside:       # the archive as if unpacked beside itself: ../x.fmu is the archive's sibling
        target = Path(os.path.normpath(path.parent / path.stem / source))
    return target


def _read(path: Path, tmp: Path, allow_external: bool = False) -> ExportedSystem:
    ssd = tmp / "SystemStructure.ssd"
    if not ssd.is_file():
        raise MasterError(f"{path}: no SystemStructure.ssd at the root of the archive")
    try:
        root = ET.parse(ssd).getroot()
    except ET.ParseError as exc:
        raise MasterError(f"{path}: SystemStructure.ssd is not valid XML: {exc}") from None
    sys_el = root.find(_q(SSD, "System"))
    if sys_el is None:
        raise MasterError(f"{path}: SystemStructure.ssd has no ssd:System")
    system, inputs = System(), {}
    for comp in sys_el.iterfind(f"{_q(SSD, 'Elements')}/{_q(SSD, 'Component')}"):
        name, source = comp.get("name", ""), comp.get("source", "")     # no name: System.add names the fault
        fmu = _source(path, tmp, name, source, allow_external, "FMU")
        if not fmu.is_file():
            raise MasterError(f"{path}: component '{name}': {source} is not in the archive")
        inst = system.add(name, fmu)
        for binding in comp.iterfind(f"{_q(SSD, 'ParameterBindings')}/{_q(SSD, 'ParameterBinding')}"):
            pset = binding.find(f"{_q(SSD, 'ParameterValues')}/{_q(SSV, 'ParameterSet')}")
            if pset is None and binding.get("source"):
                ssv = _source(path, tmp, name, binding.get("source", ""), allow_external, "parameter set")
                if not ssv.is_file():
                    raise MasterError(f"{path}: component '{name}': parameter set {binding.get('source')} "
                                      f"is not in the archive")
                pset = ET.parse(ssv).getroot()
            if pset is None:
                continue
            for p in pset.iterfind(f"{_q(SSV, 'Parameters')}/{_q(SSV, 'Parameter')}"):
                vname, typed = p.get("name", ""), next(iter(p), None)
                if typed is None:
                    raise MasterError(f"{path}: {name}.{vname}: parameter without a value")
                v = inst.variable(vname, ("parameter", "input"))
                value = _parse_value(v.type, typed.get("value", ""))
                inst.set_parameter(vname, value)
                if v.causality == "input" and v.type == "Real":
                    inputs[(name, vname)] = value
    coupling = sys_el.find(f"{_q(SSD, 'Annotations')}/{_q(SSC, 'Annotation')}/{_q(NAMESPACE, 'Coupling')}")
    delayed = set()
    if coupling is not None:
        delayed = {(d.get("endElement"), d.get("endConnector"))
                   for d in coupling.iterfind(_q(NAMESPACE, "DelayedConnection"))}
    for c in sys_el.iterfind(f"{_q(SSD, 'Connections')}/{_q(SSD, 'Connection')}"):
        dst = (c.get("endElement"), c.get("endConnector"))
        system.connect(f"{c.get('startElement')}.{c.get('startConnector')}", f"{dst[0]}.{dst[1]}",
                       dst in delayed)
    exp = root.find(_q(SSD, "DefaultExperiment"))
    start = _time(path, "ssd:DefaultExperiment startTime", exp.get("startTime", "0")) if exp is not None else 0.0
    stop = exp.get("stopTime") if exp is not None and exp.get("stopTime") else None
    step = coupling.get("stepSize") if coupling is not None else None
    where = "weldcosim:Coupling stepSize"
    if step is None and exp is not None:
        fixed = exp.find(f".//{_q(OSP, 'FixedStepAlgorithm')}")
        step = fixed.get("baseStepSize") if fixed is not None else None
        where = "osp:FixedStepAlgorithm baseStepSize"
    if step is None:
        raise MasterError(f"{path}: no step size (expected this project's or libcosim's step annotation)")
    if stop is None:
        raise MasterError(f"{path}: no stop time (expected ssd:DefaultExperiment stopTime)")
    stop_s = _time(path, "ssd:DefaultExperiment stopTime", stop)
    step_s = _time(path, where, step)
    if step_s <= 0 or stop_s <= start:
        raise MasterError(f"{path}: expected a step > 0 and a stop time after the start, found step {step_s:g} s, "
                          f"start {start:g} s, stop {stop_s:g} s")
    scheme = coupling.get("scheme", "gauss-seidel") if coupling is not None else "gauss-seidel"
    scenario = None
    text = coupling.findtext(_q(NAMESPACE, "Scenario")) if coupling is not None else None
    if text:
        try:
            scenario = json.loads(text)
        except ValueError:
            scenario = None       # then the run is not judged (and says why)
    return ExportedSystem(root.get("name", path.stem), system, start, stop_s, step_s, scheme, inputs,
                          scenario if isinstance(scenario, dict) else None)


def _time(path: Path, attribute: str, text: str) -> float:
    """A time or step attribute of the SSD: a finite number of seconds, else one message naming it."""
    try:
        value = float(text)
    except (TypeError, ValueError):
        value = math.nan
    if not math.isfinite(value):
        raise MasterError(f"{path}: SystemStructure.ssd: {attribute} = {text!r}: expected a finite number of seconds")
    return value
