"""The examples in the ``verify reach`` docstrings run and print what they show."""

from __future__ import annotations

import doctest
from types import ModuleType

import pytest

from romanesco.verify import (
    _interval,
    _interval_affine,
    reach,
    reach_exhaust,
    reach_models,
    reach_safe,
)


@pytest.mark.parametrize(
    "module",
    [_interval, _interval_affine, reach, reach_exhaust, reach_models, reach_safe],
)
def test_examples(module: ModuleType) -> None:
    failed, attempted = doctest.testmod(module, optionflags=doctest.ELLIPSIS)
    assert attempted > 0
    assert failed == 0
