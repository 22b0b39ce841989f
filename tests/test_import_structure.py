"""The import structure, read from the source: no private module crosses packages, no cycle.

A leading underscore means "this package only" (``romanesco.search._kernel``
is the search's own); what another package needs is re-exported under a
public name. The modules at the root of ``romanesco`` (``romanesco._atomic``)
are the bottom every subpackage shares. Cycles are looked for among the
imports that run when a module is imported (at its top level, outside
``if TYPE_CHECKING:``), at the level of modules and of subpackages.
"""

from __future__ import annotations

import ast
from collections.abc import Iterator
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
# Source folder -> the package it is installed as.
SOURCES = {
    ROOT / "src" / "romanesco": "romanesco",
    ROOT / "exporters": "romanesco.exporters",
    ROOT / "verify": "romanesco.verify",
}


def _modules() -> dict[str, tuple[Path, bool]]:
    """Module name -> (file, whether it is a package's ``__init__``)."""
    found = {}
    for base, package in SOURCES.items():
        for path in sorted(base.rglob("*.py")):
            parts = list(path.relative_to(base).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            found[".".join([package, *parts])] = (path, path.name == "__init__.py")
    return found


MODULES = _modules()


def _is_type_checking(node: ast.If) -> bool:
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _imports(name: str, *, top_level_only: bool) -> Iterator[tuple[str, int]]:
    """``(imported module, line)`` for every romanesco import of module ``name``."""
    path, is_package = MODULES[name]
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = name if is_package else name.rpartition(".")[0]

    def walk(body: list[ast.stmt]) -> Iterator[ast.stmt]:
        for node in body:
            yield node
            if isinstance(node, ast.If) and not _is_type_checking(node):
                yield from walk(node.body)
                yield from walk(node.orelse)
            elif isinstance(node, ast.Try):
                yield from walk(node.body)

    nodes = walk(tree.body) if top_level_only else ast.walk(tree)
    for node in nodes:
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name, node.lineno
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                parts = package.split(".")
                parts = parts[: len(parts) - node.level + 1]
                module = ".".join(parts + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            for alias in node.names:
                # ``from package import module`` imports the module itself.
                submodule = f"{module}.{alias.name}"
                if submodule in MODULES:
                    yield submodule, node.lineno
                elif alias.name.startswith("_") and not alias.name.startswith("__"):
                    yield f"{module}.{alias.name}", node.lineno
                else:
                    yield module, node.lineno


def _private_owner(module: str) -> str | None:
    """The package a private module (or name) belongs to, None for a public one."""
    parts = module.split(".")
    for i, part in enumerate(parts):
        if part.startswith("_") and not part.startswith("__"):
            return ".".join(parts[:i])
    return None


def _crossings() -> list[str]:
    found = []
    for name in MODULES:
        for module, line in _imports(name, top_level_only=False):
            owner = _private_owner(module)
            if not module.startswith("romanesco") or owner is None:
                continue
            if name != owner and not name.startswith(owner + "."):
                found.append(f"{name}:{line} imports {module}, private to {owner}")
    return found


def test_no_module_imports_a_private_module_of_another_package() -> None:
    assert _crossings() == []


def _graph(level: int | None) -> dict[str, set[str]]:
    """Import-time edges between modules (``level=None``) or subpackages (``romanesco.X``)."""

    def node(module: str) -> str:
        return module if level is None else ".".join(module.split(".")[:level])

    edges: dict[str, set[str]] = {}
    for name in MODULES:
        for module, _ in _imports(name, top_level_only=True):
            # The module an import runs: the named one, else the package holding the name.
            while module not in MODULES and "." in module:
                module = module.rpartition(".")[0]
            if module in MODULES and node(module) != node(name):
                edges.setdefault(node(name), set()).add(node(module))
    return edges


def _cycle(edges: dict[str, set[str]]) -> list[str] | None:
    """One cycle of the graph (a path that returns to its start), or None."""
    state: dict[str, int] = {}
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        path.append(node)
        for target in sorted(edges.get(node, ())):
            if state.get(target) == 1:
                return [*path[path.index(target) :], target]
            if target not in state and (found := visit(target)) is not None:
                return found
        state[node] = 2
        path.pop()
        return None

    for start in sorted(edges):
        if start not in state and (found := visit(start)) is not None:
            return found
    return None


def _is_ancestor_edge(a: str, b: str) -> bool:
    # Importing romanesco.x.y runs romanesco.x first: a package and its own
    # modules import each other by construction, which is no cycle of design.
    return a.startswith(b + ".") or b.startswith(a + ".")


@pytest.mark.parametrize("level", [None, 2], ids=["modules", "subpackages"])
def test_no_import_cycle(level: int | None) -> None:
    edges = {
        a: {b for b in targets if not _is_ancestor_edge(a, b)}
        for a, targets in _graph(level).items()
    }
    assert _cycle(edges) is None


def test_the_scan_finds_a_crossing_and_a_cycle() -> None:
    # The checks above can fail: a private crossing and a two-module cycle are found.
    assert _private_owner("romanesco.search._kernel") == "romanesco.search"
    assert _private_owner("romanesco.search.rules") is None
    assert _cycle({"a": {"b"}, "b": {"a"}}) == ["a", "b", "a"]
    assert _cycle({"a": {"b"}, "b": set()}) is None
