"""The package's layers, bottom to top: a module may import its own layer and those below it,
never one above (read with ast from every module, function-level imports included: the graph
of :mod:`test_import_cycles`).

Where a package spans two layers, the module is named (the most specific name wins):
``closed_loop.run`` drives the ROS twin's nodes as well as the loop, so it sits above
``nodes``; ``site.job`` runs the closed loop, so it sits above it, while the rest of ``site``
(IC maps of recorded runs) sits below the live view that shows the map as it grows.
"""
from __future__ import annotations

from test_import_cycles import PACKAGE, import_graph

#: (what the layer is, the modules and packages in it), bottom first
LAYERS = (
    ("ground: parameters, errors, records, topics, geometry, outputs",
     ("", "params", "errors", "streams", "topics", "geo", "utc", "signals", "output")),
    ("physics", ("model",)),
    ("estimation and control", ("estimation", "control")),
    ("bags", ("bag",)),
    ("reports and IC maps of recorded runs", ("report", "site")),
    ("the closed loop without ROS", ("closed_loop", "loop", "kernels")),
    ("the ROS shells and the live view", ("nodes", "live")),
    ("one closed-loop run with either engine", ("closed_loop.run",)),
    ("applications: batch, the site job", ("batch", "site.job")),
    ("the command line", ("cli",)),
)


def layer_of(module: str) -> int:
    """Index in LAYERS of a dotted module name of the package (the longest matching entry)."""
    name = module[len(PACKAGE) + 1:] if module.startswith(PACKAGE + ".") else ""
    best, depth = None, -1
    for i, (_, members) in enumerate(LAYERS):
        for m in members:
            if (m == "" and name == "") or (m and (name == m or name.startswith(m + "."))):
                if len(m) > depth:
                    best, depth = i, len(m)
    if best is None:
        raise AssertionError(f"{module} is in no layer: add it to LAYERS")
    return best


def upward_imports(graph: dict[str, set[str]]) -> list[str]:
    """Every import from a module to a module of a higher layer, as one line each."""
    out = []
    for mod in sorted(graph):
        mine = layer_of(mod)
        for target in sorted(graph[mod]):
            theirs = layer_of(target)
            if theirs > mine:
                out.append(f"{mod} ({LAYERS[mine][0]}) imports {target} ({LAYERS[theirs][0]})")
    return out


def test_layer_of_takes_the_most_specific_entry():
    assert layer_of("roller_twin") == 0 and layer_of("roller_twin.params") == 0
    assert layer_of("roller_twin.closed_loop.scenario") < layer_of("roller_twin.nodes.simulator")
    assert layer_of("roller_twin.nodes.twin") < layer_of("roller_twin.closed_loop.run")
    assert layer_of("roller_twin.site.map") < layer_of("roller_twin.live.icmap") < layer_of("roller_twin.site.job")


def test_an_upward_import_is_found():
    graph = {"roller_twin.model.site": {"roller_twin.site.geo"}, "roller_twin.cli.demo": {"roller_twin.model.site"}}
    assert upward_imports(graph) == ["roller_twin.model.site (physics) imports roller_twin.site.geo "
                                     "(reports and IC maps of recorded runs)"]


def test_every_module_has_a_layer_and_no_import_runs_up():
    found = upward_imports(import_graph())
    assert not found, "imports that run up the layers:\n" + "\n".join(found)
