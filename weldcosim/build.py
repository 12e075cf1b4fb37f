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

``fmi=3`` builds the same sources as FMI 3.0 co-simulation FMUs with
pythonfmu3: the package's ``fmu.py`` is then ``weldcosim/fmu3.py`` (the FMI 3.0
glue), the component module is the package's ``component.py``, and a
generated slave module subclasses its class with ``Fmi3Slave`` among the
bases, the text pythonfmu3's loader looks for.  They go to ``fmi3/`` under the
FMU directory (:func:`fmi_dir`).
"""
from __future__ import annotations

import ast
import hashlib
import os
import re
import shutil
import sys
import zipfile
from pathlib import Path
from typing import Callable, Iterable

import pythonfmu
import pythonfmu3
from fmpy.validation import validate_fmu
from pythonfmu3.builder import FmuBuilder as Fmu3Builder
from pythonfmu.builder import FmuBuilder

from . import compiled
from .contract import ROLES
from .paths import COMPONENTS_DIR, FMU_DIR_ENV, PACKAGE_DIR, default_fmu_dir
from .safeio import ZIP_ERRORS, UnsafePathError, output_dir, refuse_symlink, temp_dir, write_bytes

__all__ = ["BuildError", "SHIPPED_MODULES", "FMI_VERSIONS", "fmi_dir", "rewrite_imports", "component_info", "shipped_components",
           "source_hash", "module_name", "fmu_path", "built_module", "is_up_to_date", "build_fmu",
           "build_component", "build_all", "validate"]

# what of weldcosim an FMU carries, and so what a component module may import from it
SHIPPED_MODULES = ("fmu", "contract", "laws")
"""The modules of weldcosim an FMU carries, and so what a component module may import."""


FMI_VERSIONS = (2, 3)
"""The FMI versions the kit builds: 2 (pythonfmu, :mod:`weldcosim.fmu`), 3 (pythonfmu3, :mod:`weldcosim.fmu3`)."""


class BuildError(RuntimeError):
    """A component cannot be built into an FMU (e.g. it imports what the FMU does not carry)."""


def _check_fmi(fmi):
    if fmi not in FMI_VERSIONS:
        raise BuildError(f"FMI version {fmi!r}: expected 2 or 3")
    return fmi


def fmi_dir(fmu_dir: str | Path | None = None, fmi: int = 2) -> Path:
    """The folder of a version's FMUs: the FMU directory itself for FMI 2.0, its ``fmi3/`` for FMI 3.0.

    Both versions' FMUs have the same file names (``Plant.fmu``), so they never share a folder.

    Parameters
    ----------
    fmu_dir : str or Path, optional
        The FMU directory (default: :func:`weldcosim.paths.default_fmu_dir`).
    fmi : int
        2 or 3.

    Returns
    -------
    Path

    Raises
    ------
    BuildError
        For another FMI version.
    """
    base = Path(fmu_dir if fmu_dir is not None else default_fmu_dir())
    return base / "fmi3" if _check_fmi(fmi) == 3 else base


def _sources(component_file, laws_dir, fmi=2):
    """(path inside the package, file) of everything the FMU of ``component_file`` contains."""
    # FMI 3.0: the package's fmu.py is fmu3.py, so the component's 'from weldcosim.fmu import' gets its glue
    files = [(Path(component_file).name, Path(component_file)),     # the component module
             ("fmu.py", PACKAGE_DIR / ("fmu3.py" if fmi == 3 else "fmu.py")),
             ("fmucore.py", PACKAGE_DIR / "fmucore.py"),
             ("contract.py", PACKAGE_DIR / "contract.py")]
    files += [(f"laws/{p.name}", p) for p in sorted(Path(laws_dir).glob("*.py"))]
    return files


def component_info(path: str | Path) -> tuple[str, str]:
    """The component class a module defines and the role it plays, read without importing it.

    The class is the one that assigns ``role = "<role>"`` in its body; its
    name becomes the FMU's model name.

    Parameters
    ----------
    path : str or Path
        A component module.

    Returns
    -------
    (class_name, role) : tuple of str

    Raises
    ------
    BuildError
        When the file is missing or not Python, or it defines no such class, or more
        than one, or the role is not one of the contract's.
    """
    path = Path(path)
    try:
        tree = ast.parse(path.read_bytes(), str(path))
    except (OSError, SyntaxError) as exc:
        raise BuildError(f"{path}: cannot read the component: {exc}") from None
    found = []
    for node in tree.body:
        if isinstance(node, ast.ClassDef):
            for stmt in node.body:
                if (isinstance(stmt, ast.Assign) and any(isinstance(t, ast.Name) and t.id == "role"
                                                         for t in stmt.targets)
                        and isinstance(stmt.value, ast.Constant) and isinstance(stmt.value.value, str)):
                    found.append((node.name, stmt.value.value, node.lineno))
    if len(found) != 1:
        raise BuildError(f"{path}: expected one class with 'role = \"<role>\"' in its body (a subclass of "
                         f"weldcosim.fmu.Component), found {len(found)}"
                         + (": " + ", ".join(f"{c} (line {n})" for c, _, n in found) if found else ""))
    cls, role, line = found[0]
    if role not in ROLES:
        raise BuildError(f"{path}:{line}: {cls}.role = {role!r}: expected one of {', '.join(ROLES)}")
    return cls, role


def shipped_components(components_dir: str | Path | None = None) -> dict[str, str]:
    """Every component module shipped in ``components/``: the built-in ones and the replacements.

    Parameters
    ----------
    components_dir : str or Path, optional
        Default: :data:`weldcosim.paths.COMPONENTS_DIR`.

    Returns
    -------
    dict of str to str
        Component name (the module's file name without ``.py``) -> the role it plays;
        the four built-in ones first, under their role's name.
    """
    components_dir = Path(components_dir or COMPONENTS_DIR)
    found = {p.stem: component_info(p)[1] for p in sorted(components_dir.glob("*.py")) if p.stem != "__init__"}
    return {**{r: found.pop(r) for r in ROLES if r in found}, **found}


def _component_file(component, components_dir):
    path = Path(components_dir or COMPONENTS_DIR) / f"{component}.py"
    if not path.is_file():
        raise BuildError(f"no component '{component}' ({path} not found); shipped: "
                         f"{', '.join(shipped_components(components_dir))}")
    return path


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


def _hash(component_file, laws_dir, fmi=2):
    # this file is hashed too: a change in how FMUs are assembled rebuilds them
    tool = pythonfmu3.__version__ if fmi == 3 else pythonfmu.__version__
    h = hashlib.sha256(f"{tool}|{fmi}|{Path(component_file).stem}|{compiled.tag(laws_dir)}".encode()
                       + Path(__file__).read_bytes())
    for arc, path in _sources(component_file, laws_dir, fmi):
        h.update(arc.encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()[:12]


def source_hash(component: str, laws_dir: str | Path | None = None, components_dir: str | Path | None = None,
                fmi: int = 2) -> str:
    """Hash of the sources, the FMI version, the pythonfmu(3) version and this builder, for one FMU.

    Parameters
    ----------
    component : str
        A shipped component: a role (its built-in FMU) or a replacement (``"roller_sensor"``).
    laws_dir : str or Path, optional
        The laws package (default: ``weldcosim/laws``).
    components_dir : str or Path, optional
        The component modules (default: :data:`weldcosim.paths.COMPONENTS_DIR`).
    fmi : int
        2 or 3.

    Returns
    -------
    str
        12 hexadecimal digits of a SHA-256.
    """
    return _hash(_component_file(component, components_dir), Path(laws_dir or PACKAGE_DIR / "laws"), _check_fmi(fmi))


def module_name(component: str, digest: str) -> str:
    """Name of the package holding a component's FMU code; pythonfmu loads ``<name>_fmu``.

    Parameters
    ----------
    component : str
        A component name (a role, a replacement, or a module's file name without ``.py``).
    digest : str
        Its :func:`source_hash`.

    Returns
    -------
    str
        ``wcs_<component>_<digest>``.
    """
    return f"wcs_{re.sub(r'[^0-9A-Za-z_]', '_', component)}_{digest}"


def fmu_path(component: str, out: str | Path | None = None, fmi: int = 2) -> Path:
    """Where a shipped component's FMU is (or goes).

    Parameters
    ----------
    component : str
        A role (its built-in FMU) or a shipped replacement.
    out : str or Path, optional
        The FMU directory (default: :func:`weldcosim.paths.default_fmu_dir`).
    fmi : int
        2, or 3 for the FMI 3.0 FMU (in ``<out>/fmi3/``, :func:`fmi_dir`).

    Returns
    -------
    Path
        ``<out>/<ModelName>.fmu`` (FMI 3.0: ``<out>/fmi3/<ModelName>.fmu``).
    """
    model = ROLES[component].model_name if component in ROLES else \
        component_info(_component_file(component, None))[0]
    return fmi_dir(out, fmi) / f"{model}.fmu"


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
    except ZIP_ERRORS:           # a corrupt zip too (zlib.error, RuntimeError): Instance says why
        return None


def is_up_to_date(component: str, out: str | Path | None = None, laws_dir: str | Path | None = None,
                  components_dir: str | Path | None = None, fmi: int = 2) -> bool:
    """Whether a shipped component's FMU in ``out`` was built from the current sources.

    Parameters
    ----------
    component : str
        A role or a shipped replacement.
    out : str or Path, optional
        The FMU directory (default: :func:`weldcosim.paths.default_fmu_dir`).
    laws_dir, components_dir : str or Path, optional
        The sources (see :func:`source_hash`).
    fmi : int
        2 or 3.

    Returns
    -------
    bool
    """
    digest = source_hash(component, laws_dir, components_dir, fmi)
    return built_module(fmu_path(component, out, fmi)) == module_name(component, digest) + "_fmu"


_FMI3_SLAVE = '''"""{cls} as an FMI 3.0 co-simulation FMU, build {digest} (generated by weldcosim.build).

pythonfmu3 takes the first class of this module whose bases name Fmi3Slave.
"""
from {package}.fmu import Fmi3Slave
from {package}.component import {cls} as _Component


class {cls}(_Component, Fmi3Slave):
    """{cls} (FMI 3.0)."""
'''


def _build(component_file, laws_dir, dest, force, fmi=2):
    """Build the FMU of ``component_file`` at ``dest`` unless it is up to date; returns whether it built."""
    cls, _ = component_info(component_file)
    digest = _hash(component_file, laws_dir, fmi)
    name = module_name(Path(component_file).stem, digest)
    if not force and built_module(dest) == name + "_fmu":
        return False
    output_dir(dest.parent, "FMU directory")
    refuse_symlink(dest)
    stage = temp_dir("build")
    try:
        pkg = stage / name
        (pkg / "laws").mkdir(parents=True)
        (pkg / "__init__.py").write_text(f'"""{cls} FMU code, build {digest} (generated by weldcosim.build)."""\n')
        component, *shared = _sources(component_file, laws_dir, fmi)
        for arc, path in shared:
            shutil.copy2(path, pkg / arc)
        # the compiled copy of the laws, where this machine builds one (weldcosim.compiled)
        carried = compiled.compiled_laws(laws_dir)
        if carried:
            with open(pkg / "laws" / "__init__.py", "a") as init:
                init.write(compiled.alias_code(carried[0].name, laws_dir))
        # pythonfmu's loader only handles a slave class defined in the slave module
        # itself (a re-exported class corrupts the interpreter on the second
        # instantiation), so the component module becomes the slave module, its
        # weldcosim imports pointing into the package.
        script = stage / f"{name}_fmu.py"
        if fmi == 3:
            # pythonfmu3 finds the slave class by the text 'Fmi3Slave' among its bases: a generated
            # module subclasses the component, which keeps its own file (and line numbers)
            (pkg / "component.py").write_text(rewrite_imports(component[1], name))
            script.write_text(_FMI3_SLAVE.format(cls=cls, digest=digest, package=name))
        else:
            script.write_text(rewrite_imports(component[1], name))
        try:
            # build beside the destination, then rename: processes building at the same time
            # (parallel runs) never see a half-written FMU
            partial = refuse_symlink(dest.parent / f".{dest.stem}.{os.getpid()}.fmu")
            if fmi == 3:           # pythonfmu3 writes <dest dir>/<model>.fmu
                (stage / "out").mkdir()
                shutil.copyfile(Fmu3Builder.build_FMU(script, dest=stage / "out", project_files=[pkg, *carried]), partial)
            else:
                FmuBuilder.build_FMU(script, dest=partial, project_files=[pkg, *carried])
            try:
                write_bytes(dest, partial.read_bytes())      # refuses a link planted at dest
            finally:
                partial.unlink(missing_ok=True)
        finally:
            # the builder imported the staged package: forget it, it is about to vanish
            for mod in [m for m in sys.modules if m.startswith(name)]:
                del sys.modules[mod]
            if str(stage) in sys.path:
                sys.path.remove(str(stage))
    finally:
        shutil.rmtree(stage, ignore_errors=True)
    return True


def build_fmu(component: str, out: str | Path | None = None, laws_dir: str | Path | None = None,
              components_dir: str | Path | None = None, force: bool = False, fmi: int = 2) -> tuple[Path, bool]:
    """Build one shipped component's FMU (unless it is up to date).

    Parameters
    ----------
    component : str
        A role (its built-in FMU) or a shipped replacement (``"kanayama_controller"``).
    out : str or Path, optional
        The FMU directory, created if needed (default: :func:`weldcosim.paths.default_fmu_dir`).
    laws_dir, components_dir : str or Path, optional
        The sources (see :func:`source_hash`).
    force : bool
        Build even when it is up to date.
    fmi : int
        2, or 3 for an FMI 3.0 FMU in ``<out>/fmi3/`` (:func:`fmi_dir`).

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
    dest = fmu_path(component, out, fmi)
    return dest, _build(_component_file(component, components_dir), laws_dir, dest, force, fmi)


def build_component(path: str | Path, out: str | Path | None = None, force: bool = False,
                    fmi: int = 2) -> tuple[Path, bool]:
    """Build a component module of your own (a :class:`weldcosim.fmu.Component` subclass) into an FMU.

    Its Python package is named after the file and a hash of its content and
    of the shipped glue, contract and laws, so two versions of it never share
    a module in one process.

    Parameters
    ----------
    path : str or Path
        The component module (``my_controller.py``).
    out : str or Path, optional
        The ``.fmu`` file to write, or a directory for ``<ClassName>.fmu``
        (default: beside the module).
    force : bool
        Build even when it is up to date.
    fmi : int
        2, or 3 for an FMI 3.0 FMU (the default place is then ``fmi3/<ClassName>.fmu`` beside the
        module, or in the directory ``out``).

    Returns
    -------
    (path, built) : tuple of (Path, bool)
        The FMU, and False if it was up to date.

    Raises
    ------
    BuildError
        When the module defines no component class, or imports what an FMU does not carry.
    """
    _check_fmi(fmi)
    path = Path(path).resolve()
    cls, _ = component_info(path)
    dest = Path(out) if out is not None else path.parent
    if dest.suffix != ".fmu":
        dest = fmi_dir(dest, fmi) / f"{cls}.fmu"
    return dest, _build(path, PACKAGE_DIR / "laws", dest, force, fmi)


def build_all(out: str | Path | None = None, force: bool = False, roles: Iterable[str] | None = None,
              log: Callable[[str], object] | None = print, fmi: int = 2) -> dict[str, Path]:
    """Build every (or the named) shipped component FMU that is missing or stale.

    Parameters
    ----------
    out : str or Path, optional
        The FMU directory (default: :func:`weldcosim.paths.default_fmu_dir`).
    force : bool
        Rebuild those that are up to date too.
    roles : iterable of str, optional
        The components to build: roles (their built-in FMUs) or shipped
        replacements (default: all of :func:`shipped_components`).
    log : callable(str), optional
        Receives a line per FMU (``built`` or ``up to date``); None is silent.
    fmi : int
        2, or 3 for FMI 3.0 FMUs, which go to ``<out>/fmi3/`` (:func:`fmi_dir`).

    Returns
    -------
    dict of str to Path
        Component -> its FMU.

    Raises
    ------
    BuildError
        When a component cannot be built.
    """
    out = Path(out if out is not None else default_fmu_dir())
    paths = {}
    for component in shipped_components() if roles is None else roles:
        try:
            path, built = build_fmu(component, out, force=force, fmi=fmi)
        except UnsafePathError:       # a planted link: its own message names it
            raise
        except OSError as exc:        # a read-only or full FMU directory: one message naming it
            raise BuildError(f"FMU directory {out}: cannot build {component} there ({exc.strerror or exc}); "
                             f"choose another with --fmu-dir or ${FMU_DIR_ENV}") from None
        if log:
            log(f"{'built     ' if built else 'up to date'} {path}")
        paths[component] = path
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
    return validate_fmu(str(path))
