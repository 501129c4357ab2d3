"""Import rules of clipnav, checked over the source (no imports run).

- no import circles among modules of sim/, navigator/ and tools/ (every import counts,
  also those inside functions and under TYPE_CHECKING), nor among the folders of tools/
  (cli, episodes, evaluation, results, viz, perf: each folder only imports those below);
- sim/ imports neither navigator/ nor tools/; navigator/ does not import tools/;
- navigator/ in layers, each importing only the layers below it: base.py (the navigator
  protocol), instructions/ and scorers/ (none of these imports another) | mapping/ |
  policies/ | spec.py (so mapping/ never imports policies/: policies over mapping);
- only tools/viz/ imports rerun; only tools/evaluation/backends/ray.py imports ray; only
  sim/gym_env.py imports gymnasium (the optional ``gym`` extra).

Prints the module graph's size and any violation; exits 1 on a violation.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import networkx as nx

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("sim", "navigator", "tools")
NAVIGATOR_LAYERS: tuple[tuple[str, ...], ...] = (
    ("base", "instructions", "scorers"),
    ("mapping",),
    ("policies",),
    ("spec",),
)
"""navigator/'s parts, lowest first: a part imports only parts of lower layers (and itself)."""


def module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def folder(module: str) -> str:
    """``tools.evaluation.backends.local`` -> ``tools.evaluation``; other packages whole."""
    parts = module.split(".")
    return ".".join(parts[:2]) if parts[0] == "tools" and len(parts) >= 2 else parts[0]


def navigator_layer(module: str) -> tuple[str, int] | None:
    """``navigator.mapping.planning`` -> ``("mapping", 1)``; None outside navigator's parts."""
    parts = module.split(".")
    if parts[0] != "navigator" or len(parts) < 2:
        return None
    for rank, layer in enumerate(NAVIGATOR_LAYERS):
        if parts[1] in layer:
            return parts[1], rank
    return None


def _local(name: str) -> str:
    """``clipnav.sim.env`` -> ``sim.env``: the installed import name of a folder's module."""
    return name.removeprefix("clipnav.")


def imports(path: Path) -> list[str]:
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out += [_local(a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.append(_local(node.module))
            out += [f"{_local(node.module)}.{a.name}" for a in node.names]
    return out


def main() -> int:
    files = [p for pkg in PACKAGES for p in sorted((ROOT / pkg).rglob("*.py"))]
    modules = {module_name(p): p for p in files}
    graph = nx.DiGraph()
    problems = []
    for name, path in modules.items():
        graph.add_node(name)
        for target in imports(path):
            top = target.split(".")[0]
            if top == "rerun" and not name.startswith("tools.viz"):
                problems.append(f"{name} imports rerun (only tools/viz/ may)")
            if top == "ray" and name != "tools.evaluation.backends.ray":
                problems.append(f"{name} imports ray (only tools/evaluation/backends/ray.py may)")
            if top == "gymnasium" and name != "sim.gym_env":
                problems.append(f"{name} imports gymnasium (only sim/gym_env.py may)")
            if target in modules and target != name:
                graph.add_edge(name, target)
    for a, b in graph.edges:
        if a.startswith("sim") and b.split(".")[0] in ("navigator", "tools"):
            problems.append(f"{a} imports {b} (sim/ imports neither navigator/ nor tools/)")
        if a.startswith("navigator") and b.startswith("tools"):
            problems.append(f"{a} imports {b} (navigator/ does not import tools/)")
        la, lb = navigator_layer(a), navigator_layer(b)
        if la and lb and la[0] != lb[0] and la[1] <= lb[1]:
            problems.append(
                f"{a} imports {b} (navigator/ {la[0]} may import only lower layers of "
                f"{NAVIGATOR_LAYERS})"
            )
    # a package's __init__ importing its submodules is not a circle of concepts
    plain = graph.subgraph(n for n in graph if modules[n].name != "__init__.py")
    cycles = [sorted(c) for c in nx.strongly_connected_components(plain) if len(c) > 1]
    problems += [f"import circle: {' <-> '.join(c)}" for c in cycles]
    folders = nx.DiGraph()
    for a, b in graph.edges:
        fa, fb = folder(a), folder(b)
        if fa != fb and fa.startswith("tools.") and fb.startswith("tools."):
            folders.add_edge(fa, fb)
    for c in nx.strongly_connected_components(folders):
        if len(c) > 1:
            problems.append(f"folder import circle: {' <-> '.join(sorted(c))}")
    print(f"{graph.number_of_nodes()} modules, {graph.number_of_edges()} imports between them")
    for p in problems:
        print(p)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
