"""The package's folders are its layers, and every import points down.

Every ``import`` and ``from ... import`` of ``src/qconvex`` is read from the source
with :mod:`ast`, wherever it stands: at module level, inside functions (deferred
imports) and under ``if TYPE_CHECKING:``.  Relative imports are resolved against
the importing module.  The test fails

* on an import cycle between modules (package ``__init__`` files included);
* on an import of a module of a higher layer than the importer's (``LAYERS``);
* on a module that ``LAYERS`` does not place (add it to the table), and on an
  entry of the table that names no module (remove it).

The layers (README, "Layout"):

==  ================  ===================================================================
L0  foundations       errors, limits, polynomial, realization, norms, formatting, jsonable,
                      plotting, progress, workers, magnitude_bounds/
L1  problem model     structure, qfilter, weights, families, problem, grids, domains, export
L2  yardstick         evaluation, results, serialization
L3  algorithms        hinf/, convex/
L4  routes            routes/ (one class per method, the pole choice, shared options)
L5  entry point       pipeline (``design``, ``ROUTES``), physical_limit (``hinf_limit``)
L6  families          closed_loop/ (paper Section 2), sampled/ (Q(z))
L7  tools             cases/, compare, sweep, spec, cli
==  ================  ===================================================================

``qconvex/__init__.py`` re-exports the public API and sits above everything; no
module of the package imports it.
"""

from __future__ import annotations

import ast
import pathlib

import pytest

import qconvex

PACKAGE = "qconvex"
ROOT = pathlib.Path(qconvex.__file__).parent

#: Layer of every module, by module name or by folder (the longest match wins).
LAYERS: dict[str, int] = {
    # L0 foundations: no knowledge of Q-filters
    "qconvex.errors": 0,
    "qconvex.limits": 0,
    "qconvex.polynomial": 0,
    "qconvex.realization": 0,
    "qconvex.norms": 0,
    "qconvex.formatting": 0,
    "qconvex.jsonable": 0,
    "qconvex.plotting": 0,
    "qconvex.progress": 0,
    "qconvex.workers": 0,
    "qconvex.magnitude_bounds": 0,
    # L1 the problem model: Omega(n, k, q), Q, weights, problem (29)
    "qconvex.structure": 1,
    "qconvex.qfilter": 1,
    "qconvex.weights": 1,
    "qconvex.families": 1,
    "qconvex.problem": 1,
    "qconvex.grids": 1,
    "qconvex.domains": 1,
    "qconvex.export": 1,
    # L2 the yardstick and the result types
    "qconvex.evaluation": 2,
    "qconvex.results": 2,
    "qconvex.serialization": 2,
    # L3 the algorithms
    "qconvex.hinf": 3,
    "qconvex.convex": 3,
    # L4 one route per method
    "qconvex.routes": 4,
    # L5 the entry point
    "qconvex.pipeline": 5,
    "qconvex.physical_limit": 5,
    "qconvex.orders": 5,
    # L6 the problem families built on the entry point
    "qconvex.closed_loop": 6,
    "qconvex.sampled": 6,
    # L7 tools
    "qconvex.cases": 7,
    "qconvex.compare": 7,
    "qconvex.sweep": 7,
    "qconvex.spec": 7,
    "qconvex.cli": 7,
    # the public API
    "qconvex": 8,
}


def modules() -> dict[str, tuple[pathlib.Path, bool]]:
    """Every module of the package: name -> (path, is a package ``__init__``)."""
    found = {}
    for path in sorted(ROOT.rglob("*.py")):
        parts = list(path.relative_to(ROOT.parent).with_suffix("").parts)
        is_package = parts[-1] == "__init__"
        if is_package:
            parts = parts[:-1]
        found[".".join(parts)] = (path, is_package)
    return found


MODULES = modules()


