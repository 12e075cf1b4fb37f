"""The documentation stands alone: no dangling references.

Scans the README, docs, code, scenarios, tests and benchmarks for
* Markdown links whose relative target does not exist;
* repository paths (such as ``weldcosim/laws/arm.py`` or
  ``tests/test_arm.py::test_wrist_is_torch_minus_link_3_along_psi``) that do not exist,
  or whose ``::name`` is not defined in that file;
* citations ``docs/model.md §n`` (and bare ``§n`` inside docs/model.md) without a
  heading ``## n.`` / ``### n.m`` in docs/model.md;
* mentions of documents that do not ship with the project (the corrections file and the
  reference folder that were kept outside the repository);
* absolute filesystem paths.

Fast and self-contained: no FMUs needed.
"""
from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
MODEL = ROOT / "docs" / "model.md"

TOP_DIRS = ("weldcosim", "components", "docs", "scenarios", "tests", "benchmarks")
ALIASES = {"laws/": "weldcosim/laws/"}          # docs/model.md: "`laws/` means `weldcosim/laws/`"


def scanned_files():
    patterns = ["README.md", "docs/*.md", "weldcosim/**/*.py", "components/*.py", "scenarios/*.toml",
                "tests/*.py", "benchmarks/*.py", "*.py", "*.toml", ".ci/*"]
    files = set()
    for pattern in patterns:
        files.update(p for p in ROOT.glob(pattern) if p.is_file() and "__pycache__" not in p.parts)
    return sorted(files)


def model_sections(text):
    """Section numbers that docs/model.md defines: '## 3.' gives '3', '### 3.1' gives '3.1'."""
    found = set(re.findall(r"^## (\d+)\.", text, re.M))
    found |= set(re.findall(r"^### (\d+\.\d+)\b", text, re.M))
    return found


# Built from pieces, so that this file does not match its own patterns.
_GONE_DOCS = re.compile("|".join(["ERR" + "ATA", "shared" + "/reference", r"\bE" + "§" + r"\d"]), re.I)
_ABSOLUTE = re.compile(r"(?<![\w.~-])/(?:wo" + r"rk|ho" + r"me|tm" + r"p|ro" + r"ot|Us" + r"ers)/"
                       + r"|\b[A-Z]:" + r"\\{1,2}[\w.]")
_URL = re.compile(r"\b(?:https?|ftp|file)://\S+")
_MD_LINK = re.compile(r"!?\[[^\]\n]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")
_CODE_SPAN = re.compile(r"`+([^`\n]+?)`+")
_PLAIN_PATH = re.compile(r"(?<![\w/.-])((?:%s)/[\w./-]*\.[A-Za-z]\w*(?:::[\w.]+)?)" % "|".join(TOP_DIRS))
_MODEL_CITE = re.compile(r"model\.md((?:\s*(?:,|and|/|–)?\s*§\d+(?:\.\d+)?)+)")
_SECTION = re.compile(r"§(\d+(?:\.\d+)?)")
_TEST_SHORT = re.compile(r"(?<![\w/.])(test_\w+)::(\w+)")     # the short form in docs/model.md §9


def _resolve(ref):
    """A repository path named in a reference, or None if it is not one."""
    ref = ref.strip().rstrip(".,;:)")
    ref = re.sub(r"\s*§.*$", "", ref)
    if any(c in ref for c in "*<>{}$~ ") or "..." in ref:
        return None
    path, _, name = ref.partition("::")
    for short, full in ALIASES.items():
        if path.startswith(short):
            path = full + path[len(short):]
    if path.split("/", 1)[0] not in TOP_DIRS or "/" not in path:
        return None
    if not re.search(r"\.[A-Za-z]\w*$", path):
        return None                                   # a directory or a module name, not a file
    return path, name


def _defines(path, name):
    text = path.read_text(encoding="utf-8")
    last = name.split(".")[-1]
    return re.search(r"^\s*(?:async\s+)?(?:def|class)\s+%s\b|^%s\s*=" % (re.escape(last), re.escape(last)),
                     text, re.M) is not None


