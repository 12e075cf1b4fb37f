"""The public API is typed and documented (fast, no FMUs).

Every module of the ``weldcosim`` package has ``__all__``; every function and
class it lists and defines (and every public method such a class defines
itself) has a numpydoc docstring whose ``Parameters`` section names every
argument (and a ``Returns`` section when it returns something other than
None), and annotations on every argument and on the return value.
"""
from __future__ import annotations

import dataclasses
import importlib
import inspect
import pkgutil
import re

import pytest

import weldcosim

# weldcosim.components / weldcosim.scenarios are package data (FMU sources, scenario files)
SKIP = ("weldcosim.__main__", "weldcosim.components", "weldcosim.scenarios")


def _skipped(name: str) -> bool:
    return any(name == s or name.startswith(s + ".") for s in SKIP)


def _module_names() -> list[str]:
    names = ["weldcosim"]
    for info in pkgutil.walk_packages(weldcosim.__path__, "weldcosim.", onerror=lambda name: None):
        if not _skipped(info.name):
            names.append(info.name)
    return sorted(names)


MODULES = [importlib.import_module(n) for n in _module_names()]

_HEADER_RULE = re.compile(r"^-{3,}$")


def numpydoc_sections(doc: str) -> dict[str, list[str]]:
    """Section title -> its lines, for a numpydoc docstring (``Title`` over a ``-----`` rule)."""
    lines = inspect.cleandoc(doc).splitlines()
    sections: dict[str, list[str]] = {}
    current: list[str] | None = None
    i = 0
    while i < len(lines):
        if i + 1 < len(lines) and lines[i].strip() and _HEADER_RULE.match(lines[i + 1].strip()):
            current = sections.setdefault(lines[i].strip(), [])
            i += 2
            continue
        if current is not None:
            current.append(lines[i])
        i += 1
    return sections


def documented_parameters(doc: str) -> set[str]:
    """The names the ``Parameters`` (and ``Other Parameters``) sections document.

    Entries are unindented lines ``name : type``, ``name1, name2 : type`` or ``name``.
    """
    sections = numpydoc_sections(doc)
    names: set[str] = set()
    for title in ("Parameters", "Other Parameters"):
        body = sections.get(title, [])
        indents = [len(ln) - len(ln.lstrip()) for ln in body if ln.strip()]
        base = min(indents, default=0)
        for ln in body:
            if not ln.strip() or len(ln) - len(ln.lstrip()) > base:
                continue
            head = ln.split(" : ", 1)[0] if " : " in ln else ln.rstrip(":")
            names.update(n.strip().lstrip("*") for n in head.split(",") if n.strip())
    return names


def _own_doc(obj: object) -> str | None:
    """The docstring ``obj`` defines itself (not a dataclass's generated signature)."""
    doc = obj.__dict__.get("__doc__") if inspect.isclass(obj) else getattr(obj, "__doc__", None)
    if inspect.isclass(obj) and dataclasses.is_dataclass(obj) and doc and doc.startswith(obj.__name__ + "("):
        return None           # dataclasses invent "Name(field: type, ...)" when there is none
    return doc if doc and doc.strip() else None


# a wrapper's method documented by the unit Protocol: "As :meth:`weldcosim.unit.Unit.push`: what is its own."
_CITES_UNIT = re.compile(r"As :(?:meth|attr):`weldcosim\.unit\.Unit\.(\w+)`")


def _protocol_member(name: str) -> object | None:
    """The function (or property getter) ``name`` of :class:`weldcosim.unit.Unit`, None if it has none."""
    from weldcosim.unit import Unit
    attr = Unit.__dict__.get(name)
    return attr.fget if isinstance(attr, property) else attr if inspect.isfunction(attr) else None


def _is_record(cls: type) -> bool:
    """A dataclass or NamedTuple: its fields are documented as Attributes or comments."""
    return dataclasses.is_dataclass(cls) or (issubclass(cls, tuple) and hasattr(cls, "_fields"))


def _check_callable(where: str, fn: object, doc: str | None, problems: list[str], is_init: bool = False,
                    require_parameters: bool = True, extra_doc: str | None = None) -> None:
    """Annotations of ``fn`` and the parameters ``doc`` names."""
    try:
        sig = inspect.signature(fn)
    except (TypeError, ValueError):
        return
    params = [p for p in sig.parameters.values() if p.name not in ("self", "cls")]
    unannotated = [p.name for p in params if p.annotation is inspect.Parameter.empty]
    if sig.return_annotation is inspect.Signature.empty and not is_init:
        unannotated.append("return")
    if unannotated:
        problems.append(f"{where}: not annotated: {', '.join(unannotated)}")
    if doc is None:
        return
    returns = sig.return_annotation
    if (not is_init and returns not in (inspect.Signature.empty, None, "None")
            and not {"Returns", "Yields"} & numpydoc_sections(doc).keys()):
        problems.append(f"{where}: returns {returns}, but the docstring has no Returns section")
    if not require_parameters:
        return
    named = [p.name for p in params if p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)]
    documented = documented_parameters(doc) | (documented_parameters(extra_doc) if extra_doc else set())
    missing = [n for n in named if n not in documented]
    if missing:
        problems.append(f"{where}: not in the docstring's Parameters section: {', '.join(missing)}")


