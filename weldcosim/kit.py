"""The replacement kit's commands: ``new-component`` (a template) and ``build-component``.

``weldcosim new-component ROLE DIR`` writes, into a folder of your own, a
component module that is a copy of the role's built-in one (to edit), a
test that builds it and runs ``check-fmu`` on it, and a README with the
build, check and run lines.  ``weldcosim build-component FILE.py -o X.fmu``
builds any :class:`weldcosim.fmu.Component` subclass into an FMU whose
Python module is named after its content (:func:`weldcosim.build.build_component`).
How to write one: ``docs/replacing.md``.
"""
from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

from . import contract
from .paths import COMPONENTS_DIR

__all__ = ["new_component", "cmd_new_component", "cmd_build_component", "register"]

_TEST = '''"""Builds {module}.py into an FMU and checks it can play the role '{role}' (weldcosim check-fmu)."""
from pathlib import Path

from weldcosim.build import build_component
from weldcosim.checkfmu import check_fmu

HERE = Path(__file__).resolve().parent


def test_{module}_passes_check_fmu(tmp_path):
    fmu, _ = build_component(HERE / "{module}.py", tmp_path)
    report = check_fmu("{role}", fmu)
    assert report.ok, report.format()
'''

_README = '''# {cls}: a replacement for the role '{role}'

`{module}.py` is a copy of the built-in component (`components/{role}.py` of weldcosim): edit
`compute_outputs` (and `initialize`, `advance` for states). The laws it calls are in
`weldcosim/laws/`; copy one into this file to change it. Variables, units, dependencies and
FMU state come from the role's contract (`docs/interfaces.md`, `docs/replacing.md`).

```bash
weldcosim build-component {module}.py -o {cls}.fmu      # build (module name unique to the content)
weldcosim check-fmu {role} {cls}.fmu                     # contract, dependencies, state, closed loop
weldcosim run --fmu {role}={cls}.fmu                     # the paper's Case 1 with it
python -m pytest -q test_{module}.py
```
'''


def new_component(role: str, folder: str | Path, name: str | None = None) -> list[Path]:
    """Write a replacement template for ``role`` into ``folder``.

    Parameters
    ----------
    role : str
        A role of the contract.
    folder : str or Path
        Created if needed; files already there are not overwritten.
    name : str, optional
        The module's name (default: ``my_<role>``); the class is its CamelCase.

    Returns
    -------
    list of Path
        The files written.

    Raises
    ------
    ValueError
        For an unknown role, a name that is no Python identifier, or a file that exists.
    """
    if role not in contract.ROLES:
        raise ValueError(f"no role '{role}'; roles: {', '.join(contract.ROLES)}")
    module = name or f"my_{role}"
    if not module.isidentifier():
        raise ValueError(f"--name {module!r}: expected a Python identifier")
    cls = "".join(p.capitalize() for p in module.split("_"))
    folder = Path(folder)
    files = {folder / f"{module}.py": _template(role, cls),
             folder / f"test_{module}.py": _TEST.format(module=module, role=role),
             folder / "README.md": _README.format(module=module, role=role, cls=cls)}
    from .safeio import output_dir, refuse_symlink, write_new
    from .scenario import ScenarioError
    try:
        for path in files:
            refuse_symlink(path)         # a dangling link would be written through
        output_dir(folder, "new-component folder")
    except (OSError, ScenarioError) as exc:
        raise ValueError(str(exc)) from None
    existing = [str(p) for p in files if p.exists()]
    if existing:
        raise ValueError(f"not overwriting {', '.join(existing)}")
    for path, text in files.items():
        try:
            write_new(path, text)
        except OSError as exc:
            raise ValueError(f"{path}: cannot write ({exc})") from None
    return list(files)


def _template(role, cls):
    source = (COMPONENTS_DIR / f"{role}.py").read_text()
    builtin = contract.ROLES[role].model_name
    source = re.sub(rf"\bclass {builtin}\(", f"class {cls}(", source, count=1)
    head = (f'"""{cls}: a replacement for the role \'{role}\', from the built-in {builtin} (edit it).\n\n'
            f"Build: weldcosim build-component {{this file}} -o {cls}.fmu; check: weldcosim check-fmu {role} "
            f"{cls}.fmu.\nThe role's variables, units and dependencies come from the contract: do not declare "
            f"them.\n")
    return re.sub(r'^"""', head.replace("\\", "\\\\") + "\nThe built-in's docstring: ", source, count=1)


def cmd_new_component(args: argparse.Namespace) -> int:
    """``weldcosim new-component ROLE DIR``.

    Parameters
    ----------
    args : argparse.Namespace
        ``role``, ``dir``, ``name``.

    Returns
    -------
    int
        0 written, 2 refused.
    """
    try:
        files = new_component(args.role, args.dir, args.name)
    except ValueError as exc:
        print(f"error: new-component: {exc}", file=sys.stderr)
        return 2
    for f in files:
        print(f"wrote {f}")
    return 0


def cmd_build_component(args: argparse.Namespace) -> int:
    """``weldcosim build-component FILE.py [-o X.fmu]``.

    Parameters
    ----------
    args : argparse.Namespace
        ``file``, ``out``, ``force``, ``fmi``.

    Returns
    -------
    int
        0 built (or up to date), 2 the module cannot be built.
    """
    from .build import BuildError, build_component
    try:
        path, built = build_component(args.file, args.out, force=args.force, fmi=args.fmi)
    except BuildError as exc:
        print(f"error: build-component: {exc}", file=sys.stderr)
        return 2
    print(f"{'built     ' if built else 'up to date'} {path}")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``new-component`` and ``build-component`` to the command line.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The subcommands of :func:`weldcosim.cli.parser`.
    """
    n = sub.add_parser("new-component", help="write a template for a replacement FMU",
                       description="Write a replacement component (a copy of the role's built-in one), a test "
                                   "and a README with the build, check and run lines (docs/replacing.md).")
    n.add_argument("role", choices=list(contract.ROLES), help="the role it plays")
    n.add_argument("dir", help="folder to write into (created; existing files are not overwritten)")
    n.add_argument("--name", help="module name (default: my_<role>); the class is its CamelCase")
    n.set_defaults(func=cmd_new_component)
    b = sub.add_parser("build-component", help="build a component module of your own into an FMU",
                       description="Build a weldcosim.fmu.Component subclass into an FMU whose Python module "
                                   "is named after its content (two versions never collide in one process).")
    b.add_argument("file", help="the component module (.py)")
    b.add_argument("-o", "--out", metavar="X.fmu", help="the FMU file, or a folder for <ClassName>.fmu "
                                                        "(default: beside the module)")
    b.add_argument("--force", action="store_true", help="rebuild even if up to date")
    b.add_argument("--fmi", type=int, choices=[2, 3], default=2, help="FMI version (default 2; 3: an FMI 3.0 "
                   "co-simulation FMU, by default fmi3/<ClassName>.fmu beside the module)")
    b.set_defaults(func=cmd_build_component)
