"""The examples in the property-check docstrings run and print what they show."""

from __future__ import annotations

import doctest
from types import ModuleType

import pytest

from romanesco.verify import property as property_module


@pytest.mark.parametrize("module", [property_module])
def test_examples(module: ModuleType) -> None:
    failed, attempted = doctest.testmod(module)
    assert attempted > 0
    assert failed == 0
