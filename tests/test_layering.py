"""The package's modules import one another without a cycle (issue: general faces, item 4).

Every ``from . import x`` / ``from .x import y`` in every module, at top level or inside a function, is an
edge; the graph must be acyclic, so that each module can be read (and imported) knowing only those below it.
"""

from __future__ import annotations

import ast
import graphlib
import pathlib

import vnlkit

PKG = pathlib.Path(vnlkit.__file__).parent


def import_graph() -> dict[str, set[str]]:
    mods = {p.stem for p in PKG.glob("*.py")}
    graph = {}
    for name in mods:
        deps = set()
        for node in ast.walk(ast.parse((PKG / f"{name}.py").read_text())):
            if isinstance(node, ast.ImportFrom) and node.level == 1:
                deps |= {node.module.split(".")[0]} if node.module else {a.name for a in node.names}
        graph[name] = deps & mods - {name}
    return graph


def test_no_import_cycle():
    graph = import_graph()
    try:
        order = list(graphlib.TopologicalSorter(graph).static_order())
    except graphlib.CycleError as e:  # pragma: no cover - the failure message
        raise AssertionError(f"import cycle: {' -> '.join(e.args[1])}") from None
    assert set(order) == set(graph)


def test_solver_layers():
    g = import_graph()
    # the models know nothing of the result type or the solvers above them
    assert not g["_statics"] & {"_loads", "_loaded", "_equilibrium", "_frictionless", "_friction", "_solve", "_io"}
    assert not g["_loads"] & {"_loaded", "_equilibrium", "_frictionless", "_friction", "_solve"}
    # the file reader imports no solver
    assert not g["_io"] & {"_statics", "_loaded", "_equilibrium", "_frictionless", "_friction", "_solve"}
    # friction builds on the frictionless solve, never on the public entry point that dispatches to it
    assert "_frictionless" in g["_friction"] and "_solve" not in g["_friction"]
    assert {"_friction", "_frictionless"} <= g["_solve"]


def test_graph_sees_lazy_imports():
    # the checker must see imports inside functions, or a cycle could hide in one
    g = import_graph()
    assert "_feasibility" in g["_equilibrium"]  # imported lazily, inside a property
