"""The package's shape: no import cycle among its modules, and the rooms reach down, never up.

The import graph is read from the source (every ``import``/``from`` statement, at module level
or inside a function), so a lazy import that closes a cycle fails here too.
"""

from __future__ import annotations

import ast
from pathlib import Path

import contour_env

PKG = Path(contour_env.__file__).parent
#: The rooms from the bottom up; a module may import its own room and the rooms below it.
LAYERS = ["model", "control", "engine", "envs", "learn", "bench"]


def _module_name(path: Path) -> str:
    parts = path.relative_to(PKG.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def import_graph() -> dict[str, set[str]]:
    """``module -> the contour_env modules it imports`` for every module of the package."""
    files = {_module_name(p): p for p in PKG.rglob("*.py")}
    graph: dict[str, set[str]] = {}
    for name, path in files.items():
        deps: set[str] = set()
        pkg = name if path.name == "__init__.py" else name.rpartition(".")[0]
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    anchor = pkg.split(".")[: len(pkg.split(".")) - node.level + 1]
                    base = ".".join(anchor + ([base] if base else []))
                targets = [base] + [f"{base}.{a.name}" for a in node.names]
            else:
                continue
            deps |= {t for t in targets if t in files and t != name}
        graph[name] = deps
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle as a list of modules, or None (iterative depth-first search)."""
    state: dict[str, int] = {}
    for root in sorted(graph):
        if root in state:
            continue
        stack = [(root, iter(sorted(graph[root])))]
        path = [root]
        state[root] = 1
        while stack:
            node, it = stack[-1]
            nxt = next(it, None)
            if nxt is None:
                state[node] = 2
                stack.pop()
                path.pop()
            elif state.get(nxt) == 1:
                return path[path.index(nxt) :] + [nxt]
            elif nxt not in state:
                state[nxt] = 1
                stack.append((nxt, iter(sorted(graph[nxt]))))
                path.append(nxt)
    return None


def _room(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 and parts[1] in LAYERS else None


def test_no_import_cycle_in_the_package():
    graph = import_graph()
    assert len(graph) > 20 and "contour_env.engine.compiled" in graph
    assert find_cycle(graph) is None, f"import cycle: {' -> '.join(find_cycle(graph))}"


def test_the_cycle_finder_finds_a_cycle():
    """The check above could fail: a planted cycle (and a self-contained chain) are told apart."""
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": set()}) is None


def test_rooms_reach_down_never_up():
    up = []
    for mod, deps in import_graph().items():
        room = _room(mod)
        if room is None:
            continue
        for dep in deps:
            other = _room(dep)
            if other is not None and LAYERS.index(other) > LAYERS.index(room):
                up.append(f"{mod} -> {dep}")
    assert not up, "imports that reach up a layer: " + ", ".join(sorted(up))


def test_every_module_sits_in_a_room():
    loose = [m for m in import_graph() if m.count(".") == 1 and _room(m) is None]
    assert loose == [], f"modules outside the rooms {LAYERS}: {loose}"