def _resolve(module: str, is_package: bool, node: ast.ImportFrom) -> str:
    if node.level == 0:
        return node.module or ""
    parts = module.split(".")
    if not is_package:
        parts = parts[:-1]
    if node.level > 1:
        parts = parts[: len(parts) - (node.level - 1)]
    return ".".join(parts + ([node.module] if node.module else []))


def _owner(name: str) -> str | None:
    """The module of the package that an imported dotted name belongs to."""
    while name and name not in MODULES:
        name = name.rpartition(".")[0]
    return name or None


def imports() -> dict[str, dict[str, int]]:
    """module -> {imported module of the package: line of the first such import}."""
    graph: dict[str, dict[str, int]] = {}
    for module, (path, is_package) in MODULES.items():
        edges: dict[str, int] = {}
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = _resolve(module, is_package, node)
                targets = [f"{base}.{alias.name}" if f"{base}.{alias.name}" in MODULES else base
                           for alias in node.names]
            for target in targets:
                if target != PACKAGE and not target.startswith(PACKAGE + "."):
                    continue
                owner = _owner(target)
                if owner is not None and owner != module:
                    edges.setdefault(owner, node.lineno)
        graph[module] = edges
    return graph


GRAPH = imports()


def layer(module: str) -> int | None:
    """The layer of a module: its own entry, or its closest folder's (the package root
    counts for itself only)."""
    if module == PACKAGE:
        return LAYERS[PACKAGE]
    name = module
    while name != PACKAGE:
        if name in LAYERS:
            return LAYERS[name]
        name = name.rpartition(".")[0]
    return None


def cycles(graph: dict[str, dict[str, int]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []
    counter = [0]

    def visit(node: str) -> None:
        index[node] = low[node] = counter[0]
        counter[0] += 1
        stack.append(node)
        on_stack.add(node)
        for successor in graph.get(node, {}):
            if successor not in index:
                visit(successor)
                low[node] = min(low[node], low[successor])
            elif successor in on_stack:
                low[node] = min(low[node], index[successor])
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

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return found


def test_every_module_has_a_layer() -> None:
    unplaced = sorted(module for module in MODULES if layer(module) is None)
    assert not unplaced, (
        f"modules without a layer: {unplaced}; add each (or its folder) to LAYERS in "
        "tests/test_layers.py, in the lowest layer whose modules are all it imports")


def test_every_entry_of_the_table_names_a_module() -> None:
    stale = sorted(name for name in LAYERS if not any(
        module == name or module.startswith(name + ".") for module in MODULES))
    assert not stale, f"LAYERS names no module for {stale}; remove the entries"


def test_there_is_no_import_cycle() -> None:
    found = cycles(GRAPH)
    assert not found, "import cycles (deferred and TYPE_CHECKING imports included): " + "; ".join(
        " <-> ".join(component) for component in found)


@pytest.mark.parametrize("module", sorted(MODULES))
def test_imports_point_down(module: str) -> None:
    own = layer(module)
    if own is None:
        pytest.skip("no layer (reported by test_every_module_has_a_layer)")
    upward = [f"line {line}: {target} (L{layer(target)})" for target, line in sorted(GRAPH[module].items())
              if (layer(target) or 0) > own]
    assert not upward, f"{module} (L{own}) imports a higher layer: " + "; ".join(upward)


def test_the_checker_sees_deferred_and_type_checking_imports() -> None:
    source = ast.parse(
        "from typing import TYPE_CHECKING\n"
        "if TYPE_CHECKING:\n    from .results import Design\n"
        "def f():\n    from .pipeline import design\n"
    )
    seen = [node for node in ast.walk(source) if isinstance(node, ast.ImportFrom)]
    resolved = {_resolve("qconvex.evaluation", False, node) for node in seen}
    assert {"qconvex.results", "qconvex.pipeline"} <= resolved
    assert cycles({"a": {"b": 1}, "b": {"c": 1}, "c": {"a": 1}, "d": {"a": 1}}) == [["a", "b", "c"]]
