"""The import rule of docs/architecture.md, read from the source files themselves.

Layers, lowest first; each may import only the layers below it:

1. ``quartercar_mj.controllers``: control laws; nothing of the project.
2. the simulation core (``quartercar_mj`` outside ``app``, ``viz`` and ``controllers``).
3. ``quartercar_mj.viz``: logs and figures; reads the core's records.
4. ``quartercar_mj.app``: the command line and the commands, the only code that imports
   both the core and ``viz``.

No module graph may have a cycle. Every ``import`` counts, at module level or inside a
function, except those under ``if TYPE_CHECKING:`` (never executed).
"""

from __future__ import annotations

import ast
import shutil
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def module_files(root: Path) -> dict[str, Path]:
    """Module name -> source file, for every module of the package (the checkout is the import layout)."""
    out = {}
    for path in sorted((root / "quartercar_mj").rglob("*.py")):
        rel = path.relative_to(root).with_suffix("")
        parts = [p for p in rel.parts if p != "__init__"]
        out[".".join(parts)] = path
    return out


def _is_type_checking(node: ast.If) -> bool:
    t = node.test
    return (isinstance(t, ast.Name) and t.id == "TYPE_CHECKING") or (
        isinstance(t, ast.Attribute) and t.attr == "TYPE_CHECKING"
    )


def _imports(tree: ast.AST):
    stack = [tree]
    while stack:
        node = stack.pop()
        if isinstance(node, ast.If) and _is_type_checking(node):
            stack.extend(node.orelse)
            continue
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            yield node
        stack.extend(ast.iter_child_nodes(node))


def import_graph(root: Path) -> tuple[dict[str, set[str]], dict[str, Path]]:
    """Project module -> the project modules it imports (external imports dropped)."""
    files = module_files(root)
    graph: dict[str, set[str]] = {name: set() for name in files}
    for name, path in files.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        for node in _imports(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            else:
                base = node.module or ""
                if node.level:
                    anchor = package.split(".")
                    anchor = anchor[: len(anchor) - node.level + 1]
                    base = ".".join([*anchor, base] if base else anchor)
                # ``from pkg import mod`` imports the module pkg.mod when there is one.
                targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in files else base for a in node.names]
            for target in targets:
                # The closest project module: ``import a.b.c`` where only a.b is a module.
                while target and target not in files:
                    target = target.rpartition(".")[0]
                if target and target != name:
                    graph[name].add(target)
    return graph, files


def layer(module: str) -> str:
    if module == "quartercar_mj.__main__":  # ``python -m quartercar_mj``: the command line
        return "app"
    for prefix, name in (
        ("quartercar_mj.controllers", "controllers"),
        ("quartercar_mj.viz", "viz"),
        ("quartercar_mj.app", "app"),
    ):
        if module == prefix or module.startswith(prefix + "."):
            return name
    return "core"


# What each layer may import besides itself.
ALLOWED = {
    "controllers": set(),
    "core": {"controllers"},
    "viz": {"core", "controllers"},
    "app": {"core", "viz", "controllers"},
}


def forbidden_edges(graph: dict[str, set[str]], files: dict[str, Path], root: Path) -> list[str]:
    bad = []
    for src, targets in sorted(graph.items()):
        for dst in sorted(targets):
            a, b = layer(src), layer(dst)
            # The package's own __init__ (the public API) is reached only lazily.
            if a != b and b not in ALLOWED[a]:
                bad.append(
                    f"{files[src].relative_to(root)} ({a}) imports {files[dst].relative_to(root)} ({b}): "
                    f"{a} may import only {', '.join(sorted(ALLOWED[a])) or 'itself'}"
                )
    return bad


def cycles(graph: dict[str, set[str]], files: dict[str, Path], root: Path) -> list[str]:
    """One message per strongly connected component of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on_stack: set[str] = set()
    stack: list[str] = []
    found = []
    counter = [0]

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                names = sorted(str(files[c].relative_to(root)) for c in comp)
                found.append("import cycle: " + " <-> ".join(names))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def violations(root: Path) -> list[str]:
    graph, files = import_graph(root)
    return forbidden_edges(graph, files, root) + cycles(graph, files, root)


def test_the_layers_import_one_way_without_cycles():
    assert violations(ROOT) == []


def test_the_graph_sees_real_edges():
    graph, _ = import_graph(ROOT)
    assert "quartercar_mj.controllers" in graph["quartercar_mj.registry"] or any(
        t.startswith("quartercar_mj.controllers") for t in graph["quartercar_mj.registry"]
    )
    assert any(t.startswith("quartercar_mj.viz") for src in graph if layer(src) == "app" for t in graph[src])


@pytest.fixture
def tree(tmp_path: Path) -> Path:
    shutil.copytree(ROOT / "quartercar_mj", tmp_path / "quartercar_mj", ignore=shutil.ignore_patterns("__pycache__"))
    return tmp_path


def _append(path: Path, line: str) -> None:
    path.write_text(path.read_text() + f"\n\ndef _injected():\n    {line}\n")


def test_a_core_module_importing_viz_fails_naming_both_files(tree: Path):
    _append(tree / "quartercar_mj" / "metrics.py", "from quartercar_mj.viz import figures")
    found = violations(tree)
    assert len(found) == 1
    assert "quartercar_mj/metrics.py (core) imports quartercar_mj/viz/figures.py (viz)" in found[0]


def test_a_controller_importing_the_core_fails(tree: Path):
    _append(tree / "quartercar_mj" / "controllers" / "lqr.py", "from ..errors import InputError")
    found = violations(tree)
    assert any(
        "quartercar_mj/controllers/lqr.py (controllers) imports quartercar_mj/errors.py (core)" in f for f in found
    )


def test_viz_importing_the_command_line_fails(tree: Path):
    _append(tree / "quartercar_mj" / "viz" / "figures.py", "import quartercar_mj.app.cli")
    assert any(
        "quartercar_mj/viz/figures.py (viz) imports quartercar_mj/app/cli.py (app)" in f for f in violations(tree)
    )


def test_a_cycle_fails_naming_both_files(tree: Path):
    _append(tree / "quartercar_mj" / "roads.py", "from . import spec")  # spec imports roads
    found = violations(tree)
    assert found == ["import cycle: quartercar_mj/roads.py <-> quartercar_mj/spec.py"]


def test_type_checking_imports_are_not_edges(tree: Path):
    path = tree / "quartercar_mj" / "roads.py"
    path.write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from . import spec\n" + path.read_text())
    assert violations(tree) == []
