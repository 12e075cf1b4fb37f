"""``weldcosim scenarios`` and ``weldcosim docs``: what is shipped, reachable from an installed package.

``weldcosim scenarios`` lists the shipped scenarios (name, seam, platform mode, one line of
description); any command that takes a scenario takes these names too
(:func:`weldcosim.scenario.shipped_or_path`). ``weldcosim docs [NAME]`` lists the documents
the messages cite (``docs/errors.md`` is ``weldcosim docs errors``) or prints one; they are
shipped inside the package (:data:`weldcosim.paths.DOCS_DIR`).
"""
from __future__ import annotations

import argparse
from pathlib import Path

from .. import paths

__all__ = ["doc_names", "scenario_rows", "cmd_scenarios", "cmd_docs", "add_scenarios_arguments", "add_docs_arguments"]


def doc_names() -> list[str]:
    """The shipped documents, by name (``errors`` for ``docs/errors.md``).

    Returns
    -------
    list of str
        Sorted.
    """
    return sorted(p.stem for p in Path(paths.DOCS_DIR).glob("*.md"))


def scenario_rows() -> list[tuple[str, str, str, str]]:
    """(name, seam, mode, description) of every shipped scenario.

    Returns
    -------
    list of tuple of str
        A scenario whose tables do not read says why in its description (its tables only: the
        pre-run checks, a plan and a prediction for some, are ``weldcosim validate``'s).
    """
    from ..scenario import ScenarioError, load, shipped_names     # fmpy, pandas: 0.5 s CPU, not for --help
    rows = []
    for name in shipped_names():
        try:
            s = load(name, pre_run=False)
        except ScenarioError as exc:
            rows.append((name, "?", "?", f"does not load: {exc}"))
            continue
        seam = f"{s.seam.length:.3f} m, " + ("measured points" if s.seam_fit else
                                              f"{len(s.seam.segments)} segment{'s' * (len(s.seam.segments) > 1)}")
        mode = str(s.parameters("platform_controller").get("mode", "-"))
        others = [f"{role}: {c.shipped}" for role, c in s.components.items() if c.shipped and c.shipped != role]
        if others:
            mode += f" ({', '.join(others)})"
        text = " ".join((s.description or "").split())
        first = text.split(". ")[0].rstrip(".")
        rows.append((name, seam, mode, first if len(first) <= 90 else first[:87] + "..."))
    return rows


def add_scenarios_arguments(s: argparse.ArgumentParser) -> None:
    """``weldcosim scenarios`` takes no arguments.

    Parameters
    ----------
    s : argparse.ArgumentParser
    """


def add_docs_arguments(d: argparse.ArgumentParser) -> None:
    """The options of ``weldcosim docs``.

    Parameters
    ----------
    d : argparse.ArgumentParser
    """
    d.add_argument("name", nargs="?", help="a document's name: " + ", ".join(doc_names()))


def cmd_scenarios(args: argparse.Namespace) -> int:
    """``weldcosim scenarios``: the shipped scenarios, one a line.

    Parameters
    ----------
    args : argparse.Namespace
        Not used.

    Returns
    -------
    int
        0.
    """
    rows = [("name", "seam", "mode", "description"), *scenario_rows()]
    widths = [max(len(r[i]) for r in rows) for i in range(3)]
    for r in rows:
        print("  ".join(c.ljust(w) for c, w in zip(r[:3], widths)) + "  " + r[3])
    example = rows[1][0] if len(rows) > 1 else "NAME"
    print(f"(files in {paths.SCENARIO_DIR}; give the name, e.g. weldcosim run {example})")
    return 0


def cmd_docs(args: argparse.Namespace) -> int:
    """``weldcosim docs [NAME]``: list the documents, or print one.

    Parameters
    ----------
    args : argparse.Namespace
        ``name``: a document's name (``errors``, ``scenarios.md`` or ``docs/errors.md`` too), or None.

    Returns
    -------
    int
        0.

    Raises
    ------
    ScenarioError
        For a name that is no shipped document, listing them.
    """
    from ..scenario import ScenarioError     # fmpy, pandas: 0.5 s CPU, not for --help
    names = doc_names()
    if args.name is None:
        for n in names:
            p = Path(paths.DOCS_DIR) / f"{n}.md"
            title = next((ln.lstrip("# ").strip() for ln in p.read_text(encoding="utf-8").splitlines()
                          if ln.startswith("#")), "")
            print(f"{n:12s} {title}")
        print(f"(files in {paths.DOCS_DIR}; weldcosim docs NAME prints one)")
        return 0
    name = Path(args.name).name.removesuffix(".md")
    if name not in names:
        raise ScenarioError(f"docs {args.name!r}: no such document; expected one of {', '.join(names)}")
    print((Path(paths.DOCS_DIR) / f"{name}.md").read_text(encoding="utf-8"), end="")
    return 0
