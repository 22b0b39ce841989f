"""The examples in the trace, replay and self-check docstrings run and print what they show."""

from __future__ import annotations

import doctest
from types import ModuleType

import pytest

from romanesco.verify import replay, report, trace


@pytest.mark.parametrize("module", [trace, replay, report])
def test_examples(module: ModuleType) -> None:
    failed, attempted = doctest.testmod(module, optionflags=doctest.ELLIPSIS)
    assert attempted > 0
    assert failed == 0
