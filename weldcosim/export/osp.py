"""libcosim's OSP system structure: ``OspSystemStructure.xml`` beside the FMUs.

The file has the start time, the step (``BaseStepSize``), every component
with its initial values (every parameter, Strings included, and every Real
input's consistent initial value, as in the SSP export) and every
connection.  libcosim steps all FMUs in parallel, so it runs the Jacobi
scheme; the file has no place for a stop time or delayed connections.
"""
from __future__ import annotations

import shutil
from pathlib import Path
from xml.etree import ElementTree as ET

from ..safeio import output_dir, write_bytes
from ..system import MasterError
from . import ExportedSystem
from .ssp import format_value, parameter_values

__all__ = ["OSP_NAMESPACE", "FILE_NAME", "osp_text", "write_osp"]

OSP_NAMESPACE = "http://opensimulationplatform.com/MSMI/OSPSystemStructure"
FILE_NAME = "OspSystemStructure.xml"
"""The name libcosim looks for in the directory it is given."""


def osp_text(exported: ExportedSystem, sources: dict) -> bytes:
    """The ``OspSystemStructure.xml`` of an exported system.

    Parameters
    ----------
    exported : ExportedSystem
        The system, step and consistent inputs.
    sources : dict
        Instance name -> the FMU's file name beside the XML file.

    Returns
    -------
    bytes
        UTF-8 XML.
    """
    def q(tag):
        return f"{{{OSP_NAMESPACE}}}{tag}"
    ET.register_namespace("", OSP_NAMESPACE)
    root = ET.Element(q("OspSystemStructure"), version="0.1")
    ET.SubElement(root, q("StartTime")).text = format_value("Real", exported.start)
    ET.SubElement(root, q("BaseStepSize")).text = format_value("Real", exported.step)
    ET.SubElement(root, q("Algorithm")).text = "fixedStep"
    sims = ET.SubElement(root, q("Simulators"))
    for name in exported.system.instances:
        sim = ET.SubElement(sims, q("Simulator"), name=name, source=sources[name])
        values = parameter_values(exported, name)
        if values:
            init = ET.SubElement(sim, q("InitialValues"))
            for vname, (kind, value) in values.items():
                iv = ET.SubElement(init, q("InitialValue"), variable=vname)
                ET.SubElement(iv, q(kind), value=format_value(kind, value))
    conns = ET.SubElement(root, q("Connections"))
    for c in exported.system.connections:
        vc = ET.SubElement(conns, q("VariableConnection"))
        ET.SubElement(vc, q("Variable"), simulator=c.src, name=c.src_var)
        ET.SubElement(vc, q("Variable"), simulator=c.dst, name=c.dst_var)
    ET.indent(root)
    return ET.tostring(root, encoding="utf-8", xml_declaration=True)


def write_osp(exported: ExportedSystem, out_dir: str | Path) -> Path:
    """Write ``OspSystemStructure.xml`` and copy the FMUs into ``out_dir``.

    Parameters
    ----------
    exported : ExportedSystem
        See :func:`weldcosim.export.export_system`.
    out_dir : str or Path
        The directory to write (created if missing); libcosim is given this directory.

    Returns
    -------
    Path
        The XML file.

    Raises
    ------
    MasterError
        When two instances use different FMU files of the same name.
    """
    out = output_dir(out_dir)
    sources: dict[str, str] = {}
    files: dict[str, Path] = {}
    for name, inst in exported.system.instances.items():
        if files.setdefault(inst.path.name, inst.path.resolve()) != inst.path.resolve():
            raise MasterError(f"{out}: two different FMUs named {inst.path.name}")
        sources[name] = inst.path.name
    for fname, src in files.items():
        if (out / fname).resolve() != src:
            write_bytes(out / fname, src.read_bytes())
    return write_bytes(out / FILE_NAME, osp_text(exported, sources))
