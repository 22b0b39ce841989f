"""The search kernel's own stand-ins for NumPy calls behave as those calls do.

They run here as plain Python (``register_jitable``), the same source numba
compiles into the kernel.
"""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from romanesco.search._kernel import _copy, _first_at_least

_VALUES = st.floats(allow_nan=False, width=64) | st.sampled_from([0.0, -0.0, 1.0, -1.0])


@given(
    st.lists(_VALUES, max_size=12),
    st.integers(min_value=0, max_value=12),
    st.floats(width=64) | st.sampled_from([0.0, -0.0, np.inf, -np.inf, np.nan]),
)
def test_first_at_least_is_searchsorted(values: list[float], size: int, x: float) -> None:
    row = np.sort(np.array(values, dtype=np.float64))
    size = min(size, row.shape[0])
    assert _first_at_least(row, size, x) == np.searchsorted(row[:size], x)


def test_first_at_least_on_a_grid_with_padding() -> None:
    # A padded grid row: only the first ``size`` values count.
    row = np.array([-0.5, 0.0, 0.25, 9.0, 9.0])
    assert [_first_at_least(row, 3, x) for x in (-1.0, -0.5, -0.0, 0.1, 0.25, 0.3)] == [
        0, 0, 1, 2, 2, 3,
    ]  # fmt: skip


def test_copy_copies_every_element_bit_for_bit() -> None:
    source = np.array([-0.0, np.nan, 5e-324, -np.inf])
    target = np.ones(4)
    _copy(target, source)
    assert target.tobytes() == source.tobytes()
