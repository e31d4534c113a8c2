"""modarm's layers, read from the source (every ``import``, also inside functions, and every
``importlib.import_module("...")`` of a literal name): no module imports one above it.

The layers, bottom to top, and why each sits where it does, are docs/DESIGN.md's "Layers".
A module belongs to the layer of its longest prefix in :data:`LAYER_OF`; the command
modules (``*.commands``, ``faults.traj_commands``), the command line's own modules and the
claim runner sit on top, with the command line. ``modarm/__init__.py`` is the public API
(lazy): its module-level imports must be foundation only, so that ``import modarm`` stays
light; what it loads on first use is the API layer.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "modarm"

#: bottom to top; a module may import its own layer and the layers below
LAYERS = ("foundation", "geometry", "kinematics", "modules", "task", "export", "faults",
          "assembly", "design", "robot", "library", "api", "cli")

#: module name prefix -> layer (the longest prefix decides)
LAYER_OF = {
    "modarm.errors": "foundation", "modarm._version": "foundation",
    "modarm.limits": "foundation", "modarm._io": "foundation", "modarm._signals": "foundation",
    "modarm.data": "foundation", "modarm.claim": "foundation", "modarm._jit": "foundation",
    # the execution layer every parallel part uses; it imports only the foundation
    "modarm.scale.executor": "foundation",
    "modarm.geometry": "geometry",
    "modarm.kinematics": "kinematics",
    "modarm.modules": "modules",
    "modarm.export": "export",
    "modarm.faults": "faults",
    "modarm.task": "task",
    "modarm.assembly": "assembly",
    "modarm.design": "design",
    "modarm.robot": "robot",
    "modarm.render": "library", "modarm.scale": "library", "modarm.view": "library",
    # the CoBRA work (branch cobra): timed trajectories plan through the design search's
    # postures, and the CoBRA export writes them (it imports task, modules and motion)
    "modarm.motion": "library", "modarm.export.cobra": "library",
    "modarm.api": "api", "modarm": "api",
    "modarm.cli": "cli", "modarm.cli_inputs": "cli", "modarm.reproduce": "cli",
    "modarm.__main__": "cli",
}

#: the upward imports allowed, each with its reason: (importer, imported) -> why
ALLOWED = {
    ("modarm.design", "modarm.api"):
        "the package modarm.design is callable as the API function modarm.design (the two "
        "names coincide; its __call__ forwards to modarm.api.design)",
}

#: module-name endings that make a module part of the command line
COMMAND_SUFFIXES = (".commands", ".traj_commands")


def layer(module: str) -> str:
    """The layer of a module name (see the module docstring)."""
    if module.endswith(COMMAND_SUFFIXES):
        return "cli"
    parts = module.split(".")
    for k in range(len(parts), 0, -1):
        prefix = ".".join(parts[:k])
        if prefix in LAYER_OF:
            return LAYER_OF[prefix]
    raise KeyError(f"{module}: no layer (add it to LAYER_OF)")


def module_sources(root: Path = SRC) -> dict[str, str]:
    """``{module name: source}`` of every .py file under ``root`` (a package ``modarm``)."""
    out = {}
    for f in sorted(root.rglob("*.py")):
        rel = f.relative_to(root.parent).with_suffix("")
        name = ".".join(rel.parts)
        out[name.removesuffix(".__init__")] = f.read_text(encoding="utf-8")
    return out


def imports(source: str, module: str, known=()) -> list[tuple[int, str, bool]]:
    """``(line, imported module, at module level)`` for every import of a ``modarm`` module:
    statements anywhere (relative ones resolved) and ``importlib.import_module`` of a
    literal. ``from P import name`` imports module ``P.name`` when that is one of the
    ``known`` modules, else ``P``."""
    tree = ast.parse(source)
    package = module if module.count(".") == 0 else module.rsplit(".", 1)[0]
    top_level = {id(n) for n in tree.body}
    found = []
    for node in ast.walk(tree):
        names = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                pkg = package.split(".")
                base = ".".join(pkg[: len(pkg) - node.level + 1] + ([base] if base else []))
            names = [f"{base}.{a.name}" if f"{base}.{a.name}" in known else base
                     for a in node.names]
        elif (isinstance(node, ast.Call) and getattr(node.func, "attr", "") == "import_module"
              and node.args and isinstance(node.args[0], ast.Constant)
              and isinstance(node.args[0].value, str)):
            names = [node.args[0].value]
        for name in dict.fromkeys(names):
            if name == "modarm" or name.startswith("modarm."):
                found.append((node.lineno, name, id(node) in top_level))
    return found


def violations(sources: dict[str, str]) -> list[str]:
    """Every import of a higher layer, as ``module:line imports name (layer a < layer b)``."""
    rank = {name: i for i, name in enumerate(LAYERS)}
    bad = []
    for module, src in sources.items():
        own = layer(module)
        for line, name, at_top in imports(src, module, sources):
            target = layer(name)
            if module == "modarm" and at_top and target != "foundation":
                bad.append(f"{module}:{line} imports {name} at import time ({target}): "
                           "`import modarm` must stay light")
            elif rank[target] > rank[own] and (module, name) not in ALLOWED:
                bad.append(f"{module}:{line} imports {name} ({own} < {target})")
    return bad


def test_layers_are_complete():
    """Every module of modarm has a layer."""
    for name in module_sources():
        assert layer(name) in LAYERS


def test_no_module_imports_a_higher_layer():
    assert violations(module_sources()) == []


@pytest.mark.parametrize(("module", "code", "why"), [
    ("modarm.kinematics.fk", "from modarm.task import Task\n", "kinematics < task"),
    ("modarm.faults.rod", "def f():\n    from modarm.design import search\n",
     "faults < design"),
    ("modarm.export.results", "from ..assembly import Assembly\n", "export < assembly"),
    ("modarm.scale.executor", "import importlib\nimportlib.import_module('modarm.task')\n",
     "foundation < task"),
    ("modarm.design.search", "from modarm.design.commands import run\n", "design < cli"),
    ("modarm", "from modarm.api import design\n", "eager API import"),
])
def test_the_test_finds_an_upward_import(module, code, why):
    """Add one upward import to a real module: the check names it, and only it."""
    sources = module_sources()
    sources[module] = sources[module] + "\n" + code
    found = violations(sources)
    assert len(found) == 1 and found[0].startswith(module + ":"), (why, found)


def test_the_test_allows_a_downward_import():
    sources = module_sources()
    sources["modarm.render.robot"] += "\ndef f():\n    from modarm.kinematics import fk\n"
    sources["modarm.design.search"] += "\nfrom . import moves\n"
    assert violations(sources) == violations(module_sources())


def test_annealing_knows_nothing_of_robots():
    """The generic annealer imports no modarm module at all (STYLE.md principle 7)."""
    sources = module_sources()
    assert imports(sources["modarm.design.annealing"], "modarm.design.annealing") == []


def test_kinematics_knows_nothing_of_tasks():
    sources = module_sources()
    for name, src in sources.items():
        if layer(name) == "kinematics":
            assert all(layer(t) in ("foundation", "geometry", "kinematics")
                       for _, t, _ in imports(src, name)), name
