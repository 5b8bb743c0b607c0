"""The layering the design notes promise, read from the source (ast), so it cannot silently rot.

- no cycle between packages (a package: ``firmopt.<sub>`` for every sub-package, and the core modules
  directly under ``firmopt/`` together); imports under ``if TYPE_CHECKING:`` do not count;
- no private name (``_x``) imported from another module;
- modules stay under ``MAX_LINES`` lines unless they are listed below with the one concern they hold.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: source folder -> installed package (pyproject.toml's package-dir)
FOLDERS = {"firmopt": "firmopt", "robots": "firmopt.robots", "problems": "firmopt.problems",
           "solvers": "firmopt.solvers", "studies": "firmopt.studies"}
MAX_LINES = 400
#: Modules allowed past MAX_LINES, each holding one concern.
LONG_MODULES = {
    "firmopt.friction": "the friction prior distributions (each with its closed-form CVaR) and the presets",
    "firmopt.geometry.shapes": "the primitive shapes and every method the layers need of them",
    "firmopt.datasets.dexgraspnet": "the DexGraspNet importer (layout, records, projection onto the union)",
    "firmopt.problems.program": "the synthesis program: its symbols and the terms a user adds",
}


def _modules() -> dict[str, tuple[Path, bool]]:
    out = {}
    for folder, package in FOLDERS.items():
        for path in sorted((ROOT / folder).rglob("*.py")):
            parts = list(path.relative_to(ROOT / folder).with_suffix("").parts)
            is_package = parts[-1] == "__init__"
            if is_package:
                parts = parts[:-1]
            out[".".join([package, *parts])] = (path, is_package)
    return out


MODULES = _modules()
PACKAGES = {name for name, (_, is_pkg) in MODULES.items() if is_pkg and name.count(".") == 1}


def package_of(module: str) -> str:
    """``firmopt.<sub>`` for a module of a sub-package, else ``firmopt`` (the core)."""
    head = ".".join(module.split(".")[:2])
    return head if head in PACKAGES else "firmopt"


def _type_checking_nodes(tree: ast.AST) -> set[int]:
    skip = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            skip |= {id(n) for n in ast.walk(node)}
    return skip


def imports(module: str) -> list[tuple[str, str | None, int]]:
    """``(imported module, imported name or None, line)`` of every import statement of ``module``."""
    path, is_package = MODULES[module]
    tree = ast.parse(path.read_text(encoding="utf-8"))
    skip = _type_checking_nodes(tree)
    base = module if is_package else module.rsplit(".", 1)[0]
    out = []
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.Import):
            out += [(alias.name, None, node.lineno) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                parts = base.split(".")
                parts = parts[:len(parts) - node.level + 1]
                target = ".".join(parts + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            for alias in node.names:
                if f"{target}.{alias.name}" in MODULES:
                    out.append((f"{target}.{alias.name}", None, node.lineno))
                else:
                    out.append((target, alias.name, node.lineno))
    return [(t, n, line) for t, n, line in out if t in MODULES]


def package_graph() -> dict[str, dict[str, list[str]]]:
    """Package -> imported package -> the module imports that make the edge."""
    graph: dict[str, dict[str, list[str]]] = {}
    for module in MODULES:
        for target, _, line in imports(module):
            a, b = package_of(module), package_of(target)
            if a != b:
                graph.setdefault(a, {}).setdefault(b, []).append(f"{module}:{line} -> {target}")
    return graph


def cycles(graph: dict[str, dict[str, list[str]]]) -> list[list[str]]:
    """Strongly connected components with more than one package (Tarjan)."""
    index, low, stack, on, out, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph.get(v, {}):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                out.append(sorted(component))

    for v in sorted(set(graph) | {w for edges in graph.values() for w in edges}):
        if v not in index:
            visit(v)
    return out


def test_the_source_tree_is_read():
    """The checks below see every package (a renamed folder would make them vacuous)."""
    assert {"firmopt.geometry", "firmopt.objects", "firmopt.robots", "firmopt.problems", "firmopt.solvers",
            "firmopt.validate", "firmopt.runs", "firmopt.studies"} <= PACKAGES
    graph = package_graph()
    assert "firmopt.geometry" in graph["firmopt.robots"] and "firmopt.geometry" in graph["firmopt.objects"]


def test_no_cycle_between_packages():
    graph = package_graph()
    found = cycles(graph)
    detail = "; ".join(
        " / ".join(f"{a} -> {b} ({graph[a][b][0]})" for a in c for b in c if b in graph.get(a, {})) for c in found
    )
    assert not found, f"import cycles between packages: {detail}"


def test_the_cycle_check_can_fail():
    """The detector finds a planted two- and three-package cycle."""
    assert cycles({"a": {"b": ["x"]}, "b": {"a": ["y"]}}) == [["a", "b"]]
    assert cycles({"a": {"b": ["x"]}, "b": {"c": ["y"]}, "c": {"a": ["z"]}, "d": {"a": ["w"]}}) == [["a", "b", "c"]]


def test_no_private_name_is_imported_across_modules():
    bad = [f"{m}:{line} imports {name} from {target}"
           for m in MODULES for target, name, line in imports(m)
           if name is not None and name.startswith("_") and not name.startswith("__") and target != m]
    assert not bad, "private names imported across modules:\n" + "\n".join(bad)


@pytest.mark.parametrize("module", sorted(MODULES))
def test_modules_hold_one_concern(module):
    path, _ = MODULES[module]
    lines = len(path.read_text(encoding="utf-8").splitlines())
    if module in LONG_MODULES:
        assert lines > MAX_LINES, f"{module} is short again: drop it from LONG_MODULES"
    else:
        assert lines <= MAX_LINES, f"{module} has {lines} lines (> {MAX_LINES}): split it or say why in LONG_MODULES"
