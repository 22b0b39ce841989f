"""Broccoli's tolerant ``x >= t`` maps exactly onto the canonical ``x <= c`` split."""

from __future__ import annotations

import math
from unittest import mock

import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st

from romanesco.errors import SpecError
from romanesco.tree import Leaf, Split, _broccoli, broccoli_ge, broccoli_split, broccoli_threshold

from .strategies import exactly

MAX = 1.7976931348623157e308


def ulps_around(value: float, count: int) -> list[float]:
    """``value`` and its ``count`` float64 neighbours on each side."""
    around = [value]
    below = above = value
    for _ in range(count):
        below, above = math.nextafter(below, -math.inf), math.nextafter(above, math.inf)
        around += [below, above]
    return around


grid_thresholds = st.builds(
    lambda low, k, increment: low + k * increment,
    st.sampled_from([-1.2, -0.07, -2.4, -1.0, -8.0, -0.418, 0.0]),
    st.integers(1, 200),
    st.sampled_from([0.1, 0.014, 0.01, 0.05, 0.25, 0.001]),
)
thresholds = st.one_of(
    # -MAX itself has no finite canonical threshold; test_bad_thresholds_are_refused covers it.
    st.floats(allow_nan=False, allow_infinity=False).filter(lambda value: value != -MAX),
    st.floats(-1e-5, 1e-5),
    st.integers(-(10**9), 10**9).map(float),
    grid_thresholds,
    st.floats(1e6, 1e12).flatmap(lambda size: st.sampled_from([size, -size])),
    st.sampled_from(
        [0.0, -0.0, 5e-324, -5e-324, 1e-6, -1e-6, 2.0**32, MAX, math.nextafter(-MAX, 0.0)]
    ),
)


def adversarial_values(threshold: float) -> list[float]:
    return [
        *ulps_around(threshold, 4),
        *ulps_around(threshold - 1e-6, 4),
        *ulps_around(threshold + 1e-6, 4),
        *ulps_around(broccoli_threshold(threshold), 2),
        0.0,
        -0.0,
        5e-324,
        -5e-324,
        math.inf,
        -math.inf,
        MAX,
        -MAX,
        -threshold,
    ]


@given(thresholds, st.lists(st.floats(allow_nan=False), max_size=10))
@example(0.5, [])
@example(-1.2 + 3 * 0.1, [])
@example(2.0**32, [])
@example(MAX, [])
def test_canonical_split_decides_as_broccoli(threshold: float, randoms: list[float]) -> None:
    canonical = broccoli_threshold(threshold)
    split = broccoli_split(0, threshold, true_branch=Leaf(1.0), false_branch=Leaf(0.0))
    values = adversarial_values(threshold) + randoms
    expected = [broccoli_ge(value, threshold) for value in values]
    assert [not (value <= canonical) for value in values] == expected
    assert [split.act([value]) == 1.0 for value in values] == expected
    assert split.act_batch(np.array(values).reshape(-1, 1)).tolist() == [float(e) for e in expected]


@given(thresholds)
@example(0.5)
@example(0.0)
@example(5e-324)
@example(-MAX / 2)
@example(math.nextafter(-MAX, 0.0))
@example(MAX)
@example(1e-6)
@example(-1e-6)
@example(2e-6)
def test_canonical_threshold_is_the_tightest(threshold: float) -> None:
    """c fails and the next float passes: with monotonicity, c is the exact boundary."""
    canonical = broccoli_threshold(threshold)
    assert not broccoli_ge(canonical, threshold)
    assert broccoli_ge(math.nextafter(canonical, math.inf), threshold)


@given(thresholds)
@example(0.5)
@example(math.nextafter(-MAX, 0.0))
@example(5e-324)
def test_the_walk_from_the_guess_and_the_bisection_agree(threshold: float) -> None:
    # broccoli_threshold walks from t - TOLERANCE and bisects only if the walk is too long.
    walked = broccoli_threshold(threshold)
    with mock.patch.object(_broccoli, "_WALK", 0):
        bisected = broccoli_threshold(threshold)
    assert walked.hex() == bisected.hex()


@given(thresholds, st.floats(allow_nan=False), st.floats(allow_nan=False))
def test_broccoli_ge_is_monotone(threshold: float, first: float, second: float) -> None:
    low, high = sorted([first, second])
    assert broccoli_ge(high, threshold) or not broccoli_ge(low, threshold)


@pytest.mark.parametrize(
    ("threshold", "canonical"),
    [
        (0.0, -1e-06),
        (-0.0, -1e-06),
        (5e-324, -1e-06),
        (0.45, 0.449999),
        # x - 1e-6 rounds half-way cases to even: 2**-73 already passes, far from 1e-6 - 1e-6.
        (1e-6, math.nextafter(2.0**-73, 0.0)),
        # fl(0.5 - 1e-6) passes Broccoli's test, so subtracting would be off by one ulp.
        (0.5, 0.49999899999999997),
        # Below 2**32 an ulp is 2**-21, so three ulps down is the first value outside 1e-6.
        (2.0**32, 2.0**32 - 3 * 2.0**-21),
        # The tolerance is far below an ulp: only values >= t pass.
        (1e300, math.nextafter(1e300, -math.inf)),
        (-1e300, math.nextafter(-1e300, -math.inf)),
        (MAX, math.nextafter(MAX, -math.inf)),
        (math.nextafter(-MAX, 0.0), -MAX),
    ],
)
def test_known_thresholds(threshold: float, canonical: float) -> None:
    assert broccoli_threshold(threshold).hex() == canonical.hex()


def test_split_swaps_the_branches() -> None:
    true_branch, false_branch = Leaf(1.0), Split(1, 0.0, Leaf(2.0), Leaf(3.0))
    assert broccoli_split(2, 0.5, true_branch, false_branch) == Split(
        2, 0.49999899999999997, le=false_branch, gt=true_branch
    )


def test_broccoli_ge_is_tolerant_in_float64() -> None:
    assert broccoli_ge(np.float32(0.5), 0.5)  # type: ignore[arg-type]
    assert broccoli_ge(0.5 - 9e-7, 0.5)
    assert not broccoli_ge(0.5 - 2e-6, 0.5)
    assert not broccoli_ge(math.nan, 0.5)


@pytest.mark.parametrize(
    ("threshold", "message"),
    [
        (math.nan, "threshold must be a finite float, got nan"),
        (math.inf, "threshold must be a finite float, got inf"),
        (True, "threshold must be a finite float, got True"),
        (-MAX, f"threshold must be greater than the most negative float64, got {-MAX!r}"),
    ],
)
def test_bad_thresholds_are_refused(threshold: float, message: str) -> None:
    with pytest.raises(SpecError, match=exactly(message)):
        broccoli_threshold(threshold)
