"""The package's import graph (issue 14): no circles, no private names across modules, and
layers that only point down.

The graph is read from the source with ``ast``: every ``import`` and ``from ... import``
anywhere in a module counts, including those inside functions, since a function-level import
is as real an edge as one at the top (it only hides it).
"""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "engine_model"

# Layers from the bottom up; a module may import from its own layer or any layer below.
# (description <- reader <- system <- physics <- solvers <- run <- analysis <- studies <-
# cli/viewer, issue 14). Modules are matched by their dotted name below engine_model, the
# longest prefix wins.
LAYERS = [
    ("base", ["errors", "atomic", "xmlsafe", "paths", "gears", "gear_fit", "version"]),
    # pure laws of arrays (numpy and numba twins); they know no System, so any layer may use them
    ("laws", ["physics", "physics.contact", "physics.tables", "physics.jit", "physics.journal"]),
    ("description", ["model", "tables", "attributes", "absorber", "journal_bearing", "scissor"]),
    ("reader", ["elements", "kinematics", "geometry", "mass_blocks", "loader", "spec", "table_sources", "spec_source", "remedy_reader"]),
    ("system", ["system", "runup"]),
    ("physics", ["physics.loads", "rhs", "compiled.layout", "compiled.pack", "compiled.dynamics",
                 "compiled.dop853", "compiled.events", "compiled.kernels"]),
    ("solvers", ["integrate", "compiled", "equilibrium", "journal_statics"]),
    ("run", ["run", "results", "results_v1", "run_assembly", "simulate", "export"]),
    ("analysis", ["rattle", "rattle_dense", "rattle_speed", "analytic", "modes", "orders",
                  "confidence", "plots", "impact_table", "streaming", "losses"]),
    ("studies", ["sweep", "study", "sweep_plots", "reference_engine", "countermeasures",
                 "countermeasure_study", "countermeasure_report", "benchmarks"]),
    ("interface", ["viewer", "cli", "__main__"]),
]


def module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def modules() -> dict[str, Path]:
    return {module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def resolve(current: str, is_package: bool, level: int, name: str | None) -> str:
    """The absolute dotted name (below engine_model) of a relative import."""
    base = current.split(".") if current else []
    if not is_package:
        base = base[:-1]
    if level > 1:
        base = base[: len(base) - (level - 1)]
    return ".".join(base + ([name] if name else []))


def imports(known: dict[str, Path]):
    """Yield (importer, imported module, names, line) for every import of a package module."""
    for mod, path in known.items():
        tree = ast.parse(path.read_text(), str(path))
        is_package = path.name == "__init__.py"
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                if node.level:
                    target = resolve(mod, is_package, node.level, node.module)
                elif node.module and node.module.split(".")[0] == "engine_model":
                    target = node.module.partition(".")[2]
                else:
                    continue
                names = [a.name for a in node.names]
                for name in names:  # `from . import sub` imports a submodule
                    sub = f"{target}.{name}" if target else name
                    if sub in known:
                        yield mod, sub, [], node.lineno
                rest = [n for n in names if (f"{target}.{n}" if target else n) not in known]
                if target in known and rest:     # `from . import sub` needs only sub
                    yield mod, target, rest, node.lineno
            elif isinstance(node, ast.Import):
                for alias in node.names:
                    if alias.name.split(".")[0] == "engine_model":
                        target = alias.name.partition(".")[2]
                        if target in known:
                            yield mod, target, [], node.lineno


def parent_packages(name: str) -> set[str]:
    parts = name.split(".")
    return {".".join(parts[:i]) for i in range(len(parts))}


def edges():
    """Import edges between distinct modules."""
    known = modules()
    for mod, target, names, line in imports(known):
        if target == mod:
            continue
        yield mod, target, names, line


def test_the_walker_sees_the_package():
    known = modules()
    assert "model" in known and "loader" in known
    found = {(a, b) for a, b, _, _ in edges()}
    assert ("loader", "model") in found  # the reader builds the description


def test_no_import_circles():
    """Every edge counts, a package's __init__ re-exporting its submodules included: a
    submodule that imports its own package's __init__ is a circle Python resolves only by
    the order of the imports."""
    graph: dict[str, set[str]] = {}
    for mod, target, _, _ in edges():
        graph.setdefault(mod, set()).add(target)
    cycles = find_cycles(graph)
    assert not cycles, "import circles: " + "; ".join(" -> ".join(c) for c in cycles)


def find_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Every strongly connected component with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []
    counter = [0]

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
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
                out.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_find_cycles_finds_a_planted_circle():
    assert find_cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert find_cycles({"a": {"b"}, "b": set()}) == []


def test_no_private_name_crosses_a_module():
    crossing = [f"engine_model/{mod.replace('.', '/')}: line {line} imports {n} from {target}"
                for mod, target, names, line in edges() for n in names
                if n.startswith("_") and not n.startswith("__")]
    crossing += private_attribute_uses()
    assert not crossing, "\n".join(crossing)


def private_attribute_uses() -> list[str]:
    """`module._name` where `module` is a package module imported by name."""
    known = modules()
    found = []
    for mod, path in known.items():
        tree = ast.parse(path.read_text(), str(path))
        aliases = {}
        is_package = path.name == "__init__.py"
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.level:
                target = resolve(mod, is_package, node.level, node.module)
                for a in node.names:
                    sub = f"{target}.{a.name}" if target else a.name
                    if sub in known:
                        aliases[a.asname or a.name] = sub
        for node in ast.walk(tree):
            if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
                    and node.value.id in aliases and node.attr.startswith("_")
                    and not node.attr.startswith("__")):
                found.append(f"engine_model/{mod.replace('.', '/')}: line {node.lineno} uses "
                             f"{aliases[node.value.id]}.{node.attr}")
    return found


def layer_of(mod: str) -> int | None:
    best, rank = -1, None
    for i, (_, prefixes) in enumerate(LAYERS):
        for p in prefixes:
            if (mod == p or mod.startswith(p + ".")) and len(p) > best:
                best, rank = len(p), i
    return rank


def test_every_module_has_a_layer():
    missing = [m for m in modules() if m and layer_of(m) is None]
    assert not missing, f"modules without a layer in LAYERS: {missing}"


def test_layers_only_point_down():
    upward = []
    for mod, target, _, line in edges():
        if not mod or not target or target.startswith(mod + ".") or mod.startswith(target + "."):
            continue
        a, b = layer_of(mod), layer_of(target)
        if a is not None and b is not None and b > a:
            upward.append(f"engine_model/{mod.replace('.', '/')}: line {line}: "
                          f"{LAYERS[a][0]} imports {target} ({LAYERS[b][0]})")
    assert not upward, "\n".join(upward)


@pytest.mark.parametrize("limit", [650])
def test_no_module_is_a_house_of_many_jobs(limit):
    """No file over about 600 lines (650 at most)."""
    long = {m: len(p.read_text().splitlines()) for m, p in modules().items()}
    over = {m: n for m, n in long.items() if n > limit}
    assert not over, f"modules over {limit} lines: {over}"
