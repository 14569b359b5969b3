"""The package's structure, drawn from its imports: no import cycle, and the layers go one way.

The graph is built from the source (``ast``), not by importing: every ``import`` / ``from ...
import`` of a ``bicast_sim`` module anywhere in a module (top level or inside a function) is an
edge, so a function-level import cannot hide a cycle. Importing ``a.b.c`` also runs the package
``__init__`` files of ``a`` and ``a.b``, so those are edges too. Imports under
``if TYPE_CHECKING:`` never run and are left out.
"""

import ast
from pathlib import Path

import networkx as nx
import pytest

import bicast_sim

PACKAGE = Path(bicast_sim.__file__).parent

# The layers from the bottom up: a module may import its own layer and the layers below, never a
# layer above, and packages of one layer do not import each other. The simulator (physics, its
# renderer) is below the controllers and the operator models, which drive it without knowing the
# gymnasium envs; the envs compose them (BiCAST/SharedControl-v1 runs an operator against the
# autonomy); the datasets record envs, the network learns from the datasets, the study runs it all;
# teleop puts a person into the study's trials (its page and sessions), under the command line.
LAYERS = (
    ("errors", "resources", "fileio", "smoothness"),
    ("ray_cluster",),
    ("phantom",),
    ("physics",),
    ("render",),
    ("control", "perception"),
    ("operators", "authority"),
    ("env",),
    ("datasets",),
    ("network",),
    ("study", "viz"),
    ("teleop",),
    ("cli",),
)


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _runtime_nodes(tree: ast.Module):
    """Every node of ``tree`` except those under an ``if TYPE_CHECKING:`` block."""
    stack = list(tree.body)
    while stack:
        node = stack.pop()
        if isinstance(node, ast.If) and ast.unparse(node.test) in (
            "TYPE_CHECKING",
            "typing.TYPE_CHECKING",
        ):
            stack.extend(node.orelse)
            continue
        yield node
        stack.extend(ast.iter_child_nodes(node))


def import_graph() -> nx.DiGraph:
    modules = {_module_name(p): p for p in PACKAGE.rglob("*.py")}
    graph = nx.DiGraph()
    for name, path in modules.items():
        graph.add_node(name)
        for node in _runtime_nodes(ast.parse(path.read_text(), filename=str(path))):
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                # ``from a.b import c``: the module a.b.c when it is one, else a.b.
                targets = [
                    f"{node.module}.{alias.name}"
                    if f"{node.module}.{alias.name}" in modules
                    else node.module
                    for alias in node.names
                ]
            else:
                continue
            for target in targets:
                parts = target.split(".")
                # The target and the packages above it (their __init__ runs first).
                for k in range(2, len(parts) + 1):
                    imported = ".".join(parts[:k])
                    ancestor_of_self = name == imported or name.startswith(imported + ".")
                    if imported in modules and not ancestor_of_self:
                        graph.add_edge(name, imported)
    return graph


def _layer(module: str) -> int | None:
    parts = module.split(".")
    if len(parts) < 2:
        return None  # bicast_sim/__init__.py: registers the envs by entry-point string only
    for rank, layer in enumerate(LAYERS):
        if parts[1] in layer:
            return rank
    return None


@pytest.fixture(scope="module")
def graph() -> nx.DiGraph:
    return import_graph()


def test_the_graph_sees_real_imports(graph):
    # A check that cannot fail is no check: the builder must find known edges, a function-level
    # one included (torch-free command modules import the network inside their handlers).
    assert graph.has_edge("bicast_sim.env.navigate", "bicast_sim.physics.twin")
    assert graph.has_edge("bicast_sim.cli.network", "bicast_sim.network.train")
    assert graph.has_edge("bicast_sim.env.navigate", "bicast_sim.physics")  # its __init__
    assert graph.number_of_nodes() > 80


def test_no_import_cycle(graph):
    cycles = list(nx.simple_cycles(graph))
    assert not cycles, "import cycles: " + "; ".join(" -> ".join(c) for c in cycles[:5])


def test_layers_go_one_way(graph):
    upward = [
        (a, b)
        for a, b in graph.edges
        if _layer(a) is not None and _layer(b) is not None and _layer(b) > _layer(a)
    ]
    assert not upward, "imports of a higher layer: " + ", ".join(f"{a} -> {b}" for a, b in upward)


def test_same_layer_packages_stay_apart(graph):
    crossing = [
        (a, b)
        for a, b in graph.edges
        if _layer(a) is not None
        and _layer(a) == _layer(b)
        and a.split(".")[1] != b.split(".")[1]
        and {a.split(".")[1], b.split(".")[1]} != {"errors", "resources"}
    ]
    assert not crossing, "imports across one layer: " + ", ".join(
        f"{a} -> {b}" for a, b in crossing
    )


def test_the_library_never_imports_the_command_line(graph):
    offenders = [
        a
        for a, b in graph.edges
        if b.startswith("bicast_sim.cli") and not a.startswith("bicast_sim.cli")
    ]
    assert not offenders, f"library modules importing bicast_sim.cli: {sorted(set(offenders))}"


def test_no_argparse_in_the_library():
    offenders = []
    for path in PACKAGE.rglob("*.py"):
        if "cli" in path.relative_to(PACKAGE).parts:
            continue
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            names = (
                [a.name for a in node.names]
                if isinstance(node, ast.Import)
                else [node.module]
                if isinstance(node, ast.ImportFrom)
                else []
            )
            if "argparse" in names:
                offenders.append(str(path.relative_to(PACKAGE)))
    assert not offenders, f"argparse outside bicast_sim.cli: {offenders}"


def test_every_package_has_a_layer():
    # A new package (or module at the top) must be placed in LAYERS, or its imports go unchecked.
    top = {
        p.stem
        for p in PACKAGE.iterdir()
        if not p.name.startswith("_") and (p.suffix == ".py" or (p / "__init__.py").is_file())
    }
    placed = {name for layer in LAYERS for name in layer}
    assert top <= placed, f"not in LAYERS: {sorted(top - placed)}"
