"""The package's import graph, read statically (every import: module-level, inside a
function, or for type checking only): no cycles, and the layers point one way."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
# source folder → package (pyproject's package-dir)
TREES = {"uavbridge": "uavbridge", "sim": "uavbridge.sim", "policies": "uavbridge.policies"}
# package → packages it must never import
FORBIDDEN = {
    "uavbridge.sim": ("uavbridge.mavlink", "uavbridge.sitl", "uavbridge.bridge", "uavbridge.commands",
                      "uavbridge.harness"),
    "uavbridge.mavlink": ("uavbridge.sitl", "uavbridge.bridge", "uavbridge.commands", "uavbridge.harness"),
    "uavbridge.sitl": ("uavbridge.bridge", "uavbridge.commands", "uavbridge.harness"),
    "uavbridge.bridge": ("uavbridge.sitl", "uavbridge.commands", "uavbridge.harness"),
    "uavbridge.commands": ("uavbridge.harness",),
}
# where the cycle check applies (another package's internal cycles are its own test's)
CYCLE_FREE = ("uavbridge.sim", "uavbridge.mavlink", "uavbridge.sitl", "uavbridge.bridge",
              "uavbridge.commands", "uavbridge.harness")


def _modules() -> dict[str, Path]:
    out = {}
    for folder, pkg in TREES.items():
        for p in (ROOT / folder).rglob("*.py"):
            rel = p.relative_to(ROOT / folder).with_suffix("")
            parts = [x for x in rel.parts if x != "__init__"]
            out[".".join([pkg, *parts])] = p
    return out


def _imports(path: Path, mods: dict[str, Path]) -> set[str]:
    found: set[str] = set()

    def visit(node: ast.AST) -> None:
        for ch in ast.iter_child_nodes(node):
            if isinstance(ch, ast.Import):
                found.update(a.name for a in ch.names)
            elif isinstance(ch, ast.ImportFrom) and ch.module and not ch.level:
                for a in ch.names:
                    sub = f"{ch.module}.{a.name}"
                    found.add(sub if sub in mods else ch.module)
            visit(ch)
    visit(ast.parse(path.read_text(encoding="utf-8")))
    return {m for m in found if m in mods}


def _graph() -> dict[str, set[str]]:
    mods = _modules()
    return {m: _imports(p, mods) for m, p in mods.items()}


def _in(mod: str, pkg: str) -> bool:
    return mod == pkg or mod.startswith(pkg + ".")


def _cycles(graph: dict[str, set[str]], nodes: set[str]) -> list[list[str]]:
    """Strongly connected components of more than one module (or a self-import)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def strong(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph[v] & nodes:
            if w not in index:
                strong(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1 or v in graph[v]:
                out.append(sorted(comp))

    for v in sorted(nodes):
        if v not in index:
            strong(v)
    return out


def test_no_import_cycles():
    g = _graph()
    nodes = {m for m in g if any(_in(m, p) for p in CYCLE_FREE)}
    # a package's __init__ importing its own modules is not a cycle through them
    g = {m: {t for t in ts if not (m in TREES.values() or m.count(".") == 1) or not _in(t, m)}
         for m, ts in g.items()}
    assert _cycles(g, nodes) == []


@pytest.mark.parametrize("pkg", sorted(FORBIDDEN))
def test_layers_point_one_way(pkg):
    bad = sorted(f"{m} imports {t}" for m, ts in _graph().items() if _in(m, pkg)
                 for t in ts if any(_in(t, f) for f in FORBIDDEN[pkg]))
    assert bad == []