def _check_class(where: str, cls: type, problems: list[str]) -> int:
    """Check class ``cls`` and its own public methods; returns how many objects were checked."""
    doc = _own_doc(cls)
    if doc is None:
        problems.append(f"{where}: no docstring")
    init = cls.__dict__.get("__init__")
    # (not the __init__ typing.Protocol puts into a protocol class)
    if init is not None and inspect.isfunction(init) and init.__module__ == cls.__module__:
        _check_callable(f"{where}.__init__", init, doc, problems, is_init=True,
                        require_parameters=not _is_record(cls), extra_doc=_own_doc(init))
    count = 1
    for name, attr in cls.__dict__.items():
        if name.startswith("_"):
            continue
        if isinstance(attr, (staticmethod, classmethod)):
            fn = attr.__func__
        elif isinstance(attr, property):
            fn = attr.fget
        elif inspect.isfunction(attr):
            fn = attr
        else:
            continue
        if fn is None or getattr(fn, "__module__", None) != cls.__module__:
            continue
        count += 1
        method = f"{where}.{name}"
        fdoc = _own_doc(fn)
        if fdoc is None:
            problems.append(f"{method}: no docstring")
        cited = _CITES_UNIT.match(fdoc) if fdoc else None
        if cited:              # the Protocol's docstring documents it: check the signature against that
            member = _protocol_member(cited.group(1))
            if cited.group(1) != name or member is None:
                problems.append(f"{method}: cites Unit.{cited.group(1)}, which is not its Protocol method")
                continue
            fdoc = _own_doc(member)
        _check_callable(method, fn, fdoc, problems)
    return count


def _check_module(module: object, problems: list[str]) -> int:
    mod = module.__name__
    names = getattr(module, "__all__", None)
    if names is None:
        problems.append(f"{mod}: no __all__")
        return 0
    if len(set(names)) != len(names):
        problems.append(f"{mod}: __all__ lists a name twice")
    is_package = hasattr(module, "__path__")
    for name in names:
        if not hasattr(module, name):
            if is_package:
                try:
                    importlib.import_module(f"{mod}.{name}")
                    continue
                except ImportError:
                    pass
            problems.append(f"{mod}: __all__ names {name!r}, which does not exist")
    # every public function and class the module defines is in __all__
    for name, obj in vars(module).items():
        if (not name.startswith("_") and (inspect.isfunction(obj) or inspect.isclass(obj))
                and obj.__module__ == mod and name not in names):
            problems.append(f"{mod}: public {name} is not in __all__")
    count = 0
    for name in names:
        obj = getattr(module, name, None)
        if not (inspect.isfunction(obj) or inspect.isclass(obj)) or obj.__module__ != mod:
            continue          # constants, and names re-exported from the module that defines them
        where = f"{mod}.{obj.__qualname__}"
        if inspect.isclass(obj):
            count += _check_class(where, obj, problems)
        else:
            count += 1
            doc = _own_doc(obj)
            if doc is None:
                problems.append(f"{where}: no docstring")
            _check_callable(where, obj, doc, problems)
    return count


def test_modules_found() -> None:
    names = {m.__name__ for m in MODULES}
    assert {"weldcosim.master", "weldcosim.fmu", "weldcosim.laws.arm", "weldcosim.scenario.loading"} <= names
    assert not any(_skipped(n) for n in names)


def test_public_api_is_typed_and_documented() -> None:
    problems: list[str] = []
    count = sum(_check_module(m, problems) for m in MODULES)
    assert count > 100, f"only {count} public functions, classes and methods found"
    assert not problems, f"{len(problems)} problem(s) in the public API:\n" + "\n".join(problems)


def test_unit_wrappers_cite_the_protocol_instead_of_repeating_it() -> None:
    from weldcosim.inprocess import InProcessFMU
    from weldcosim.running import RunningFMU
    problems = []
    for cls in (RunningFMU, InProcessFMU):
        for name, attr in cls.__dict__.items():
            fn = attr.fget if isinstance(attr, property) else attr
            member = _protocol_member(name)
            if name.startswith("_") or member is None or not inspect.isfunction(fn):
                continue
            doc = _own_doc(fn) or ""
            if not _CITES_UNIT.match(doc):
                problems.append(f"{cls.__name__}.{name}: does not cite Unit.{name}: {doc[:60]!r}")
            if "Parameters\n" in doc or "Returns\n" in doc:
                problems.append(f"{cls.__name__}.{name}: repeats the Protocol's sections")
            if list(inspect.signature(fn).parameters) != list(inspect.signature(member).parameters):
                problems.append(f"{cls.__name__}.{name}: its parameters are not the Protocol's")
    assert not problems, "\n".join(problems)


@pytest.mark.parametrize("doc, expected", [
    ("""Summary.

    Parameters
    ----------
    a : float
        Length [m].
    b, c : int
    d
        Untyped.
    *args : object

    Returns
    -------
    x : float
    """, {"a", "b", "c", "d", "args"}),
    ("Summary only.", set()),
])
def test_documented_parameters(doc: str, expected: set[str]) -> None:
    assert documented_parameters(doc) == expected


def test_checker_reports_what_is_missing() -> None:
    import types
    mod = types.ModuleType("fake")
    exec('''
__all__ = ["good", "bad", "Thing", "missing_name"]

def good(x: float) -> float:
    """Double.

    Parameters
    ----------
    x : float
        Length [m].

    Returns
    -------
    float
    """
    return 2 * x

def bad(x, y: int):
    """No sections."""

class Thing:
    """A thing."""

    def __init__(self, a: int) -> None:
        pass

    def method(self) -> int:
        return 1

def helper() -> None:
    """Public, but not in __all__."""
''', mod.__dict__)
    for obj in (mod.good, mod.bad, mod.Thing, mod.helper):
        obj.__module__ = "fake"
    problems: list[str] = []
    assert _check_module(mod, problems) == 4
    assert set(problems) == {
        "fake: __all__ names 'missing_name', which does not exist",
        "fake: public helper is not in __all__",
        "fake.bad: not annotated: x, return",
        "fake.bad: not in the docstring's Parameters section: x, y",
        "fake.Thing.__init__: not in the docstring's Parameters section: a",
        "fake.Thing.method: no docstring",
    }
