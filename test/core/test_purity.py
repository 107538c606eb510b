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


def _module_name(path: Path) -> str:
    rel = path.relative_to(CORE.parent).with_suffix("")
    parts = list(rel.parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path, known: set) -> set:
    """Core modules imported at module level (``from a.b import c`` counts a.b and a.b.c)."""
    found = set()
    for node in ast.parse(path.read_text()).body:
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            found |= {node.module} | {f"{node.module}.{a.name}" for a in node.names}
    return {n for n in found if n in known}


def test_no_import_cycles():
    """The layers are a DAG: a depth-first search finds no cycle in module-level imports
    (a package importing its own submodules in ``__init__`` is not a cycle)."""
    paths = {_module_name(p): p for p in CORE.rglob("*.py")}
    graph = {m: {d for d in _imports(p, set(paths)) if d != m and not d.startswith(m + ".")}
             for m, p in paths.items()}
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
    assert cycles == []
