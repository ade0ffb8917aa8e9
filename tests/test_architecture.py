"""The layers of docs/ARCHITECTURE.md, enforced: every import in monopod/ and derive/
(module level and inside functions) goes one way, and no two modules import each other in
a cycle. The layer table is read from the document itself, so the two cannot drift."""
from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("monopod", "derive")
FACADE = "monopod"


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def modules() -> dict[str, Path]:
    return {module_name(p): p for pkg in PACKAGES for p in sorted((ROOT / pkg).rglob("*.py"))}


def imports_of(name: str, path: Path, known: set[str]) -> set[str]:
    """The project modules that the module `name` imports, anywhere in its body."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
                package = package[:len(package) - (node.level - 1)]
                base = ".".join(package + ([base] if base else []))
            targets = [f"{base}.{alias.name}" for alias in node.names]
        else:
            continue
        for target in targets:
            while target and target not in known:   # `from a.b import name` -> a.b
                target = target.rpartition(".")[0]
            if target and target != name:
                found.add(target)
    return found


def import_graph() -> dict[str, set[str]]:
    mods = modules()
    return {name: imports_of(name, path, set(mods)) for name, path in mods.items()}


def documented_layers() -> list[tuple[str, list[str]]]:
    """(layer, module prefixes) in the order of ARCHITECTURE.md's layer table, lowest first.
    `derive/` names the package derive; `.sim` abbreviates monopod.sim."""
    text = (ROOT / "docs" / "ARCHITECTURE.md").read_text()
    table = text.split("| layer | packages |", 1)[1].split("\n\n", 1)[0]
    layers = []
    for row in table.strip().splitlines():
        if not row.startswith("|") or set(row) <= set("|-: "):
            continue   # the rest of the header row, the separator
        cells = [cell.strip() for cell in row.strip("|").split("|")]
        prefixes = []
        for token in re.findall(r"`([^`]+)`", cells[1]):
            token = token.rstrip("/")
            prefixes.append(f"{FACADE}{token}" if token.startswith(".") else token)
        layers.append((cells[0], prefixes))
    return layers


def layer_of(module: str, layers) -> int | None:
    best, best_len = None, -1
    for rank, (_, prefixes) in enumerate(layers):
        for prefix in prefixes:
            if (module == prefix or module.startswith(prefix + ".")) and len(prefix) > best_len:
                best, best_len = rank, len(prefix)
    return best


def test_the_layer_table_is_read_and_covers_every_module():
    layers = documented_layers()
    names = [layer for layer, _ in layers]
    assert names[:2] == ["derivation", "generated"] and names[-1] == "command line", names
    unplaced = [m for m in modules() if m != FACADE and layer_of(m, layers) is None]
    assert not unplaced, f"modules in no layer of docs/ARCHITECTURE.md: {unplaced}"


def test_imports_go_one_way():
    layers = documented_layers()
    graph = import_graph()
    against = []
    for source, targets in graph.items():
        for target in sorted(targets):
            if target == FACADE:
                against.append(f"{source} imports the facade {FACADE} (import the submodule)")
                continue
            if source == FACADE:
                continue
            if source.startswith("derive") != target.startswith("derive"):
                against.append(f"{source} -> {target}: derive/ and the runtime share no code "
                               "(the runtime reads only generated/)")
                continue
            rank_source, rank_target = layer_of(source, layers), layer_of(target, layers)
            if rank_target > rank_source:
                against.append(f"{source} ({layers[rank_source][0]}) -> {target} "
                               f"({layers[rank_target][0]})")
    assert not against, "imports against docs/ARCHITECTURE.md's layers:\n" + "\n".join(against)


def strongly_connected(graph: dict[str, set[str]]) -> list[list[str]]:
    """Tarjan's strongly connected components with more than one module."""
    index, low, stack, on_stack, components = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                components.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return components


def test_no_import_cycles():
    graph = {m: {t for t in targets if t != FACADE} for m, targets in import_graph().items()
             if m != FACADE}
    cycles = strongly_connected(graph)
    assert not cycles, "import cycles:\n" + "\n".join(" <-> ".join(c) for c in cycles)


@pytest.mark.parametrize("graph, expected", [
    ({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}, [["a", "b", "c"]]),
    ({"a": {"b"}, "b": set(), "c": {"b"}}, []),
    ({"a": {"b"}, "b": {"a"}, "c": {"d"}, "d": {"c"}}, [["a", "b"], ["c", "d"]]),
])
def test_the_cycle_finder_finds_cycles(graph, expected):
    assert sorted(strongly_connected(graph)) == expected


def test_function_level_and_relative_imports_are_seen(tmp_path):
    source = ("import os\n"
              "from . import sibling\n"
              "def later():\n"
              "    from monopod.sim.dm import DetailedModel\n")
    path = tmp_path / "mod.py"
    path.write_text(source)
    known = {"monopod.sim", "monopod.sim.dm", "monopod.sim.sibling", "monopod.sim.mod"}
    assert imports_of("monopod.sim.mod", path, known) == {"monopod.sim.sibling",
                                                          "monopod.sim.dm"}
