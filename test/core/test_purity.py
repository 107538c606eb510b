"""mdslip_core is the pure numpy/scipy layer: outside ``mdslip_core.cli`` no module loads
matplotlib, tqdm or rclpy, and none imports argparse (scipy itself imports argparse, so
that one is checked in the source, not in sys.modules)."""
import ast
import json
import pkgutil
import subprocess
import sys
from pathlib import Path

import mdslip_core

CORE = Path(mdslip_core.__file__).parent
FORBIDDEN = ("matplotlib", "tqdm", "rclpy")


def core_modules() -> list[str]:
    names = [m.name for m in pkgutil.walk_packages([str(CORE)], "mdslip_core.")]
    return ["mdslip_core"] + [n for n in names if not n.startswith("mdslip_core.cli")]


def test_core_modules_load_no_plotting_progress_or_ros():
    """Import every core module in a fresh interpreter; list what got loaded."""
    mods = core_modules()
    assert len(mods) > 20 and "mdslip_core.analysis.deadbeat" in mods
    code = ("import importlib, json, sys\n"
            f"for m in {mods!r}: importlib.import_module(m)\n"
            f"print(json.dumps(sorted({{n.split('.')[0] for n in sys.modules}} & "
            f"set({list(FORBIDDEN)!r}))))")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=300)
    assert run.returncode == 0, f"importing the core modules failed:\n{run.stderr[-3000:]}"
    assert json.loads(run.stdout.strip().splitlines()[-1]) == []


def test_no_core_module_outside_cli_imports_argparse():
    offenders = []
    for path in CORE.rglob("*.py"):
        if (CORE / "cli") in path.parents:
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import) else
                     [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
            if any(n.split(".")[0] in ("argparse", *FORBIDDEN) for n in names):
                offenders.append(str(path.relative_to(CORE)))
    assert offenders == []


def test_cli_is_where_plotting_lives():
    """The check above can fail: the CLI does import matplotlib and argparse."""
    text = "".join(p.read_text() for p in (CORE / "cli").rglob("*.py"))
    assert "import argparse" in text and "matplotlib" in text


ROS = CORE.parent / "mdslip_ros"
#: the declared layer order, bottom up: a module may import its own layer or a lower one.
#: Terrain sits below the models (a model's flight phase evaluates terrain heights, its
#: default ground is ``FLAT``) and above the engine (terrain/encode.py packs a terrain
#: object into the engine's ``(kind, params)`` numbers).  The package face
#: ``mdslip_core`` re-exports models and terrains, so it sits with the analysis.
LAYERS = (
    ("mdslip_core.state", "mdslip_core.limits", "mdslip_core.validate", "mdslip_core.units"),
    ("mdslip_core.engine",),
    ("mdslip_core.terrain",),
    ("mdslip_core.models",),
    ("mdslip_core.analysis", "mdslip_core.batch", "mdslip_core.plant", "mdslip_core"),
    ("mdslip_core.campaigns",),
    ("mdslip_core.cli",),
    ("mdslip_ros",),
)


def layer(module: str) -> int:
    """Index in :data:`LAYERS` of the longest declared prefix of ``module``."""
    best, rank = -1, None
    for i, names in enumerate(LAYERS):
        for n in names:
            if (module == n or module.startswith(n + ".")) and len(n) > best:
                best, rank = len(n), i
    assert rank is not None, f"{module} is in no declared layer"
    return rank


def _module_name(path: Path) -> str:
    rel = path.relative_to(CORE.parent).with_suffix("")
    parts = list(rel.parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path, known: set) -> set:
    """Our modules imported anywhere in ``path`` (module level, inside functions, in
    ``try`` blocks; relative imports resolved).  ``from a.b import c`` counts ``a.b.c``
    if that is a module, else ``a.b``; ``from . import c`` of a module's own package
    counts only ``pkg.c`` (the package face runs first anyway, it is not an arrow)."""
    me = _module_name(path)
    package = me if path.name == "__init__.py" else me.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")
                parts = parts[:len(parts) - (node.level - 1)]
                base = ".".join(parts + ([node.module] if node.module else []))
            subs = {f"{base}.{a.name}" for a in node.names} & known
            named = len(subs) < len(node.names)  # some names are not modules
            own = me == base or me.startswith(base + ".")
            found |= subs | ({base} if named or not own and node.module else set())
    return {n for n in found if n in known}


def import_graph() -> dict:
    """{module: modules it imports} over mdslip_core and mdslip_ros, imports at any depth
    (a package importing its own submodules in ``__init__`` is not an arrow)."""
    paths = {_module_name(p): p for root in (CORE, ROS) for p in root.rglob("*.py")}
    return {m: {d for d in _imports(p, set(paths)) if d != m and not d.startswith(m + ".")}
            for m, p in paths.items()}


def find_cycles(graph: dict) -> list:
    """Every back edge of a depth-first search, as the cycle it closes."""
    state, cycles = {}, []

    def visit(m, stack):
        state[m] = "open"
        for d in sorted(graph[m]):
            if state.get(d) == "open":
                cycles.append(stack[stack.index(d):] + [d])
            elif d not in state:
                visit(d, stack + [d])
        state[m] = "done"

    for m in sorted(graph):
        if m not in state:
            visit(m, [m])
    return cycles


def test_no_import_cycles():
    """The modules are a DAG, counting function-level imports (which hid two cycles from
    the module-level check this test used to be: ``models.hopper`` -> ``engine.api`` ->
    ``models.mdslip`` -> ``models.hopper``, and ``mdslip_ros.paramfile`` -> every node ->
    ``entry`` -> ``paramfile``)."""
    assert find_cycles(import_graph()) == []


def test_no_module_imports_a_higher_layer():
    """Every import points down (or sideways) in :data:`LAYERS`: the engine knows numbers
    and kernels, not models or terrain classes; the core never imports mdslip_ros."""
    up = sorted(f"{m} (layer {layer(m)}) -> {d} (layer {layer(d)})"
                for m, deps in import_graph().items() for d in deps if layer(d) > layer(m))
    assert up == []


def test_the_graph_checks_can_fail():
    """The checks above see a function-level import, a relative one and a cycle."""
    graph = import_graph()
    assert "mdslip_core.engine.terrain" in graph["mdslip_core.engine.hopper"]  # relative
    assert "mdslip_core.campaigns.family" in graph["mdslip_core.cli.commands.campaigns"]
    assert find_cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == [["a", "b", "c", "a"]]
    assert layer("mdslip_core.engine.api") < layer("mdslip_core.models.hopper")
