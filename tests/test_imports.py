"""Imports sit at the top of a module; one inside a function says what deferring it saves.

The rule (README, *Layout*): a function-level import is either an optional dependency
(inside a ``try`` that handles its absence, or a comment saying it is optional: an extra)
or carries a comment, on its line or just above it, giving the start-up cost it defers,
measured by ``benchmarks/bench_imports.py`` (``0.6 s CPU``).  Imports that follow one such import directly, in the same block, share
its comment.  ``if TYPE_CHECKING:`` imports are type-only and left out.
"""
import ast
import re
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent.parent / "weldcosim"
COST = re.compile(r"#.*(\b\d+(\.\d+)?(-\d+(\.\d+)?)? ?s\b|\boptional\b)")   # "# pandas: 0.6 s CPU", "# optional (an extra)"
OPTIONAL = {"ImportError", "ModuleNotFoundError", "Exception"}


def _parents(tree):
    parents = {}
    for node in ast.walk(tree):
        for child in ast.iter_child_nodes(node):
            parents[child] = node
    return parents


def _optional(node, parents):
    """Inside a try that handles a missing module (or any error)."""
    a = parents.get(node)
    while a is not None and not isinstance(a, (ast.FunctionDef, ast.AsyncFunctionDef)):
        if isinstance(a, ast.Try) and any(
                h.type is None or any(isinstance(n, ast.Name) and n.id in OPTIONAL for n in ast.walk(h.type))
                for h in a.handlers):
            return True
        a = parents.get(a)
    return False


def _in_function(node, parents):
    a = parents.get(node)
    while a is not None:
        if isinstance(a, (ast.FunctionDef, ast.AsyncFunctionDef)):
            return True
        a = parents.get(a)
    return False


def _commented(node, lines):
    if COST.search(lines[node.lineno - 1]):
        return True
    i = node.lineno - 2
    while i >= 0 and lines[i].strip().startswith("#"):
        if COST.search(lines[i]):
            return True
        i -= 1
    return False


def unexplained(path: Path) -> list[str]:
    """The function-level imports of ``path`` that break the rule, as ``file:line: statement``."""
    src = path.read_text()
    lines, tree = src.splitlines(), ast.parse(src)
    parents = _parents(tree)
    ok: set[ast.AST] = set()
    bad = []
    for body_owner in ast.walk(tree):
        for field in ("body", "orelse", "finalbody", "handlers"):
            body = getattr(body_owner, field, None)
            if not isinstance(body, list):
                continue
            prev = None
            for stmt in body:
                if isinstance(stmt, (ast.Import, ast.ImportFrom)) and _in_function(stmt, parents):
                    if (_optional(stmt, parents) or _commented(stmt, lines)
                            or (prev is not None and prev in ok)):
                        ok.add(stmt)
                    else:
                        bad.append(f"{path.relative_to(PACKAGE.parent)}:{stmt.lineno}: {lines[stmt.lineno - 1].strip()}")
                prev = stmt
    return bad


def test_every_function_level_import_says_what_deferring_it_saves():
    bad = [b for p in sorted(PACKAGE.rglob("*.py")) for b in unexplained(p)]
    assert bad == [], "imports inside functions without a measured cost or an optional dependency:\n" + "\n".join(bad)


def test_the_rule_tells_a_deferred_import_from_an_unexplained_one(tmp_path):
    # the checker itself: it could fail
    f = PACKAGE / "_probe_imports.py"
    assert not f.exists()
    src = ("def a():\n    import os\n\n"
           "def b():\n    import json      # json: 0.01 s CPU\n    import csv\n    x = 1\n    import re\n\n"
           "def c():\n    try:\n        import lxml\n    except ImportError:\n        lxml = None\n\n"
           "def d():\n    # pandas: 0.5-0.7 s CPU, not for --help\n    import pandas\n")
    try:
        f.write_text(src)
        found = [b.split(": ", 1)[1] for b in unexplained(f)]
    finally:
        f.unlink()
    assert found == ["import os", "import re"]
