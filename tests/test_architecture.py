"""The package's layers: every import goes down, and no modules import each other in a cycle.

Layers, lowest first (README, "Where things live"; docs/architecture.md)::

    base (exceptions, constants, safety) < model < stability < io < design < viz < paper < cli

A module may import its own layer and the layers below it. The import graph is read from
the source with ``ast`` (every ``import``, also inside functions; imports under
``if TYPE_CHECKING:`` are annotations only and not followed). ``pingrasp/__init__.py`` is the
public facade: it imports from every layer it exports, so only the top layer (cli) may
import it.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import pingrasp

PACKAGE = Path(pingrasp.__file__).parent

#: Layer of each top-level name of the package (module or sub-package).
LAYERS: dict[str, int] = {
    "exceptions": 0,
    "constants": 0,
    "safety": 0,
    "model": 1,
    "stability": 2,
    "io": 3,
    "design": 4,
    "quality": 4,
    "sim": 4,  # the physics-engine check of an analysis (MuJoCo)
    "viz": 5,
    "paper": 6,
    "cli": 7,
    "__main__": 7,
    "": 7,  # the facade pingrasp/__init__.py
}


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(["pingrasp", *parts])


def _is_package(path: Path) -> bool:
    return path.name == "__init__.py"


MODULES: dict[str, Path] = {_module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def _type_checking_nodes(tree: ast.Module) -> set[int]:
    """ids of the nodes inside ``if TYPE_CHECKING:`` blocks."""
    out: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and ast.unparse(node.test) in (
            "TYPE_CHECKING",
            "typing.TYPE_CHECKING",
        ):
            for child in node.body:
                out.update(id(n) for n in ast.walk(child))
    return out


def _imports(name: str) -> set[str]:
    """The pingrasp modules that module ``name`` imports (packages as their __init__)."""
    path = MODULES[name]
    tree = ast.parse(path.read_text(encoding="utf-8"))
    skip = _type_checking_nodes(tree)
    package = name if _is_package(path) else name.rpartition(".")[0]
    out: set[str] = set()
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
            out.update(t for t in targets if t.split(".")[0] == "pingrasp")
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.split(".")[0] != "pingrasp":
                continue
            subs = [f"{target}.{a.name}" for a in node.names]
            found = [s for s in subs if s in MODULES]
            out.update(found)
            if len(found) < len(subs):
                out.add(target)
    return {m for m in out if m != name}


GRAPH: dict[str, set[str]] = {m: _imports(m) for m in MODULES}


def _layer(module: str) -> int:
    top = module.split(".")[1] if "." in module else ""
    return LAYERS[top]


def test_every_module_has_a_layer() -> None:
    assert len(MODULES) >= 40
    for module in MODULES:
        top = module.split(".")[1] if "." in module else ""
        assert top in LAYERS, f"{module}: add its sub-package to LAYERS"


def test_the_graph_is_read() -> None:
    # the reader sees relative, absolute, nested and lazy imports
    assert "pingrasp.model.grasp" in GRAPH["pingrasp.model.authoring"]
    assert "pingrasp.exceptions" in GRAPH["pingrasp.model.hand"]
    assert "pingrasp.stability" in GRAPH["pingrasp.cli.common"]
    assert "pingrasp.cli.hands" in GRAPH["pingrasp.cli"]  # inside a function
    assert "pingrasp.model.hand" not in GRAPH["pingrasp.model.ik"]  # TYPE_CHECKING only


@pytest.mark.parametrize("module", sorted(MODULES))
def test_imports_only_go_down(module: str) -> None:
    upward = sorted(m for m in GRAPH[module] if _layer(m) > _layer(module))
    assert upward == [], f"{module} (layer {_layer(module)}) imports a higher layer: {upward}"


def test_no_import_cycles() -> None:
    state: dict[str, int] = {}  # 1: on the stack, 2: done
    stack: list[str] = []
    cycles: list[list[str]] = []

    def visit(m: str) -> None:
        state[m] = 1
        stack.append(m)
        for n in sorted(GRAPH[m]):
            if n.startswith("pingrasp") and n not in MODULES:
                continue
            # a package's __init__ importing its own submodules is the package, not a cycle
            if state.get(n) == 1:
                cycles.append([*stack[stack.index(n) :], n])
            elif n not in state:
                visit(n)
        stack.pop()
        state[m] = 2

    for m in sorted(GRAPH):
        if m not in state:
            visit(m)
    # the facade and the sub-packages' __init__ re-export their modules: an edge from a
    # module back to its own package's __init__ would be a cycle, and is reported
    assert cycles == [], f"import cycles: {cycles}"
