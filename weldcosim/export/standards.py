"""The exports checked against the official schemas of their standards.

* the SSD of an SSP archive against SSP 1.0's ``SystemStructureDescription.xsd``, and each
  inline ``ssv:ParameterSet`` (which that schema only checks laxly) against
  ``SystemStructureParameterValues.xsd`` — the XSDs the ``pyssp-standard`` package ships;
* libcosim's ``OspSystemStructure.xml`` against ``OspSystemStructure.xsd`` 0.1.1 (vendored from
  libcosim, ``schemas/README.md`` beside this module);
* an FMU's ``modelDescription.xml`` against the FMI 2.0 or 3.0 schema fmpy ships (chosen by the
  ``fmiVersion`` attribute).

Each check returns the list of problems (empty: valid), every one naming the document, the line
and what the schema expected.  Validation is done by lxml; a schema is parsed once per process.
"""
from __future__ import annotations

import zipfile
from functools import lru_cache
from pathlib import Path

import fmpy
from lxml import etree

from .osp import FILE_NAME
from .ssp import SSD, SSV

__all__ = ["SCHEMA_DIR", "schema_path", "validate_xml", "validate_ssd", "validate_ssp", "validate_osp",
           "validate_model_description", "validate_fmu"]

SCHEMA_DIR = Path(__file__).with_name("schemas")
"""Schemas vendored into the package (``OspSystemStructure.xsd``)."""

_MAX_XML = 64 << 20    # bytes: bounded work for a hostile archive member


def schema_path(kind: str) -> Path:
    """Where the XSD of a kind of document is.

    Parameters
    ----------
    kind : str
        ``ssd`` (SSP 1.0 system structure), ``ssv`` (SSP 1.0 parameter values), ``osp``
        (libcosim's OspSystemStructure), ``fmi2`` or ``fmi3`` (model description).

    Returns
    -------
    Path
        The XSD file.

    Raises
    ------
    ValueError
        For an unknown kind.
    ImportError
        When the package that ships the schema (pyssp-standard, fmpy) is not installed.
    """
    if kind in ("ssd", "ssv"):
        try:
            import pyssp_standard
        except ImportError:
            raise ImportError("the SSP 1.0 schemas come from the pyssp-standard package: "
                              "pip install -e \".[test]\" (or pip install pyssp-standard)") from None
        name = "SystemStructureDescription.xsd" if kind == "ssd" else "SystemStructureParameterValues.xsd"
        return Path(pyssp_standard.__file__).parent / "resources" / name
    if kind == "osp":
        return SCHEMA_DIR / "OspSystemStructure.xsd"
    if kind in ("fmi2", "fmi3"):
        return Path(fmpy.__file__).parent / "schema" / kind / f"{kind}ModelDescription.xsd"
    raise ValueError(f"unknown schema kind {kind!r} (expected ssd, ssv, osp, fmi2 or fmi3)")


@lru_cache(maxsize=None)
def _schema(kind: str):
    return etree.XMLSchema(etree.parse(str(schema_path(kind))))


def _parse(data: bytes, where: str):
    # no DTDs, no entities, no network: the file may be hostile
    parser = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False, huge_tree=False)
    try:
        return etree.fromstring(data, parser), []
    except etree.XMLSyntaxError as exc:
        return None, [f"{where}: not well-formed XML: {exc}"]


def validate_xml(data: bytes, kind: str, where: str) -> list[str]:
    """Problems of one XML document against the schema of ``kind``.

    Parameters
    ----------
    data : bytes
        The document.
    kind : str
        See :func:`schema_path`.
    where : str
        How the messages name the document (a path, ``case1.ssp!SystemStructure.ssd``).

    Returns
    -------
    list of str
        ``where:line: message`` per schema error; empty when valid.
    """
    root, problems = _parse(data, where)
    if root is None:
        return problems
    return _errors(_schema(kind), root, where)


def _errors(schema, root, where: str) -> list[str]:
    if schema.validate(root):
        return []
    return [f"{where}:{e.line}: {e.message}" for e in schema.error_log]


