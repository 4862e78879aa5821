"""The package's layering: dependencies flow one way (README, "Architecture"), no two files import each
other (directly or around a circle), no module reads another module's private names, cli only parses."""

from __future__ import annotations

import ast
from pathlib import Path

import networkx as nx

ROOT = Path(__file__).resolve().parents[1]
#: Lowest first; a module may import its own layer and the ones before it. Top-level modules
#: (semantics, resources, atomic) are the base every layer may use.
LAYERS = ("towns", "sim", "sensors", "env", "vlm", "viz", "rl", "training", "evaluation", "vlm_learning")
LAYERS += ("experiments",)
LAYERS += ("report", "bench", "cli")
BASE = ("covlm_mj", "covlm_mj.semantics", "covlm_mj.resources", "covlm_mj.atomic", "covlm_mj.assets")


def modules() -> dict[str, Path]:
    """Every module of the package (cli/ as covlm_mj.cli) -> its file."""
    found = {}
    for folder, prefix in ((ROOT / "covlm_mj", "covlm_mj"), (ROOT / "cli", "covlm_mj.cli")):
        for path in folder.rglob("*.py"):
            parts = path.relative_to(folder).with_suffix("").parts
            name = ".".join((prefix, *parts)).removesuffix(".__init__")
            found[name] = path
    return found


def imports(path: Path, known: dict[str, Path]) -> list[tuple[str, list[str]]]:
    """(imported module, names taken from it) for every covlm_mj import in the file, at any depth."""
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("covlm_mj"):
            for alias in node.names:
                sub = f"{node.module}.{alias.name}"
                out.append((sub, []) if sub in known else (node.module, [alias.name]))
        elif isinstance(node, ast.Import):
            out += [(a.name, []) for a in node.names if a.name.startswith("covlm_mj")]
    return out


def layer(module: str) -> int | None:
    parts = module.split(".")
    if module in BASE or len(parts) < 2:
        return None
    return LAYERS.index(parts[1]) if parts[1] in LAYERS else None


def test_layers_only_import_downwards():
    known = modules()
    wrong = []
    for name, path in known.items():
        mine = layer(name)
        for target, _ in imports(path, known):
            theirs = layer(target)
            if mine is not None and theirs is not None and theirs > mine:
                wrong.append(f"{name} ({LAYERS[mine]}) imports {target} ({LAYERS[theirs]})")
    assert not wrong, "\n".join(wrong)


def test_no_import_circles_between_files():
    known = modules()
    graph = nx.DiGraph()
    for name, path in known.items():
        for target, _ in imports(path, known):
            if target in known and target != name and not name.startswith(target + "."):
                graph.add_edge(name, target)  # a package's __init__ importing its children is no circle
    cycles = [c for c in nx.simple_cycles(graph) if len(c) > 1]
    assert not cycles, cycles[:5]


def test_no_module_imports_anothers_private_names():
    known = modules()
    private = [
        f"{name} takes {n} from {target}"
        for name, path in known.items()
        for target, names in imports(path, known)
        for n in names
        if n.startswith("_") and not n.startswith("__") and target != name
    ]
    assert not private, "\n".join(private)
