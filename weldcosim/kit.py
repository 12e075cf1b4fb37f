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

import re
from pathlib import Path

from . import contract
from .paths import COMPONENTS_DIR
from .safeio import output_dir, refuse_symlink, write_new

__all__ = ["new_component"]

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
    from .scenario import ScenarioError  # 0.7 s CPU (benchmarks/bench_imports.py), not for --help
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
