"""Compiled copies of the laws: the same Python modules compiled to C by mypyc, for the FMUs.

An FMU carries its laws as Python (``<package>.laws``, :mod:`weldcosim.build`) and,
where this machine can compile them, also as C extension modules in a package of its
own, ``wcs_laws_<digest>``, whose name is fixed by the laws' sources, the compiler and
the Python ABI. The FMU's ``laws/__init__.py`` then points its modules at the compiled
ones (all or none), so the component, the glue and the contract run the compiled laws
without a change of import. Where the compiled modules cannot load (another Python,
another platform), the Python modules beside them run.

The results are bit-identical: mypyc turns each float operation of the Python into the
same IEEE double operation in C, calls the same libm for ``math``, and the C is compiled
with ``-ffp-contract=off`` so that no multiply and add are fused (which would round
once instead of twice). ``tests/test_compiled.py`` runs both and compares.

A compiled copy is built once per digest into the user cache
(:func:`cache_dir`) and shared by every FMU built from
the same laws (all four components, FMI 2.0 and 3.0, components built with the kit).
Without mypyc, a C compiler or Python's headers, or with ``WELDCOSIM_PURE_LAWS=1``, the
FMUs carry the Python laws only; ``weldcosim doctor`` says which.
"""
from __future__ import annotations

import hashlib
import importlib
import importlib.metadata
import importlib.util
import logging
import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path
from types import ModuleType
from typing import Any, Mapping

try:
    import fcntl
except ImportError:          # Windows: no lock, a parallel compile only costs time
    fcntl = None  # type: ignore[assignment]

from .paths import user_cache_dir
from .safeio import output_dir, refuse_symlink, write_text

__all__ = ["PURE_ENV", "CACHE_ENV", "cache_dir", "carried_by", "loaded", "PURE_MODULES", "unavailable", "tag", "package_name", "compiled_laws", "alias_code", "laws", "taken_in"]

logger = logging.getLogger(__name__)

PURE_ENV = "WELDCOSIM_PURE_LAWS"
"""Set to 1 to build FMUs with the Python laws only."""

CACHE_ENV = "WELDCOSIM_LAWS_CACHE"
"""Where the compiled copies go (default: ``laws/`` in :func:`weldcosim.paths.user_cache_dir`)."""

PURE_MODULES = ("__init__", "placement")
"""Laws modules left as Python: the package file, and the placement planner (it runs while a scenario
loads, never inside an FMU, and is 40 s of a 67 s compile)."""

# the C does each IEEE operation the Python does: no fused multiply-add (aarch64's gcc fuses by default)
_CFLAGS = "-ffp-contract=off"
# a compile of the 15 modules takes about 30 s of CPU (2-core Xeon VM); more means something hangs
_TIMEOUT_S = 900
# mypyc stops on any message, notes included: one for annotated locals in unannotated functions
_MYPY_FLAGS = ["--disable-error-code=annotation-unchecked"]
_failed: dict[str, str] = {}       # digest -> why, for this process: a failed compile is not retried
_told: set[str] = set()


def unavailable() -> str | None:
    """Why the laws cannot be compiled here, or None where they can.

    Returns
    -------
    str or None
    """
    if os.environ.get(PURE_ENV, "") not in ("", "0"):
        return f"{PURE_ENV} is set"
    if importlib.util.find_spec("mypyc") is None:
        return "mypyc (part of mypy) is not installed"
    cc = (sysconfig.get_config_var("CC") or "cc").split()[0]
    if shutil.which(cc) is None:
        return f"no C compiler ({cc!r} not found)"
    include = sysconfig.get_paths().get("include", "")
    if not (Path(include) / "Python.h").is_file():
        return f"Python's headers are missing ({include}/Python.h)"
    return None


def cache_dir() -> Path:
    """Where the compiled copies of the laws are kept (not created).

    Returns
    -------
    Path
        ``$WELDCOSIM_LAWS_CACHE``, else ``laws/`` in the user cache.
    """
    env = os.environ.get(CACHE_ENV)
    return Path(env).expanduser() if env else user_cache_dir() / "laws"


def _abi() -> str:
    return f"mypy {importlib.metadata.version('mypy')} {sysconfig.get_config_var('EXT_SUFFIX')}"


def tag(laws_dir: str | Path) -> str:
    """What an FMU's laws are built as here: ``"pure"`` or the compiler and ABI (part of an FMU's hash).

    Parameters
    ----------
    laws_dir : str or Path
        The laws package.

    Returns
    -------
    str
    """
    return "pure" if unavailable() or package_name(laws_dir) in _failed else _abi()


def package_name(laws_dir: str | Path) -> str:
    """The compiled package's name: ``wcs_laws_<digest>`` of the laws' sources, compiler and ABI.

    Parameters
    ----------
    laws_dir : str or Path
        The laws package.

    Returns
    -------
    str
    """
    h = hashlib.sha256(f"{_abi()}|{_CFLAGS}|{sys.version}".encode() + Path(__file__).read_bytes())
    for path in sorted(Path(laws_dir).glob("*.py")):
        h.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    return f"wcs_laws_{h.hexdigest()[:12]}"