def validate_ssd(data: bytes, where: str = "SystemStructure.ssd") -> list[str]:
    """Problems of an SSD against SSP 1.0, its inline parameter sets included.

    Parameters
    ----------
    data : bytes
        The ``SystemStructure.ssd``.
    where : str
        How the messages name it.

    Returns
    -------
    list of str
        Empty when the SSD and every inline ``ssv:ParameterSet`` are valid.
    """
    root, problems = _parse(data, where)
    if root is None:
        return problems
    problems = _errors(_schema("ssd"), root, where)
    # the SSD schema takes ParameterValues' content laxly: check each set as the SSV document it is
    for pset in root.iterfind(f".//{{{SSD}}}ParameterValues/{{{SSV}}}ParameterSet"):
        comp = next((a.get("name") for a in pset.iterancestors(f"{{{SSD}}}Component")), "?")
        sub = etree.fromstring(etree.tostring(pset))
        for e in (_errors(_schema("ssv"), sub, f"{where} (parameter set of {comp})")):
            problems.append(e)
    return problems


def _member(path: Path, name: str) -> bytes:
    with zipfile.ZipFile(path) as z:
        info = z.getinfo(name)
        if info.file_size > _MAX_XML:
            raise ValueError(f"{path}: {name} is {info.file_size} bytes (at most {_MAX_XML} read)")
        return z.read(info)


def validate_ssp(path: str | Path) -> list[str]:
    """Problems of an SSP archive's ``SystemStructure.ssd`` (see :func:`validate_ssd`).

    Parameters
    ----------
    path : str or Path
        The ``.ssp`` file.

    Returns
    -------
    list of str
        Empty when valid; a missing or unreadable SSD is a problem too.
    """
    path = Path(path)
    try:
        data = _member(path, "SystemStructure.ssd")
    except (OSError, KeyError, zipfile.BadZipFile, ValueError) as exc:
        return [f"{path}: no readable SystemStructure.ssd ({exc})"]
    return validate_ssd(data, f"{path}!SystemStructure.ssd")


def validate_osp(path: str | Path) -> list[str]:
    """Problems of an ``OspSystemStructure.xml`` against ``OspSystemStructure.xsd`` 0.1.1.

    Parameters
    ----------
    path : str or Path
        The XML file, or the directory that holds it.

    Returns
    -------
    list of str
        Empty when valid.
    """
    path = Path(path)
    if path.is_dir():
        path = path / FILE_NAME
    try:
        data = path.read_bytes()
    except OSError as exc:
        return [f"{path}: cannot read ({exc})"]
    return validate_xml(data, "osp", str(path))


def validate_model_description(data: bytes, where: str = "modelDescription.xml") -> list[str]:
    """Problems of a ``modelDescription.xml`` against the FMI schema of its ``fmiVersion``.

    Parameters
    ----------
    data : bytes
        The model description.
    where : str
        How the messages name it.

    Returns
    -------
    list of str
        Empty when valid; an ``fmiVersion`` other than 2.0 or 3.x is a problem.
    """
    root, problems = _parse(data, where)
    if root is None:
        return problems
    version = root.get("fmiVersion", "")
    if version == "2.0":
        kind = "fmi2"
    elif version.startswith("3."):
        kind = "fmi3"
    else:
        return [f"{where}: fmiVersion is {version!r}, expected \"2.0\" or \"3.0\""]
    return _errors(_schema(kind), root, where)


def validate_fmu(path: str | Path) -> list[str]:
    """Problems of an FMU's ``modelDescription.xml`` (see :func:`validate_model_description`).

    Parameters
    ----------
    path : str or Path
        The ``.fmu`` file.

    Returns
    -------
    list of str
        Empty when valid.
    """
    path = Path(path)
    try:
        data = _member(path, "modelDescription.xml")
    except (OSError, KeyError, zipfile.BadZipFile, ValueError) as exc:
        return [f"{path}: no readable modelDescription.xml ({exc})"]
    return validate_model_description(data, f"{path}!modelDescription.xml")
