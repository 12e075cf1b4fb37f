"""Where weldcosim finds its files and puts its FMUs (the one place that knows).

The repository keeps ``components/`` (the FMU sources) and ``scenarios/``
(the shipped scenario files, measured seams in ``scenarios/seams/``) at its
top level.  ``pyproject.toml`` maps them into the package as
``weldcosim.components`` and ``weldcosim.scenarios``, so a wheel or
``pip install .`` carries them inside ``site-packages/weldcosim/``.

Files:

- ``COMPONENTS_DIR``, ``SCENARIO_DIR``: when the running ``weldcosim``
  package was imported from a source checkout (its directory sits beside the
  checkout's ``pyproject.toml``, ``components/`` and ``scenarios/``: an
  editable install, or running from the repository with the checkout on
  ``sys.path``), the checkout's own directories — whatever else is installed
  in the environment; otherwise the installed packages
  ``weldcosim.components`` / ``weldcosim.scenarios``, found with
  :mod:`importlib.resources`.
- ``DEFAULT_SCENARIO``: ``SCENARIO_DIR / "paper_case1.toml"``.
- ``DOCS_DIR``: the checkout's ``docs/``; installed, ``weldcosim/manual/`` (the same ``*.md``
  files, shipped as package data; ``weldcosim docs NAME`` prints one).

FMUs (:func:`default_fmu_dir`, where ``weldcosim run``, ``validate`` and
``build`` build and look up the four FMUs unless ``--fmu-dir`` / ``--out``
says otherwise), the first that applies:

1. ``$WELDCOSIM_FMU_DIR``, if set and not empty;
2. the checkout's ``fmus/``, when running from a source checkout whose
   ``fmus/`` is (or can be created) writable;
3. a per-user cache: ``$XDG_CACHE_HOME/weldcosim/fmus-<version>``, else
   ``~/.cache/weldcosim/fmus-<version>`` (on Windows
   ``%LOCALAPPDATA%\\weldcosim\\fmus-<version>``), so an installed package
   never writes into ``site-packages``.

Stale FMUs are rebuilt whichever directory it is: their module name carries a
hash of their sources (:mod:`weldcosim.build`).
"""
from __future__ import annotations

import importlib.resources
import os
from pathlib import Path

import platformdirs

from . import __version__

__all__ = ["PACKAGE_DIR", "FMU_DIR_ENV", "CHECKOUT", "COMPONENTS_DIR", "SCENARIO_DIR", "DEFAULT_SCENARIO",
           "DOCS_DIR", "CHECKPOINT_FILE", "user_cache_dir", "default_fmu_dir"]

PACKAGE_DIR = Path(__file__).resolve().parent
"""The directory of the running ``weldcosim`` package."""
FMU_DIR_ENV = "WELDCOSIM_FMU_DIR"
"""The environment variable that overrides :func:`default_fmu_dir`."""


def _source_checkout() -> Path | None:
    """The source tree this package was imported from, or None (an installed copy)."""
    root = PACKAGE_DIR.parent
    try:
        project = (root / "pyproject.toml").read_text(encoding="utf-8")
    except OSError:
        return None
    if ('name = "weldcosim"' not in project or not (root / "components" / "__init__.py").is_file()
            or not (root / "scenarios").is_dir()):
        return None
    return root


CHECKOUT = _source_checkout()    # None when installed from a wheel / `pip install .`


def _shipped(package, subdir):
    if CHECKOUT is not None:
        return CHECKOUT / subdir
    # wheels install unpacked, so the package is a real directory
    return Path(str(importlib.resources.files(package)))


COMPONENTS_DIR = _shipped("weldcosim.components", "components")
SCENARIO_DIR = _shipped("weldcosim.scenarios", "scenarios")
DEFAULT_SCENARIO = SCENARIO_DIR / "paper_case1.toml"
CHECKPOINT_FILE = "checkpoint.wcp"
"""The checkpoint's name in a run's output directory (:mod:`weldcosim.checkpoint`)."""
# docs/*.md are shipped inside the package as weldcosim/manual/ (pyproject.toml): the messages cite them
DOCS_DIR = CHECKOUT / "docs" if CHECKOUT is not None else PACKAGE_DIR / "manual"


def user_cache_dir() -> Path:
    """The per-user cache directory of weldcosim (not created), as platformdirs finds it.

    Returns
    -------
    Path
        ``$XDG_CACHE_HOME/weldcosim`` (else ``~/.cache/weldcosim``; a relative
        ``$XDG_CACHE_HOME`` is ignored, as the XDG spec says); ``%LOCALAPPDATA%\\weldcosim``
        on Windows, ``~/Library/Caches/weldcosim`` on macOS.
    """
    base = Path(platformdirs.user_cache_dir("weldcosim", appauthor=False, opinion=False))
    if not base.is_absolute():       # platformdirs before 4.15 takes a relative $XDG_CACHE_HOME as it is
        base = Path.home() / ".cache" / "weldcosim"
    return base


def _writable(path):
    while not path.exists():                 # can it be created?
        path = path.parent
    return path.is_dir() and os.access(path, os.W_OK | os.X_OK)


def default_fmu_dir() -> Path:
    """Where the FMUs are built and looked up by default (the rule: this module's docstring).

    Returns
    -------
    Path
        Not necessarily existing yet.
    """
    env = os.environ.get(FMU_DIR_ENV)
    if env:
        return Path(env).expanduser()
    if CHECKOUT is not None and _writable(CHECKOUT / "fmus"):
        return CHECKOUT / "fmus"
    return user_cache_dir() / f"fmus-{__version__}"
