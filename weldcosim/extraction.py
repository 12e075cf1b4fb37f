"""Extracted copies of FMUs and their model descriptions: per unit, or, in a process that does run after run,
one per FMU content.

By default each unit extracts its FMU into a private temporary directory
(:func:`weldcosim.safeio.temp_dir`) and removes it when it closes.  A sweep's
worker process does many runs with the same FMUs, and extracting four FMUs
and removing them again was a large part of a short run's cost: there
:func:`keep_extracted` makes the in-process units share one extraction per
FMU content, for the rest of the process (:func:`forget_extracted` removes
them; a killed process's are removed by
:func:`weldcosim.safeio.clean_stale_temp_dirs`).

The key is the SHA-256 of the bytes extracted, read once from the file: a
file changed or replaced between runs is extracted again, and what was
hashed is what was extracted.  Files larger than :data:`MAX_KEPT_BYTES` are
extracted per unit as by default.  While extractions are kept, :func:`model_description`
keeps each FMU's parsed ``modelDescription.xml`` by the same key (parsing and validating it
against the FMI schema took about 0.03 s of CPU per run and FMU in a worker); the object is
shared by the runs, which only read it.
"""
from __future__ import annotations

import hashlib
import io
import os
import shutil
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.model_description import ModelDescription

from .safeio import temp_dir

__all__ = ["extract_fmu", "release_fmu", "keep_extracted", "forget_extracted", "model_description",
           "MAX_KEPT_BYTES"]

MAX_KEPT_BYTES = 64 * 2**20
"""The largest FMU file kept extracted [bytes] (it is read into memory to be hashed and extracted)."""

_kept: dict[str, str] | None = None
"""SHA-256 of an FMU's bytes -> its extracted directory; None: nothing is kept (the default)."""

_described: dict[str, ModelDescription] = {}
"""SHA-256 of an FMU's bytes -> its parsed model description, while :data:`_kept` is not None."""


def keep_extracted() -> None:
    """From now on, :func:`extract_fmu` keeps one extraction per FMU content for the process."""
    global _kept
    if _kept is None:
        _kept = {}


def forget_extracted() -> None:
    """Remove the kept extractions and keep none from now on (the units using them must be closed)."""
    global _kept
    kept, _kept = _kept or {}, None
    _described.clear()
    for unzip in kept.values():
        shutil.rmtree(unzip, ignore_errors=True)


def _read(path: Path) -> bytes | None:
    """The file's bytes if it is small enough to keep, else None."""
    with open(path, "rb") as f:
        if os.fstat(f.fileno()).st_size > MAX_KEPT_BYTES:
            return None
        return f.read(MAX_KEPT_BYTES + 1)


def model_description(path: str | Path) -> ModelDescription:
    """The FMU's parsed ``modelDescription.xml`` (fmpy's, validated): read from the file, or, while
    extractions are kept (:func:`keep_extracted`), once per FMU content for the process.

    Parameters
    ----------
    path : str or Path
        The FMU.

    Returns
    -------
    fmpy.model_description.ModelDescription
        Kept: the same object for every run (read it, do not change it).

    Raises
    ------
    Exception
        What fmpy raises for a file that is not an FMU or an invalid model description.
    """
    data = _read(Path(path)) if _kept is not None else None
    if data is None or len(data) > MAX_KEPT_BYTES:
        return read_model_description(str(path))
    key = hashlib.sha256(data).hexdigest()
    md = _described.get(key)
    if md is None:
        md = _described[key] = read_model_description(io.BytesIO(data))   # the bytes hashed
    return md


def extract_fmu(path: str | Path) -> str:
    """A directory with the FMU's files: a new one, or one kept for this content (:func:`keep_extracted`).

    Parameters
    ----------
    path : str or Path
        The FMU (already checked: :class:`weldcosim.system.Instance`).

    Returns
    -------
    str
        Give it back with :func:`release_fmu`.
    """
    data = _read(Path(path)) if _kept is not None else None
    if data is None or len(data) > MAX_KEPT_BYTES:
        return str(extract(str(path), unzipdir=temp_dir("fmu")))     # named: removed after a SIGKILL
    assert _kept is not None
    key = hashlib.sha256(data).hexdigest()
    unzip = _kept.get(key)
    if unzip is None or not os.path.isdir(unzip):
        # the bytes hashed, not the file again: a file swapped meanwhile cannot be kept under this key
        unzip = str(extract(io.BytesIO(data), unzipdir=temp_dir("fmu")))
        _kept[key] = unzip
    return unzip


def release_fmu(unzip: str) -> None:
    """Remove a directory :func:`extract_fmu` gave, unless it is kept.

    Parameters
    ----------
    unzip : str
    """
    if _kept is None or unzip not in _kept.values():
        shutil.rmtree(unzip, ignore_errors=True)
