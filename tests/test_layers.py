"""The package's layers point down only, with no import cycle, lazy imports included.

The import graph of ``flatnr/`` is read with ``ast`` from every ``import`` and
``from … import`` statement, those inside functions too. Each module belongs to a layer (its
subpackage, or the utilities at the top of the package); a module may import modules of its
own layer or of a layer below it, never one above it, and the modules must not import each
other in a cycle. Only the package's entry points (``flatnr/__init__.py`` and
``flatnr/__main__.py``) stand above everything.
"""

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "flatnr"

LAYERS = (
    ("errors", "symbols", "plotting", "progress", "machine", "output", "aliases"),
    ("system",),
    ("theory",),
    ("conditions",),
    ("simulation",),
    ("models",),
    ("paper",),
    ("interop",),
    ("comparison",),
    ("cli",),
    ("__init__", "__main__"),
)
"""Bottom to top: a top-level module or subpackage of flatnr in each layer."""

MAX_LINES = 600
"""No module is longer."""


def _modules(root=PACKAGE):
    modules = {}
    for path in sorted(root.rglob("*.py")):
        parts = ("flatnr", *path.relative_to(root).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        modules[".".join(parts)] = path
    return modules


def import_graph(root=PACKAGE):
    """``{module: {imported module, …}}`` of the flatnr modules below ``root``."""
    modules = _modules(root)
    graph = {}
    for name, path in modules.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        edges = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = package.split(".")[: len(package.split(".")) - node.level + 1]
                    origin = ".".join(base + ([node.module] if node.module else []))
                else:
                    origin = node.module or ""
                targets = [f"{origin}.{alias.name}" if f"{origin}.{alias.name}" in modules
                           else origin for alias in node.names]
            else:
                continue
            edges.update(target for target in targets if target in modules and target != name)
        graph[name] = edges
    return graph


def layer(module):
    """The index in :data:`LAYERS` of ``module`` (``flatnr.…``)."""
    parts = module.split(".")
    head = "__init__" if len(parts) == 1 else parts[1]
    for index, members in enumerate(LAYERS):
        if head in members:
            return index
    raise AssertionError(f"{module} belongs to no layer: add it to LAYERS")


def cycles(graph):
    """The strongly connected components of ``graph`` with more than one module."""
    index, low, stack, on_stack, found = {}, {}, [], set(), []

    def visit(node):
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for other in sorted(graph[node]):
            if other not in index:
                visit(other)
                low[node] = min(low[node], low[other])
            elif other in on_stack:
                low[node] = min(low[node], index[other])
        if low[node] == index[node]:
            component = []
            while True:
                other = stack.pop()
                on_stack.discard(other)
                component.append(other)
                if other == node:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return found


def test_no_import_cycle():
    assert cycles(import_graph()) == []


def test_imports_point_down():
    upward = [f"{module} (layer {layer(module)}) imports {other} (layer {layer(other)})"
              for module, edges in import_graph().items() for other in sorted(edges)
              if layer(other) > layer(module)]
    assert upward == []


def test_every_module_has_a_layer_and_fits_on_a_few_screens():
    for module, path in _modules().items():
        layer(module)
        lines = len(path.read_text(encoding="utf-8").splitlines())
        assert lines <= MAX_LINES, f"{module} has {lines} lines (at most {MAX_LINES})"


def test_the_graph_sees_lazy_imports_and_cycles(tmp_path):
    """The oracle can fail: a lazy import inside a function is an edge, and a cycle of two
    is found."""
    package = tmp_path / "flatnr"
    (package / "system").mkdir(parents=True)
    (package / "paper").mkdir()
    for init in (package, package / "system", package / "paper"):
        (init / "__init__.py").write_text("")
    (package / "system" / "model.py").write_text(
        "def f():\n    from ..paper import scenarios\n")
    (package / "paper" / "scenarios.py").write_text("from ..system.model import f\n")
    graph = import_graph(package)
    assert graph["flatnr.system.model"] == {"flatnr.paper.scenarios"}
    assert cycles(graph) == [["flatnr.paper.scenarios", "flatnr.system.model"]]
    assert layer("flatnr.paper.scenarios") > layer("flatnr.system.model")


def test_nothing_below_the_command_line_imports_it():
    below = [name for name, edges in import_graph().items()
             if any(edge.startswith("flatnr.cli") for edge in edges)
             and not name.startswith(("flatnr.cli", "flatnr.__main__")) and name != "flatnr"]
    assert below == []