def _compile(laws_dir: Path, name: str, cache: Path) -> Path:
    stage = output_dir(cache / f".{name}.{os.getpid()}", "compiled laws staging directory")
    try:
        shutil.copytree(laws_dir, stage / name, ignore=shutil.ignore_patterns("__pycache__", "*.so", "*.pyd"))
        modules = [f"{name}/{p.name}" for p in sorted((stage / name).glob("*.py")) if p.stem not in PURE_MODULES]
        setup = ("import sys\nfrom setuptools import setup\nfrom mypyc.build import mypycify\n"
                 f"setup(name={name!r}, ext_modules=mypycify({_MYPY_FLAGS + modules!r}, opt_level='3', debug_level='0', "
                 f"group_name={name!r}), script_args=['build_ext', '--inplace'])\n")
        env = dict(os.environ, CFLAGS=f"{os.environ.get('CFLAGS', '')} {_CFLAGS}".strip())
        done = subprocess.run([sys.executable, "-c", setup], cwd=stage, env=env, capture_output=True,
                              text=True, timeout=_TIMEOUT_S)
        if done.returncode != 0:
            raise RuntimeError(f"mypyc exited with {done.returncode}: "
                               f"{(done.stdout + done.stderr).strip()[-2000:] or 'no output'}")
        ext = sysconfig.get_config_var("EXT_SUFFIX")
        missing = [m for m in modules if not (stage / m).with_suffix(ext).is_file()]
        if missing or not (stage / f"{name}__mypyc{ext}").is_file():
            raise RuntimeError(f"mypyc built no extension for {missing or [name + '__mypyc']}")
        dest = cache / name
        dest.mkdir()
        # the package and its group library, nothing of the build's intermediate files
        os.replace(stage / name, dest / name)
        os.replace(stage / f"{name}__mypyc{ext}", dest / f"{name}__mypyc{ext}")
        for junk in (dest / name).glob("*.c"):
            junk.unlink()
        write_text(dest / "BUILT", f"{_abi()}\n")       # written last: a complete copy
        return dest
    finally:
        shutil.rmtree(stage, ignore_errors=True)


def _cached(laws_dir: Path, name: str) -> list[Path]:
    """The compiled copy ``name`` in the cache, compiled there first where it is not."""
    try:
        cache = output_dir(cache_dir(), "compiled laws cache")
        dest = refuse_symlink(cache / name)
        # one compile at a time per cache (parallel builds, pytest-xdist workers): the others wait for it
        fd = os.open(refuse_symlink(cache / f"{name}.lock"), os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, 0o644)
    except (OSError, ValueError) as err:      # ValueError: output_dir's refusal (a ScenarioError)
        raise RuntimeError(f"the cache {cache_dir()} cannot be used: {err} (${CACHE_ENV} moves it)") from err
    try:
        if fcntl is not None:
            fcntl.flock(fd, fcntl.LOCK_EX)
        if not (dest / "BUILT").is_file():
            # what a killed compile left: a half-written copy, its staging directory (none runs: the lock)
            for stale in (dest, *cache.glob(f".{name}.*")):
                shutil.rmtree(stale, ignore_errors=True)
            logger.info("compiling the laws with mypyc into %s (once per version of the laws)", dest)
            try:
                _compile(laws_dir, name, cache)
            except (OSError, RuntimeError, subprocess.SubprocessError) as err:
                raise RuntimeError(f"the compile failed: {err}") from err
    finally:
        os.close(fd)
    return [dest / name, dest / f"{name}__mypyc{sysconfig.get_config_var('EXT_SUFFIX')}"]


def compiled_laws(laws_dir: str | Path) -> list[Path]:
    """The files an FMU carries for the compiled laws (compiling them once per digest), or none.

    Parameters
    ----------
    laws_dir : str or Path
        The laws package.

    Returns
    -------
    list of Path
        The package ``wcs_laws_<digest>/`` and its group library ``wcs_laws_<digest>__mypyc<ext>``
        for pythonfmu's ``project_files``; an empty list where the laws cannot be compiled (the
        reason is logged once).
    """
    why = unavailable()
    name = package_name(laws_dir) if why is None else ""
    if why is None:
        why = _failed.get(name)
    if why is None:
        try:
            return _cached(Path(laws_dir), name)
        except (OSError, RuntimeError, subprocess.SubprocessError) as err:
            _failed[name] = why = str(err)
    if why not in _told:        # once per reason and process, not once per FMU
        _told.add(why)
        # asked for (the environment variable): information; otherwise the user may want to know
        logger.log(logging.INFO if why.startswith(PURE_ENV) else logging.WARNING,
                   "the FMUs carry the laws as Python only (%s): the same results, a slower step", why)
    return []


