"""The scalar helpers the kernels share."""

from __future__ import annotations

import math

import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from numba import njit

from romanesco.envs.kernel import fmod

# A vocabulary word is compiled where a kernel calls it (numba's overload).
compiled_fmod = njit(lambda x, divisor: fmod(x, divisor))
TWO_PI = 2.0 * math.pi


def near(value: float, ulps: int) -> float:
    for _ in range(abs(ulps)):
        value = math.nextafter(value, math.copysign(math.inf, ulps))
    return value


edges = st.sampled_from([0.0, TWO_PI, 2 * TWO_PI, math.pi, 3 * TWO_PI]).flatmap(
    lambda edge: st.tuples(st.sampled_from([1.0, -1.0]), st.integers(-3, 3)).map(
        lambda sign_ulps: sign_ulps[0] * near(edge, sign_ulps[1])
    )
)


@pytest.mark.filterwarnings("ignore:invalid value encountered in fmod:RuntimeWarning")
@settings(max_examples=3000, deadline=None)
@given(
    st.floats(allow_nan=True, allow_infinity=True) | st.floats(-4 * TWO_PI, 4 * TWO_PI) | edges,
    st.sampled_from([TWO_PI, 1.0, 0.7, 3.0]),
)
@example(-TWO_PI, TWO_PI)
@example(-0.0, TWO_PI)
@example(TWO_PI, TWO_PI)
@example(2 * TWO_PI, TWO_PI)
def test_fmod_equals_c_fmod_bit_for_bit(x: float, divisor: float) -> None:
    expected = math.fmod(x, divisor) if math.isfinite(x) else math.nan
    for got in (fmod(x, divisor), compiled_fmod(x, divisor)):
        if math.isnan(expected):
            assert math.isnan(got)
        else:
            assert float(got).hex() == expected.hex()
