"""The package layering, read from the source (AST), not from what happens to be imported.

Checked:

- the graph of runtime imports between subpackages (module-level and function-level imports;
  imports under ``if TYPE_CHECKING:`` do not run and are left out) has no cycle;
- numerics packages never import :mod:`drivetrain.plotting` or matplotlib/plotly at module
  level, and import plotting lazily only inside a ``plot*`` / ``*figure`` function, the
  ``.plot()`` delegation of a result;
- :mod:`drivetrain.plotting` imports no numerics package at runtime: it draws data handed to it.
"""

from __future__ import annotations

import ast
from dataclasses import dataclass
from pathlib import Path

import drivetrain

ROOT = Path(drivetrain.__file__).parent

# Layers that present results; everything else is numerics or infrastructure.
PRESENTATION = {"plotting", "report", "cli", "__main__"}
# What plotting may import at runtime: infrastructure leaves, never numerics.
PLOTTING_MAY_IMPORT = {"plotting", "io", "naming", "errors", "units", "<root>", "_exports"}


@dataclass(frozen=True)
class Edge:
    source: str  # module, e.g. drivetrain.modal.analysis
    target: str  # imported module
    line: int
    function: str | None  # enclosing function (None: module level)


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _runtime_imports(path: Path) -> list[Edge]:
    module = _module_name(path)
    package = module if path.name == "__init__.py" else module.rsplit(".", 1)[0]
    edges: list[Edge] = []

    def resolve(node: ast.ImportFrom) -> str:
        if not node.level:
            return node.module or ""
        base = package.split(".")
        if node.level > 1:
            base = base[: -(node.level - 1)]
        return ".".join(base + ([node.module] if node.module else []))

    def walk(node: ast.AST, function: str | None) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and _is_type_checking(child.test):
                for stmt in child.orelse:  # the else branch runs
                    walk_stmt(stmt, function)
                continue
            walk_stmt(child, function)

    def walk_stmt(child: ast.AST, function: str | None) -> None:
        if isinstance(child, ast.Import):
            edges.extend(Edge(module, a.name, child.lineno, function) for a in child.names)
        elif isinstance(child, ast.ImportFrom):
            edges.append(Edge(module, resolve(child), child.lineno, function))
        elif isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef):
            walk(child, child.name if function is None else function)
        else:
            walk(child, function)

    walk(ast.parse(path.read_text(encoding="utf-8"), str(path)), None)
    return edges


def _subpackage(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "<root>"


def _all_edges() -> list[Edge]:
    return [e for p in sorted(ROOT.rglob("*.py")) for e in _runtime_imports(p)]


def _graph(edges: list[Edge]) -> dict[str, dict[str, list[Edge]]]:
    graph: dict[str, dict[str, list[Edge]]] = {}
    for e in edges:
        if not e.target.startswith("drivetrain"):
            continue
        a, b = _subpackage(e.source), _subpackage(e.target)
        if a != b:
            graph.setdefault(a, {}).setdefault(b, []).append(e)
    return graph


def _find_cycle(graph: dict[str, dict[str, list[Edge]]]) -> list[str] | None:
    """A cycle of the graph as a list of nodes, or None (depth-first search)."""
    state: dict[str, int] = {}  # 1 on the stack, 2 done
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph.get(node, {})):
            if state.get(nxt) == 1:
                return stack[stack.index(nxt):] + [nxt]
            if nxt not in state and (found := visit(nxt)):
                return found
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state and (found := visit(node)):
            return found
    return None


def test_the_ast_walk_sees_known_edges():
    # guards the checks below against a walker that finds nothing: these imports exist
    graph = _graph(_all_edges())
    assert "network" in graph["modal"]
    assert "modal" in graph["sensitivity"]
    assert "plotting" in graph["methodology"]  # the lazy .plot() delegation


def test_cycle_finder_finds_a_planted_cycle():
    e = Edge("drivetrain.a.x", "drivetrain.b.y", 1, None)
    assert _find_cycle({"a": {"b": [e]}, "b": {"c": [e]}, "c": {"a": [e]}}) == ["a", "b", "c", "a"]
    assert _find_cycle({"a": {"b": [e]}, "b": {"c": [e]}}) is None


def test_no_import_cycle_between_subpackages():
    graph = _graph(_all_edges())
    cycle = _find_cycle(graph)
    if cycle:
        detail = [f"{e.source}:{e.line} -> {e.target}"
                  for a, b in zip(cycle, cycle[1:], strict=False) for e in graph[a][b]]
        raise AssertionError(f"import cycle {' -> '.join(cycle)}: {detail}")


def test_numerics_never_import_plotting_at_import_time():
    bad = []
    for e in _all_edges():
        if _subpackage(e.source) in PRESENTATION:
            continue
        target = e.target.split(".")
        heavy_plot = target[0] in ("matplotlib", "plotly") or e.target.startswith(
            "drivetrain.plotting")
        if not heavy_plot:
            continue
        if e.function is None:
            bad.append(f"{e.source}:{e.line} imports {e.target} at module level")
        elif e.target.startswith("drivetrain.plotting") and not (
                e.function.startswith("plot") or e.function.endswith("figure")):
            bad.append(f"{e.source}:{e.line} imports {e.target} in {e.function}(), "
                       "not in a plot method")
    assert not bad, bad


def test_plotting_imports_no_numerics_at_runtime():
    bad = [f"{e.source}:{e.line} -> {e.target}" for e in _all_edges()
           if _subpackage(e.source) == "plotting" and e.target.startswith("drivetrain")
           and _subpackage(e.target) not in PLOTTING_MAY_IMPORT]
    assert not bad, bad