def problems(rel, text, sections, root=ROOT):
    """Every dangling reference in ``text`` (the content of the file ``rel``), as
    'file:line: what: reference'."""
    out = []
    is_md = rel.endswith(".md")
    in_model = rel == "docs/model.md"
    base = (root / rel).parent
    for n, line in enumerate(text.splitlines(), 1):
        where = f"{rel}:{n}"
        bare = _URL.sub("", line)
        m = _GONE_DOCS.search(line)
        if m:
            out.append(f"{where}: reference to a document that is not in the repository: {m.group(0)!r}")
        m = _ABSOLUTE.search(bare)
        if m:
            out.append(f"{where}: absolute path: {bare[m.start():].split()[0]!r}")
        # (a) Markdown links
        for target in _MD_LINK.findall(line):
            if re.match(r"^(?:[a-z]+:|#)", target):
                continue
            if not is_md and not re.match(r"^[\w./-]+\.(?:md|png|svg|jpg|toml|py|csv|json|txt)(?:#\S*)?$", target):
                continue                                  # code such as handlers[k](x)
            file_part = target.split("#", 1)[0]
            if file_part and not (base / file_part).exists() and not (root / file_part).exists():
                out.append(f"{where}: Markdown link to a missing file: {target!r}")
        # (b) repository paths, in code spans and in plain text
        refs = set(_CODE_SPAN.findall(line)) | set(_PLAIN_PATH.findall(bare))
        for ref in refs:
            resolved = _resolve(ref)
            if resolved is None:
                continue
            path, name = resolved
            if not (root / path).is_file():
                out.append(f"{where}: no such file in the repository: {ref!r}")
            elif name and path.endswith(".py") and not _defines(root / path, name):
                out.append(f"{where}: {path} does not define {name!r}: {ref!r}")
        for module, name in _TEST_SHORT.findall(line):
            path = root / "tests" / f"{module}.py"
            if not path.is_file():
                out.append(f"{where}: no such test file: tests/{module}.py ({module}::{name})")
            elif not _defines(path, name):
                out.append(f"{where}: tests/{module}.py does not define {name!r}")
        # (c) sections of docs/model.md
        cited = [s for group in _MODEL_CITE.findall(line) for s in _SECTION.findall(group)]
        if in_model:
            cited += _SECTION.findall(line)
        for s in cited:
            if s not in sections:
                out.append(f"{where}: docs/model.md has no section {s} (no heading "
                           f"'{'## ' + s + '.' if '.' not in s else '### ' + s}'): §{s}")
    return out


def test_model_md_has_its_numbered_sections():
    sections = model_sections(MODEL.read_text(encoding="utf-8"))
    assert {str(n) for n in range(1, 10)} <= sections, sorted(sections)


def test_no_dangling_references():
    sections = model_sections(MODEL.read_text(encoding="utf-8"))
    found = []
    for path in scanned_files():
        rel = path.relative_to(ROOT).as_posix()
        found += problems(rel, path.read_text(encoding="utf-8"), sections)
    assert not found, "dangling references:\n" + "\n".join(found)


def test_the_checker_catches_each_kind(tmp_path):
    """The patterns above find what they are meant to find.  The samples carry a '~'
    that is removed before checking, so that this file itself stays clean."""
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs" / "model.md").write_text("## 1. One\n### 1.1 Sub\n")
    (tmp_path / "tests").mkdir()
    (tmp_path / "tests" / "test_a.py").write_text("def test_there():\n    pass\n")
    sections = model_sections((tmp_path / "docs" / "model.md").read_text())
    assert sections == {"1", "1.1"}

    def check(rel, text):
        return problems(rel, text.replace("~", ""), sections, root=tmp_path)

    bad = {
        "link": "see [the figure](img/miss~ing.png)",
        "path": "as in `weldcosim/laws/no~thing.py`",
        "plain path": "see tests/test_b~.py for more",
        "name": "checked by `tests/test_~a.py::test_gone`",
        "short form": "| test_a~::test_gone |",
        "missing test file": "| test_b~::test_there |",
        "section": "derived in docs/model.md §2 and §1.1",
        "subsection": "(model.md §1.1, §1.2)",
        "bare section in model.md": None,
        "gone document": "(ERR~ATA section 3)",
        "shared folder": "`shared~/reference/paper.txt`",
        "absolute path": "cd /wo~rk/main && make",
        "home": "in /ho~me/someone/x",
        "windows path": "C:~\\Users\\x",
    }
    for kind, text in bad.items():
        if text is None:
            got = problems("docs/model.md", "## 1. One\nsee §3\n", sections, root=tmp_path)
        else:
            got = check("page.md", "line one\n" + text + "\n")
            assert all(g.startswith("page.md:2: ") for g in got), got
        assert got, kind
    fine = ("[a site](https://example.org/x) [an anchor](#top) `tests/test_~a.py::test_there` "
            "test_a~::test_there docs/model.md §1 and §1.1 `runs/paper_case1/` `scenarios/*.toml` "
            "https://example.org/ho~me/x `fmus/` [here](docs/mo~del.md#one)")
    assert check("page.md", fine) == []
    assert check("x.py", "f = table[i](row.value)  # tests/test_~a.py::test_there\n") == []
