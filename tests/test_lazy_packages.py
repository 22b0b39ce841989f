"""The packages that import their names when asked: the three lists of each name agree.

``romanesco.search`` and ``romanesco.discretise`` list every public name
three times: in ``__all__``, in the ``TYPE_CHECKING`` imports that type
checkers and editors read, and in ``_WHERE``, which the package imports it
from at run time (``romanesco._lazy_names``). A name added to one list and
not the others would type-check and fail at run time, or the other way round.
"""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

import pytest

PACKAGES = ("romanesco.search", "romanesco.discretise")


def _type_checking_imports(package: str) -> dict[str, str]:
    """name -> module (relative to the package where it is one of its own) of the block."""
    module = importlib.import_module(package)
    tree = ast.parse(Path(str(module.__file__)).read_text())
    found: dict[str, str] = {}
    for node in tree.body:
        if not (isinstance(node, ast.If) and ast.unparse(node.test) == "TYPE_CHECKING"):
            continue
        for statement in node.body:
            assert isinstance(statement, ast.ImportFrom), ast.unparse(statement)
            source = str(statement.module)
            if source.startswith(f"{package}._"):
                source = source[len(package) + 1 :]
            for alias in statement.names:
                assert alias.asname is None, ast.unparse(statement)
                found[alias.name] = source
    return found


@pytest.mark.parametrize("package", PACKAGES)
def test_all_type_checking_and_where_list_the_same_names(package: str) -> None:
    module = importlib.import_module(package)
    where = module._WHERE
    assert _type_checking_imports(package) == where
    assert sorted(module.__all__) == sorted(where)
    assert set(dir(module)) >= set(where)


@pytest.mark.parametrize("package", PACKAGES)
def test_every_name_is_the_object_its_module_defines(package: str) -> None:
    module = importlib.import_module(package)
    for name, source in module._WHERE.items():
        full = f"{package}.{source}" if source.startswith("_") else source
        assert getattr(module, name) is getattr(importlib.import_module(full), name), name
    with pytest.raises(AttributeError, match="no attribute 'not_a_name'"):
        module.not_a_name  # noqa: B018
