"""The examples in the package's docstrings run and print what they show."""

from __future__ import annotations

import doctest
from types import ModuleType

import pytest

import romanesco.tree
from romanesco.tree import _broccoli, _json, _nodes


@pytest.mark.parametrize("module", [romanesco.tree, _nodes, _json, _broccoli])
def test_examples(module: ModuleType) -> None:
    failed, attempted = doctest.testmod(module, optionflags=doctest.ELLIPSIS)
    assert attempted > 0
    assert failed == 0
