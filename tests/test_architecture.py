"""The package's layers import downwards only, and no module imports itself in a cycle.

Layers, bottom to top (docs/ARCHITECTURE.md): the base modules; ``road``; ``vehicle``; ``sensing`` and ``learning``;
``controllers``; ``sim`` and the dm_control ``tasks`` (``neurodob.tasks``); ``experiments``; ``commands`` and ``cli``;
and on top ``api``, the package itself (``neurodob/__init__.py``: the flat public API, which re-exports names from
every layer). A module may import its own layer and the layers below it, never one above. Every import counts,
including the ones inside functions (they are how heavy modules load on demand, not a licence to import upwards).
``from neurodob import interfaces`` imports the submodule, not the API; the package's ``__version__`` is a
constant, which any layer may read.
"""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
LAYERS = {
    "base": 0, "road": 1, "vehicle": 2, "sensing": 3, "learning": 3, "controllers": 4, "sim": 5, "tasks": 5,
    "experiments": 6, "commands": 7, "cli": 7, "api": 8,
}
BASE_MODULES = {"errors", "config", "seeding", "signals", "io", "interfaces", "plugins", "gl"}
CONSTANTS = {"neurodob.__version__"}   # names of the package that are constants, not the API


def _layer_of(module: str) -> str:
    parts = module.split(".")
    assert parts[0] == "neurodob", module
    if len(parts) == 1 or parts[1] == "__init__":
        return "api"
    if parts[1] in BASE_MODULES:
        return "base"
    return parts[1]


def _modules():
    for path in sorted((ROOT / "neurodob").rglob("*.py")):
        rel = path.relative_to(ROOT).with_suffix("")
        name = ".".join(rel.parts)
        yield (name[: -len(".__init__")] if name.endswith(".__init__") else name), path


def _imports(path: Path, module: str) -> set[str]:
    tree = ast.parse(path.read_text(), str(path))
    package = module if path.name == "__init__.py" else module.rsplit(".", 1)[0]
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target != "neurodob":  # `from neurodob import x` counts as importing neurodob.x (the API or a submodule)
                found.add(target)
            found.update(f"{target}.{a.name}" for a in node.names)  # `from pkg import submodule`
    return {m for m in found if m.split(".")[0] == "neurodob" and m not in CONSTANTS}


MODULES = dict(_modules())


def _resolve(name: str) -> str | None:
    """The project module ``name`` refers to (an attribute import resolves to its module)."""
    while name and name not in MODULES:
        name = name.rpartition(".")[0]
    return name or None


GRAPH = {m: {r for r in map(_resolve, _imports(p, m)) if r and r != m} for m, p in MODULES.items()}


def test_every_layer_is_known():
    assert {_layer_of(m) for m in MODULES} <= set(LAYERS)


@pytest.mark.parametrize("module", sorted(MODULES))
def test_no_upward_import(module):
    here = LAYERS[_layer_of(module)]
    upward = sorted(t for t in GRAPH[module] if LAYERS[_layer_of(t)] > here)
    assert not upward, f"{module} (layer {_layer_of(module)}) imports upwards: {upward}"


def test_no_import_cycles():
    """Depth-first search over the module graph (package __init__ re-exports included)."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(m):
        state[m] = 1
        stack.append(m)
        for t in sorted(GRAPH[m]):
            # a package importing its own submodules is how re-exports work, not a cycle
            if t.startswith(m + ".") and Path(MODULES[m]).name == "__init__.py":
                continue
            if state.get(t) == 1:
                cycle = stack[stack.index(t):] + [t]
                pytest.fail("import cycle: " + " -> ".join(cycle))
            if t not in state:
                visit(t)
        stack.pop()
        state[m] = 2

    for m in sorted(GRAPH):
        if m not in state:
            visit(m)


def test_the_checker_sees_an_upward_import(tmp_path):
    """The walk above finds function-level and ``from x import y`` imports (so the tests can fail)."""
    src = tmp_path / "m.py"
    src.write_text("def f():\n    from neurodob.experiments import sweep\n    import neurodob.cli\n")
    found = {_resolve(n) for n in _imports(src, "neurodob.vehicle.m")}
    assert {"neurodob.experiments.sweep", "neurodob.cli"} <= found


def test_the_api_is_the_top_layer(tmp_path):
    """The package ``__init__`` (the flat API) may import every layer; a module that takes a name from the API
    (``from neurodob import rollout``) imports upwards, one that takes a submodule or ``__version__`` does not."""
    assert _layer_of("neurodob") == "api" and LAYERS["api"] == max(LAYERS.values())
    src = tmp_path / "m.py"
    src.write_text("from neurodob import rollout\nfrom neurodob import interfaces, __version__\n")
    found = {_resolve(n) for n in _imports(src, "neurodob.sim.m")}
    assert found == {"neurodob", "neurodob.interfaces"}
