"""Every module path and file that the docs and docstrings name exists.

Read from the text of README.md, docs/*.md and every Python file of the package, the tests
and the benchmarks: a path below one of the project's folders (``quartercar_mj/loop.py``,
``docs/rig.md``, ``tests/exact_reference.py``) must be a file or folder of the checkout, and
a dotted name ``quartercar_mj.a.b`` must be a module, or a module and a name it defines at
its top level (``quartercar_mj.controllers.base.LinearLaw``). Patterns (``scene_*.xml``)
and paths of output folders (``logs/...``) are not checked.
"""

from __future__ import annotations

import ast
import functools
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SOURCES = [
    ROOT / "README.md",
    *sorted((ROOT / "docs").glob("*.md")),
    *sorted((ROOT / "quartercar_mj").rglob("*.py")),
    *sorted((ROOT / "tests").glob("*.py")),
    *sorted((ROOT / "benchmarks").glob("*.py")),
]
PATH = re.compile(r"(?<![\w/.-])((?:quartercar_mj|tests|docs|benchmarks|\.ci)/[\w./-]*[\w/])")
DOTTED = re.compile(r"(?<![\w.])(quartercar_mj(?:\.\w+)+)")
SELF = Path(__file__).resolve()
# Dotted names that are not Python: the protobuf message of the MCAP /signals topic.
NOT_PYTHON = {"quartercar_mj.Signals"}


@functools.cache
def top_level_names(path: Path) -> frozenset[str]:
    tree = ast.parse(path.read_text())
    names = set()
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, (ast.Assign, ast.AnnAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            for t in targets:
                names.update(n.id for n in ast.walk(t) if isinstance(n, ast.Name))
        elif isinstance(node, (ast.Import, ast.ImportFrom)):
            names.update((a.asname or a.name).split(".")[0] for a in node.names)
    if path.name == "__init__.py":  # a package's lazy public names (``_API`` tables)
        names.update(re.findall(r'^\s+"(\w+)": "[\w.]+",', path.read_text(), re.M))
    return frozenset(names)


def module_file(dotted: str) -> Path | None:
    base = ROOT.joinpath(*dotted.split("."))
    if (base / "__init__.py").is_file():
        return base / "__init__.py"
    if base.with_suffix(".py").is_file():
        return base.with_suffix(".py")
    return None


def dotted_exists(dotted: str) -> bool:
    parts = dotted.split(".")
    for n in range(len(parts), 0, -1):
        path = module_file(".".join(parts[:n]))
        if path is not None:
            rest = parts[n:]
            return not rest or rest[0] in top_level_names(path)
    return False


def broken_references(sources: list[Path]) -> list[str]:
    bad = []
    for source in sources:
        if source.resolve() == SELF:
            continue
        text = source.read_text()
        rel = source.relative_to(ROOT)
        for m in PATH.finditer(text):
            target = m.group(1).rstrip(".")
            if "*" in target or "{" in target:
                continue
            if not (ROOT / target).exists():
                bad.append(f"{rel}:{text.count(chr(10), 0, m.start()) + 1}: no file or folder {target}")
        for m in DOTTED.finditer(text):
            name = m.group(1)
            # A file name written with its suffix (``quartercar_mj.mjcf`` package data aside).
            if name.endswith((".py", ".xml", ".md")) or name in NOT_PYTHON:
                continue
            if not dotted_exists(name):
                bad.append(f"{rel}:{text.count(chr(10), 0, m.start()) + 1}: no module or name {name}")
    return bad


def test_every_named_path_and_module_exists():
    assert broken_references(SOURCES) == []


def test_the_non_python_names_are_what_the_code_writes():
    from quartercar_mj.viz.mcap_file import SIGNALS_MESSAGE

    assert {SIGNALS_MESSAGE} == NOT_PYTHON


def test_a_broken_reference_is_found(tmp_path):
    doc = ROOT / "docs" / "architecture.md"
    fake = doc.parent / ".reference-probe.md"
    fake.write_text("See `quartercar_mj/nowhere.py`, ``quartercar_mj.loop.no_such_name`` and quartercar_mj.loop.drive.")
    try:
        found = broken_references([fake])
    finally:
        fake.unlink()
    assert [f.split(": ", 1)[1] for f in found] == [
        "no file or folder quartercar_mj/nowhere.py",
        "no module or name quartercar_mj.loop.no_such_name",
    ]
