"""The package's import graph read from its source (AST, imports inside functions included): for the layering tests."""

from __future__ import annotations

import ast
from dataclasses import dataclass
from pathlib import Path

PACKAGE = "expressive_speech"
SKIPPED = {"tests", "tools", "docs", "build", "dist", "wheels", "out"}


@dataclass(frozen=True)
class Edge:
    source: str           # importing module, e.g. "operators.speaking"
    target: str           # imported module of this package, e.g. "core"
    names: tuple[str, ...]  # names taken from it (`from x import a, b`); () for a plain module import
    line: int


def modules(root: Path) -> dict[str, Path]:
    """Module name (relative to the package, "" for the root) → its file."""
    found = {}
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(root)
        if rel.parts[0] in SKIPPED or any(p.startswith(".") for p in rel.parts):
            continue
        parts = list(rel.with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        found[".".join(parts)] = path
    return found


def _absolute(module: str, is_package: bool, node: ast.ImportFrom) -> str | None:
    """The package-relative module an ImportFrom names, or None when it is outside the package."""
    if node.level == 0:
        name = node.module or ""
        if name != PACKAGE and not name.startswith(PACKAGE + "."):
            return None
        return name[len(PACKAGE) + 1:]
    base = module.split(".") if module else []
    if not is_package:
        base = base[:-1]
    up = node.level - 1
    if up > len(base):
        return None
    base = base[:len(base) - up] if up else base
    return ".".join(base + ([node.module] if node.module else []))


def edges(root: Path) -> list[Edge]:
    """Every import of one of the package's modules by another, with the names it takes."""
    mods = modules(root)
    out = []
    for module, path in mods.items():
        tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
        is_package = path.name == "__init__.py"
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                target = _absolute(module, is_package, node)
                if target is None:
                    continue
                plain = []
                for alias in node.names:
                    sub = f"{target}.{alias.name}" if target else alias.name
                    if sub in mods:      # `from . import speaking`: the submodule itself
                        out.append(Edge(module, sub, (), node.lineno))
                    else:
                        plain.append(alias.name)
                if plain and target in mods:
                    out.append(Edge(module, target, tuple(plain), node.lineno))
            elif isinstance(node, ast.Import):
                for alias in node.names:
                    if alias.name.startswith(PACKAGE + "."):
                        name = alias.name[len(PACKAGE) + 1:]
                        if name in mods:
                            out.append(Edge(module, name, (), node.lineno))
    return [e for e in out if e.source != e.target]


def cycles(root: Path) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan, iterative)."""
    graph: dict[str, set[str]] = {m: set() for m in modules(root)}
    for e in edges(root):
        graph[e.source].add(e.target)
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found = []
    for start in graph:
        if start in index:
            continue
        work = [(start, iter(sorted(graph[start])))]
        index[start] = low[start] = len(index)
        stack.append(start)
        on_stack.add(start)
        while work:
            node, children = work[-1]
            for child in children:
                if child not in index:
                    index[child] = low[child] = len(index)
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(graph[child]))))
                    break
                if child in on_stack:
                    low[node] = min(low[node], index[child])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[node])
                if low[node] == index[node]:
                    component = []
                    while True:
                        member = stack.pop()
                        on_stack.discard(member)
                        component.append(member)
                        if member == node:
                            break
                    if len(component) > 1:
                        found.append(sorted(component))
    return found


def third_party(root: Path, folder: str) -> dict[str, set[str]]:
    """Top-level names of modules outside the package that the modules under ``folder`` import → importing modules."""
    out: dict[str, set[str]] = {}
    for module, path in modules(root).items():
        if module != folder and not module.startswith(folder + "."):
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            for name in names:
                top = name.split(".")[0]
                if top != PACKAGE:
                    out.setdefault(top, set()).add(module)
    return out
