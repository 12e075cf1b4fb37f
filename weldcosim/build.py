"""Build the component FMUs from ``components/`` (``weldcosim.components``) with pythonfmu.

Each FMU gets its own Python package, ``wcs_<role>_<hash>``, holding its
component module, the shared FMI glue (``weldcosim/fmu.py``), the contract
and a copy of the laws; the hash covers every source file that goes in, the
pythonfmu version and this builder, so FMUs from different versions of the
code never share a module in one process (pythonfmu loads all FMUs into the
host's interpreter, keyed by module name).  The component module imports
absolutely (``from weldcosim.fmu import Component``); in the FMU those
imports point into its own package.  Where the sources are and where FMUs go
by default: :mod:`weldcosim.paths`.
"""
from __future__ import annotations

import ast
import hashlib
import os
import re
import shutil
import sys
import tempfile
import zipfile
from pathlib import Path
from typing import Callable, Iterable

import pythonfmu
from pythonfmu.builder import FmuBuilder

from .contract import ROLES
from .paths import COMPONENTS_DIR, PACKAGE_DIR, default_fmu_dir

__all__ = ["BuildError", "SHIPPED_MODULES", "rewrite_imports", "source_hash", "module_name", "fmu_path",
           "built_module", "is_up_to_date", "build_fmu", "build_all", "validate"]

# what of weldcosim an FMU carries, and so what a component module may import from it
SHIPPED_MODULES = ("fmu", "contract", "laws")
"""The modules of weldcosim an FMU carries, and so what a component module may import."""


class BuildError(RuntimeError):
    """A component cannot be built into an FMU (e.g. it imports what the FMU does not carry)."""


def _sources(role, laws_dir, components_dir):
    """(path inside the package, file) of everything FMU ``role`` contains."""
    files = [(f"{role}.py", components_dir / f"{role}.py"),     # becomes the slave module
             ("fmu.py", PACKAGE_DIR / "fmu.py"),
             ("contract.py", PACKAGE_DIR / "contract.py")]
    files += [(f"laws/{p.name}", p) for p in sorted(Path(laws_dir).glob("*.py"))]
    return files


def _weldcosim_imports(tree):
    """(node, module, names) of every import of weldcosim (or a relative one) in a parsed module."""
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level or (node.module or "").split(".")[0] == "weldcosim":
                yield node, "." * node.level + (node.module or ""), [a.name for a in node.names]
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.name.split(".")[0] == "weldcosim":
                    yield node, a.name, None


def rewrite_imports(path: str | Path, package: str) -> str:
    """The code of component module ``path`` with its ``from weldcosim... import`` pointing to ``package``.

    Only ``from weldcosim.<m> import ...`` / ``from weldcosim import <m>`` with ``<m>`` one of
    :data:`SHIPPED_MODULES` can work inside an FMU; anything else (``import weldcosim``, a
    relative import, another module of weldcosim) is refused here rather than failing when
    the FMU is instantiated, or silently running the host's copy of weldcosim.

    Parameters
    ----------
    path : str or Path
        The component module (``components/<role>.py``).
    package : str
        The FMU's package (``wcs_<role>_<hash>``) that replaces ``weldcosim``.

    Returns
    -------
    str
        The rewritten source code.

    Raises
    ------
    BuildError
        For an import an FMU cannot satisfy, naming the file and line.
    """
    path = Path(path)
    code = path.read_bytes()
    lines = code.splitlines(keepends=True)
    starts = [0]
    for line in lines:
        starts.append(starts[-1] + len(line))
    edits = []
    for node, module, names in _weldcosim_imports(ast.parse(code, str(path))):
        where = f"{path}:{node.lineno}"
        if module.startswith("."):
            raise BuildError(f"{where}: relative import 'from {module} import ...': a component imports "
                             f"absolutely, e.g. 'from weldcosim.fmu import Component'")
        if names is None:
            raise BuildError(f"{where}: 'import {module}' in a component: write 'from weldcosim.<module> "
                             f"import ...' (the FMU carries its own copy of weldcosim's "
                             f"{', '.join(SHIPPED_MODULES)})")
        parts = module.split(".")
        if len(parts) == 1 and "*" in names:
            raise BuildError(f"{where}: 'from weldcosim import *' is not supported in a component")
        for sub in [parts[1]] if len(parts) > 1 else names:
            if sub not in SHIPPED_MODULES:
                raise BuildError(f"{where}: imports weldcosim.{sub}, which an FMU does not carry "
                                 f"(only weldcosim.{', weldcosim.'.join(SHIPPED_MODULES)})")
        # ast offsets are in UTF-8 bytes
        m = re.compile(rb"from\s+(weldcosim)\b").match(code, starts[node.lineno - 1] + node.col_offset)
        if m is None:
            raise BuildError(f"{where}: cannot rewrite this import; write it on one line as "
                             f"'from {module} import ...'")
        edits.append(m.span(1))
    for a, b in sorted(edits, reverse=True):
        code = code[:a] + package.encode() + code[b:]
    return code.decode("utf-8")


