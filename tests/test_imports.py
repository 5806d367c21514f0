"""The package's imports run one way: no import circle between its modules, no module that
imports a private (underscore) name from another, and nothing that imports ``scripts/``.
Read from the source with ``ast``, so function-local imports count too."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("dreamer_lvs", "worlds")


def modules() -> dict[str, Path]:
    out = {}
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            name = ".".join(path.relative_to(ROOT).with_suffix("").parts)
            out[name.removesuffix(".__init__")] = path
    return out


def imports(mods: dict[str, Path]) -> tuple[dict[str, set[str]], list[str]]:
    """Each module's imported package modules, and every ``from M import _name`` with M
    another package module."""
    graph: dict[str, set[str]] = {m: set() for m in mods}
    private = []

    def owner(name: str) -> str | None:
        while name and name not in mods:
            name = name.rpartition(".")[0]
        return name or None

    for mod, path in mods.items():
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                targets = [(owner(a.name), a.name) for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                targets = []
                for a in node.names:
                    target = owner(f"{node.module}.{a.name}") or owner(node.module)
                    targets.append((target, a.name))
                    if a.name.startswith("_") and target not in (None, mod):
                        private.append(f"{mod}: from {node.module} import {a.name}")
            else:
                continue
            graph[mod].update(t for t, _ in targets if t is not None and t != mod)
    return graph, private


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                out.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_no_import_circle():
    graph, _ = imports(modules())
    assert cycles(graph) == []


def test_no_private_name_imported_from_another_module():
    _, private = imports(modules())
    assert private == []


def test_nothing_imports_the_cli_or_scripts():
    graph, _ = imports(modules())
    users = [m for m, deps in graph.items() if "dreamer_lvs.cli" in deps]
    assert users == ["dreamer_lvs.__main__"]  # `python -m dreamer_lvs` only
    for path in modules().values():
        text = path.read_text(encoding="utf-8")
        assert "import scripts" not in text and "from scripts" not in text, path
        assert "benchmarks" not in text, path


def test_the_checker_finds_a_circle():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