def alias_code(name: str, laws_dir: str | Path) -> str:
    """Code appended to an FMU's ``laws/__init__.py``: its modules become the compiled ones, all or none.

    Parameters
    ----------
    name : str
        The compiled package (:func:`package_name`).
    laws_dir : str or Path
        The laws package (which modules there are).

    Returns
    -------
    str
    """
    modules = tuple(p.stem for p in sorted(Path(laws_dir).glob("*.py")) if p.stem != "__init__")
    return (f"\n\n# added by weldcosim.compiled: the compiled copy of these modules, where this Python loads it\n"
            f"def _compiled():\n"
            f"    import importlib, sys\n"
            f"    try:    # all or none: two copies of a module would make two Seam classes\n"
            f"        found = {{m: importlib.import_module('{name}.' + m) for m in {modules!r}}}\n"
            f"    except ImportError:      # another Python or platform: the modules beside this file run\n"
            f"        return\n"
            f"    for m, module in found.items():\n"
            f"        sys.modules[__name__ + '.' + m] = module\n"
            f"        globals()[m] = module\n\n\n"
            f"_compiled()\n")


def carried_by(fmu: str | Path) -> str | None:
    """The compiled package an FMU carries, or None (its laws are Python only).

    Parameters
    ----------
    fmu : str or Path
        An FMU archive.

    Returns
    -------
    str or None
    """
    with zipfile.ZipFile(fmu) as z:
        for member in z.namelist():
            head, _, rest = member.partition("/")
            if head == "resources" and rest.startswith("wcs_laws_") and "__mypyc" in rest:
                return rest.split("__mypyc")[0]
    return None


def loaded(name: str) -> bool:
    """Whether compiled package ``name``'s modules run in this interpreter (imported, as C extensions).

    Parameters
    ----------
    name : str
        A compiled package (:func:`carried_by`).

    Returns
    -------
    bool
    """
    ext = sysconfig.get_config_var("EXT_SUFFIX")
    found = [m for k, m in list(sys.modules.items())
             if k.startswith(name + ".") and k.rpartition(".")[2] not in PURE_MODULES]
    return bool(found) and all(str(getattr(m, "__file__", "")).endswith(ext) for m in found)


def laws(mode: str | None = None) -> ModuleType | None:
    """This package's laws compiled (:mod:`weldcosim.laws`'s modules, compiled once per digest), or None.

    The package ``wcs_laws_<digest>`` is imported from the cache (no change to ``sys.path``); its
    modules are imported as they are used (``importlib.import_module(name + ".tracking")``). An
    in-process FMU built from the same laws then shares it. None where the laws cannot be compiled
    here or the copy does not load: the caller uses the Python laws (the same results).

    Parameters
    ----------
    mode : str, optional
        The platform mode the caller runs: None too where the compiled copy's ``MODES`` lacks it (a
        row added to the Python table at run time; the copy is built from the files).

    Returns
    -------
    module or None
    """
    laws_dir = Path(__file__).resolve().parent / "laws"
    files = compiled_laws(laws_dir)
    if not files:
        return None
    package, group = files
    name = package.name
    if name not in sys.modules and not _imported(package, group):
        return None
    if mode is not None and mode not in importlib.import_module(f"{name}.platform_modes").MODES:
        return None
    return sys.modules[name]


def _imported(package: Path, group: Path) -> bool:
    """Import the compiled copy (its group library, then its package) into ``sys.modules``; False where it
    does not load (warned)."""
    name = package.name
    try:
        for mod, path, where in ((group.name.split(".")[0], group, None),
                                 (name, package / "__init__.py", [str(package)])):
            if mod in sys.modules:
                continue
            spec = importlib.util.spec_from_file_location(mod, path, submodule_search_locations=where)
            if spec is None or spec.loader is None:
                raise ImportError(f"no loader for {path}")
            module = importlib.util.module_from_spec(spec)
            sys.modules[mod] = module
            try:
                spec.loader.exec_module(module)
            except BaseException:
                del sys.modules[mod]
                raise
    except ImportError as err:
        logger.warning("the compiled laws in %s do not load here (%s): the Python laws run", package, err)
        return False
    return True


def taken_in(package: ModuleType, seam_json: str, derived: Mapping[str, Any] | None) -> tuple[Any, Any]:
    """A seam and what a platform controller's parameters derived, as the compiled copy's classes.

    A compiled law takes only its own copy's classes (a ``Seam`` of the Python laws is another class).

    Parameters
    ----------
    package : module
        The compiled copy (:func:`laws`).
    seam_json : str
        The seam's JSON description.
    derived : mapping or None
        What ``parameters.check_platform_controller`` derived with the Python laws: its plan (the planner's,
        cached) is taken in sample for sample.

    Returns
    -------
    (Seam, dict or None)
        Of the compiled copy.
    """
    seam = importlib.import_module(f"{package.__name__}.seam").Seam.from_json(seam_json)
    if derived is None:
        return seam, None
    taken = dict(derived)
    if taken.get("plan") is not None:
        taken["plan"] = taken["plan"].rebuilt(importlib.import_module(f"{package.__name__}.plan"), seam)
    return seam, taken