def source_hash(role: str, laws_dir: str | Path | None = None, components_dir: str | Path | None = None) -> str:
    """Hash of the sources, the pythonfmu version and this builder, for one FMU.

    Parameters
    ----------
    role : str
        A role of the contract.
    laws_dir : str or Path, optional
        The laws package (default: ``weldcosim/laws``).
    components_dir : str or Path, optional
        The component modules (default: :data:`weldcosim.paths.COMPONENTS_DIR`).

    Returns
    -------
    str
        12 hexadecimal digits of a SHA-256.
    """
    laws_dir = Path(laws_dir or PACKAGE_DIR / "laws")
    components_dir = Path(components_dir or COMPONENTS_DIR)
    # this file is hashed too: a change in how FMUs are assembled rebuilds them
    h = hashlib.sha256(f"{pythonfmu.__version__}|{role}".encode() + Path(__file__).read_bytes())
    for arc, path in _sources(role, laws_dir, components_dir):
        h.update(arc.encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()[:12]


def module_name(role: str, digest: str) -> str:
    """Name of the package holding FMU ``role``'s code; pythonfmu loads ``<name>_fmu``.

    Parameters
    ----------
    role : str
        A role of the contract.
    digest : str
        Its :func:`source_hash`.

    Returns
    -------
    str
        ``wcs_<role>_<digest>``.
    """
    return f"wcs_{role}_{digest}"


def fmu_path(role: str, out: str | Path | None = None) -> Path:
    """Where FMU ``role`` is (or goes).

    Parameters
    ----------
    role : str
        A role of the contract.
    out : str or Path, optional
        The FMU directory (default: :func:`weldcosim.paths.default_fmu_dir`).

    Returns
    -------
    Path
        ``<out>/<ModelName>.fmu``.
    """
    return Path(out if out is not None else default_fmu_dir()) / f"{ROLES[role].model_name}.fmu"


def built_module(path: str | Path) -> str | None:
    """The Python module an FMU loads (``resources/slavemodule.txt``).

    Parameters
    ----------
    path : str or Path
        An FMU file.

    Returns
    -------
    str or None
        None when the file is missing or is not a pythonfmu FMU.
    """
    try:
        with zipfile.ZipFile(path) as z:
            return z.read("resources/slavemodule.txt").decode().strip()
    except (OSError, KeyError, zipfile.BadZipFile):
        return None


def is_up_to_date(role: str, out: str | Path | None = None, laws_dir: str | Path | None = None,
                  components_dir: str | Path | None = None) -> bool:
    """Whether FMU ``role`` in ``out`` was built from the current sources.

    Parameters
    ----------
    role : str
        A role of the contract.
    out : str or Path, optional
        The FMU directory (default: :func:`weldcosim.paths.default_fmu_dir`).
    laws_dir, components_dir : str or Path, optional
        The sources (see :func:`source_hash`).

    Returns
    -------
    bool
    """
    return built_module(fmu_path(role, out)) == module_name(role, source_hash(role, laws_dir, components_dir)) + "_fmu"


def build_fmu(role: str, out: str | Path | None = None, laws_dir: str | Path | None = None,
              components_dir: str | Path | None = None, force: bool = False) -> tuple[Path, bool]:
    """Build one component FMU (unless it is up to date).

    Parameters
    ----------
    role : str
        A role of the contract.
    out : str or Path, optional
        The FMU directory, created if needed (default: :func:`weldcosim.paths.default_fmu_dir`).
    laws_dir, components_dir : str or Path, optional
        The sources (see :func:`source_hash`).
    force : bool
        Build even when it is up to date.

    Returns
    -------
    (path, built) : tuple of (Path, bool)
        The FMU, and False if it was up to date.

    Raises
    ------
    BuildError
        When the component imports what an FMU does not carry.
    """
    laws_dir = Path(laws_dir or PACKAGE_DIR / "laws")
    components_dir = Path(components_dir or COMPONENTS_DIR)
    out = Path(out if out is not None else default_fmu_dir())
    dest = fmu_path(role, out)
    digest = source_hash(role, laws_dir, components_dir)
    name = module_name(role, digest)
    if not force and built_module(dest) == name + "_fmu":
        return dest, False
    out.mkdir(parents=True, exist_ok=True)
    cls = ROLES[role].model_name
    with tempfile.TemporaryDirectory(prefix="weldcosim_build_") as tmp:
        stage = Path(tmp)
        pkg = stage / name
        (pkg / "laws").mkdir(parents=True)
        (pkg / "__init__.py").write_text(f'"""{cls} FMU code, build {digest} (generated by weldcosim.build)."""\n')
        component, *shared = _sources(role, laws_dir, components_dir)
        for arc, path in shared:
            shutil.copy2(path, pkg / arc)
        # pythonfmu's loader only handles a slave class defined in the slave module
        # itself (a re-exported class corrupts the interpreter on the second
        # instantiation), so the component module becomes the slave module, its
        # weldcosim imports pointing into the package.
        script = stage / f"{name}_fmu.py"
        script.write_text(rewrite_imports(component[1], name))
        try:
            # build beside the destination, then rename: processes building at the same time
            # (parallel runs) never see a half-written FMU
            partial = out / f".{cls}.{os.getpid()}.fmu"
            FmuBuilder.build_FMU(script, dest=partial, project_files=[pkg])
            os.replace(partial, dest)
        finally:
            # the builder imported the staged package: forget it, it is about to vanish
            for mod in [m for m in sys.modules if m.startswith(name)]:
                del sys.modules[mod]
            if str(stage) in sys.path:
                sys.path.remove(str(stage))
    return dest, True


def build_all(out: str | Path | None = None, force: bool = False, roles: Iterable[str] | None = None,
              log: Callable[[str], object] | None = print) -> dict[str, Path]:
    """Build every (or the named) component FMU that is missing or stale.

    Parameters
    ----------
    out : str or Path, optional
        The FMU directory (default: :func:`weldcosim.paths.default_fmu_dir`).
    force : bool
        Rebuild those that are up to date too.
    roles : iterable of str, optional
        The roles to build (default: all four).
    log : callable(str), optional
        Receives a line per FMU (``built`` or ``up to date``); None is silent.

    Returns
    -------
    dict of str to Path
        Role -> its FMU.

    Raises
    ------
    BuildError
        When a component cannot be built.
    """
    out = Path(out if out is not None else default_fmu_dir())
    paths = {}
    for role in ROLES if roles is None else roles:
        path, built = build_fmu(role, out, force=force)
        if log:
            log(f"{'built     ' if built else 'up to date'} {path}")
        paths[role] = path
    return paths


def validate(path: str | Path) -> list[str]:
    """Problems ``fmpy validate`` finds in an FMU.

    Parameters
    ----------
    path : str or Path
        An FMU file.

    Returns
    -------
    list of str
        Empty when the FMU is clean.
    """
    from fmpy.validation import validate_fmu
    return validate_fmu(str(path))
