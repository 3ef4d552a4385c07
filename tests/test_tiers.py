"""The fast tier (``make test-fast``, ``pytest -m "not slow"``) still reaches every module.

Collected for real (``pytest --collect-only``), so the markers and the slow fixtures of
``tests/conftest.py`` are applied as in a run. Two rules: every test module keeps at least
one fast test, and the fast test modules' imports reach every module of the package
(through the project's own import graph, ``tests/test_layers.py``). Both collect the suite
in a subprocess (about 10 s each), so they belong to the full tier themselves; each tier is
collected once per process, and both tests are one xdist group so that one process serves both.
"""

from __future__ import annotations

import ast
import functools
import subprocess
import sys
from pathlib import Path

import pytest
from test_layers import import_graph

ROOT = Path(__file__).resolve().parent.parent


@functools.cache
def collected(marker: str) -> list[str]:
    cmd = [sys.executable, "-m", "pytest", "--collect-only", "-q", "-p", "no:cacheprovider", "-m", marker, "tests"]
    done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    return [line for line in done.stdout.splitlines() if "::" in line]


@pytest.mark.slow
@pytest.mark.xdist_group("tiers")
def test_every_test_module_has_fast_tests_and_the_full_tier_is_larger():
    fast = collected("not slow")
    slow = collected("slow")
    fast_files = {n.split("::")[0] for n in fast}
    every = {f"tests/{p.name}" for p in (ROOT / "tests").glob("test_*.py")}
    assert every - fast_files == set()
    assert slow and not set(fast) & set(slow)


def _project_imports(path: Path) -> set[str]:
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
            out.add(node.module)
            out.update(f"{node.module}.{a.name}" for a in node.names)
    return {name for name in out if name.split(".")[0] == "quartercar_mj"}


def _named_by_string(module: str, path: Path, files: dict[str, Path]) -> set[str]:
    """Modules a module loads by name: a lazy table's ``"passive"`` beside a package's
    ``__init__``, or ``resources.files("quartercar_mj.mjcf")``."""
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Constant) and isinstance(node.value, str):
            for name in (node.value, f"{package}.{node.value}"):
                if name in files and name != module:
                    out.add(name)
    return out


@pytest.mark.slow
@pytest.mark.xdist_group("tiers")
def test_the_fast_tier_reaches_every_module():
    graph, files = import_graph(ROOT)
    fast_files = {n.split("::")[0] for n in collected("not slow")}
    seen: set[str] = set()
    stack = []
    for name in fast_files:
        for target in _project_imports(ROOT / name):
            while target and target not in files:  # ``from pkg import name``: the module pkg
                target = target.rpartition(".")[0]
            if target:
                stack.append(target)
    while stack:
        module = stack.pop()
        if module in seen:
            continue
        seen.add(module)
        stack.extend(graph[module])
        stack.extend(_named_by_string(module, files[module], files))
        # A package's modules are reached through it when the package is imported.
        parent = module.rpartition(".")[0]
        if parent in files:
            stack.append(parent)
    unreached = sorted(set(files) - seen - {"quartercar_mj.__main__"})
    assert unreached == []


def test_modules_named_by_string_count_as_reached():
    """The lazy loaders name their modules in strings: the controllers package's table
    (``"passive"``) and the MJCF package data (``resources.files("quartercar_mj.mjcf")``)."""
    graph, files = import_graph(ROOT)
    controllers = _named_by_string("quartercar_mj.controllers", files["quartercar_mj.controllers"], files)
    assert "quartercar_mj.controllers.passive" in controllers
    mjcf = _named_by_string("quartercar_mj.plants.mjcf", files["quartercar_mj.plants.mjcf"], files)
    assert "quartercar_mj.mjcf" in mjcf
    assert "quartercar_mj.controllers.passive" not in graph["quartercar_mj.controllers"]  # only by string
