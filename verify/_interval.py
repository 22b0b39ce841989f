"""Outward-rounded scalar enclosures, the sound building blocks of ``verify reach``.

Every function here returns bounds that contain the exact real result, and
the environment's own floating-point result, of the operation it encloses.

Why one ulp outward is enough
-----------------------------
IEEE 754 round-to-nearest returns, for an exact real result ``r``, the float
``fl(r)`` nearest to it, so ``|fl(r) - r|`` is at most half the gap between
the two floats around ``r``. ``math.nextafter(fl(r), -inf)`` is therefore
``<= r`` and ``math.nextafter(fl(r), inf)`` is ``>= r`` (:func:`down`,
:func:`up`). ``math.ulp(abs(fl(r)))``, the gap above ``|fl(r)|``, is at least
that gap on either side (the gap below a power of two is the smaller one), so
``math.ulp`` bounds the error of any one rounded operation (:func:`error64`),
and ``float32`` gaps bound the error of a rounding to ``float32``
(:func:`error32`). Rounding to nearest is monotone, so the float32 values of
the reals in ``[lo, hi]`` lie in ``[f32(lo), f32(hi)]`` exactly
(:func:`f32_bounds`): storing a state as float32 never widens it.

Transcendental functions
------------------------
``cos`` and ``sin`` come from the C library, in Python (``math.cos``) and in
the environment (numba calls the same libm). glibc documents at most 1 ulp
of error for both on x86-64 and aarch64; :data:`LIBM_ULPS` assumes 2 for
each of the two calls, so a libm result widened by ``2 * LIBM_ULPS`` ulps
encloses both the exact value and what the environment computes. Over an
interval the functions are monotone between their extrema; an extremum
(``k pi`` for cos, ``pi/2 + k pi`` for sin) inside the interval, found with a
generous tolerance so that none is missed, contributes ``+-1`` exactly.

Examples
--------
>>> lo, hi = cos_bounds(0.0, 0.5)
>>> lo < math.cos(0.5) and hi >= 1.0
True
>>> f32_bounds(0.1, 0.1) == (float(np.float32(0.1)),) * 2
True
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "LIBM_ULPS",
    "cos_bounds",
    "down",
    "error32",
    "error64",
    "f32",
    "f32_bounds",
    "sin_bounds",
    "up",
    "upper_sum",
]

#: Error of the C library's cos and sin, in ulps of the result, assumed for each call.
LIBM_ULPS = 2
_FLOAT32_MAX = float(np.finfo(np.float32).max)


def down(x: float) -> float:
    """The next float below ``x``: a lower bound of the exact result ``x`` was rounded from."""
    return math.nextafter(x, -math.inf)


def up(x: float) -> float:
    """The next float above ``x``: an upper bound of the exact result ``x`` was rounded from."""
    return math.nextafter(x, math.inf)


def upper_sum(*terms: float) -> float:
    """An upper bound of the exact sum of non-negative ``terms``.

    ``math.fsum`` is the correctly rounded exact sum, so one step up bounds it.
    """
    return up(math.fsum(terms))


def error64(magnitude: float) -> float:
    """Bound on the error of one rounded float64 operation whose result is at most ``magnitude``."""
    return math.ulp(abs(magnitude))


def error32(magnitude: float) -> float:
    """Bound on the error of rounding a real of at most ``magnitude`` to float32."""
    bound = up(abs(magnitude))
    if bound >= _FLOAT32_MAX:
        return math.inf
    return float(np.spacing(np.float32(bound)))


def f32(x: float) -> float:
    """The float32 nearest to ``x`` (ties to even), as a float64."""
    return float(np.float32(x))


def f32_bounds(lo: float, hi: float) -> tuple[float, float]:
    """The float32 roundings of ``[lo, hi]``: exactly ``[f32(lo), f32(hi)]`` (monotone rounding)."""
    return f32(lo), f32(hi)


def _widen(value: float, ulps: int) -> tuple[float, float]:
    lo = hi = value
    for _ in range(ulps):
        lo, hi = down(lo), up(hi)
    return lo, hi


def _contains_multiple(lo: float, hi: float, offset: float) -> tuple[bool, bool]:
    """Whether ``[lo, hi]`` may contain ``offset + k pi`` for an even / an odd ``k``.

    The test is widened by a relative 1e-9 (far above the float error of the
    division and of ``math.pi``), so it may report an extremum that is just
    outside, never miss one inside.
    """
    slack = 1e-9 * (1.0 + abs(lo) + abs(hi))
    first = math.ceil((lo - offset - slack) / math.pi)
    last = math.floor((hi - offset + slack) / math.pi)
    if last < first:
        return False, False
    if last > first:
        return True, True
    return first % 2 == 0, first % 2 == 1


def _periodic_bounds(lo: float, hi: float, function: object, offset: float) -> tuple[float, float]:
    assert callable(function)
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return -1.0, 1.0
    ends = [_widen(function(lo), 2 * LIBM_ULPS), _widen(function(hi), 2 * LIBM_ULPS)]
    low = min(ends[0][0], ends[1][0])
    high = max(ends[0][1], ends[1][1])
    has_max, has_min = _contains_multiple(lo, hi, offset)
    if has_max:
        high = max(high, _widen(1.0, 2 * LIBM_ULPS)[1])
    if has_min:
        low = min(low, _widen(-1.0, 2 * LIBM_ULPS)[0])
    return low, high


def cos_bounds(lo: float, hi: float) -> tuple[float, float]:
    """Bounds of ``cos(x)``, exact and as libm computes it, for every ``x`` in ``[lo, hi]``."""
    return _periodic_bounds(lo, hi, math.cos, 0.0)


def sin_bounds(lo: float, hi: float) -> tuple[float, float]:
    """Bounds of ``sin(x)``, exact and as libm computes it, for every ``x`` in ``[lo, hi]``."""
    return _periodic_bounds(lo, hi, math.sin, math.pi / 2)
