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
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from romanesco.envs.vocabulary import Undecided, negate

__all__ = [
    "LIBM_ULPS",
    "Cells",
    "Values",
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


@dataclass(frozen=True, slots=True)
class Values:
    """``[lo, hi]``: every float the kernel can compute for one value of an environment's source.

    The interpretation of :mod:`romanesco.envs.vocabulary` that bounds
    observations and rewards. Its bounds are computed with the kernel's own
    rounded operations at the ends, not outward: rounding to nearest is
    monotone, so for operands in ``[lo, hi]`` the kernel's ``fl(x + y)``
    lies between ``fl(lo + lo')`` and ``fl(hi + hi')`` (and likewise for
    the corners of ``*`` and ``/``); libm's ``cos`` and ``sin`` are widened
    as :func:`cos_bounds` assumes, ``pow`` (a square) taken as monotone in
    ``|x|``, as numba calls the same libm. ``x * x`` with one operand twice
    is a square, never negative. A NaN bound (``inf - inf``) widens to every
    float. Values taken from ``verify reach``'s affine sets keep their
    ``form``: a sum or difference of two of them is the forms' (which keeps
    their correlation: ``theta' - theta`` is narrow where each is wide).

    >>> x = Values(-1.0, 2.0)
    >>> (x * x).lo, (x - x).hi, (0.5 * x).f32() == Values(-0.5, 1.0)
    (0.0, 3.0, True)
    """

    lo: float
    hi: float
    #: The affine form the bounds were taken from (``verify reach``'s sets), or None.
    form: Any = field(default=None, compare=False)

    __array_ufunc__ = None  # NumPy scalars defer to these operators

    @staticmethod
    def of(lo: float, hi: float) -> Values:
        if math.isnan(lo) or math.isnan(hi):
            return Values(-math.inf, math.inf)
        return Values(float(lo), float(hi))

    @staticmethod
    def _of_form(form: Any) -> Values:
        lo, hi = form.bounds()
        return Values(lo, hi, form=form)

    @staticmethod
    def _cast(x: Values | float) -> Values:
        return x if isinstance(x, Values) else Values(float(x), float(x))

    def __add__(self, other: Values | float) -> Values:
        if isinstance(other, Values) and self.form is not None and other.form is not None:
            return Values._of_form(self.form + other.form)
        o = Values._cast(other)
        return Values.of(self.lo + o.lo, self.hi + o.hi)

    def __radd__(self, other: float) -> Values:
        o = Values._cast(other)
        return Values.of(o.lo + self.lo, o.hi + self.hi)

    def __sub__(self, other: Values | float) -> Values:
        if isinstance(other, Values) and self.form is not None and other.form is not None:
            return Values._of_form(self.form - other.form)
        o = Values._cast(other)
        return Values.of(self.lo - o.hi, self.hi - o.lo)

    def __rsub__(self, other: float) -> Values:
        return Values._cast(other) - self

    def __mul__(self, other: Values | float) -> Values:
        if other is self:
            return self._square(lambda x: x * x)
        o = Values._cast(other)
        corners = (self.lo * o.lo, self.lo * o.hi, self.hi * o.lo, self.hi * o.hi)
        return Values.of(min(corners), max(corners))

    def __rmul__(self, other: float) -> Values:
        return Values._cast(other) * self

    def __truediv__(self, other: Values | float) -> Values:
        o = Values._cast(other)
        if o.lo <= 0.0 <= o.hi:
            return Values(-math.inf, math.inf)
        corners = (self.lo / o.lo, self.lo / o.hi, self.hi / o.lo, self.hi / o.hi)
        return Values.of(min(corners), max(corners))

    def __rtruediv__(self, other: float) -> Values:
        return Values._cast(other) / self

    def __neg__(self) -> Values:
        return Values(-self.hi, -self.lo)

    def __abs__(self) -> Values:
        return self._square(abs)

    def __ge__(self, value: float) -> Any:
        return True if self.lo >= value else False if self.hi < value else _UNDECIDED

    def __gt__(self, value: float) -> Any:
        return True if self.lo > value else False if self.hi <= value else _UNDECIDED

    def __le__(self, value: float) -> Any:
        return negate(self.__gt__(value))

    def __lt__(self, value: float) -> Any:
        return negate(self.__ge__(value))

    def _square(self, square: Any) -> Values:
        """``square(x)`` for a ``square`` monotone in ``|x|`` and ``>= square(0)``."""
        least = 0.0 if self.lo <= 0.0 <= self.hi else min(abs(self.lo), abs(self.hi))
        return Values.of(square(least), square(max(abs(self.lo), abs(self.hi))))

    def f32(self) -> Values:
        return Values(*f32_bounds(self.lo, self.hi))

    def clip(self, low: float, high: float) -> Values:
        return Values(min(max(self.lo, low), high), min(max(self.hi, low), high))

    def cos(self) -> Values:
        return Values(*cos_bounds(self.lo, self.hi))

    def sin(self) -> Values:
        return Values(*sin_bounds(self.lo, self.hi))

    def pow64(self, exponent: float) -> Values:
        if exponent != 2.0:
            raise ValueError(f"pow64: only squares are enclosed, got exponent {exponent!r}")
        return self._square(lambda x: float(np.float64(x) ** exponent))

    def pow32(self, exponent: float) -> Values:
        if exponent != 2.0:
            raise ValueError(f"pow32: only squares are enclosed, got exponent {exponent!r}")
        return self.f32()._square(lambda x: float(np.float32(x) ** np.float32(exponent)))

    def mod(self, divisor: float) -> Values:
        """``x % divisor``: itself within ``[0, divisor)``, else anywhere in it."""
        if self.lo >= 0.0 and self.hi < divisor:
            return self
        return Values(0.0, divisor)

    @staticmethod
    def hull_of(first: Values | float, second: Values | float) -> Values:
        a, b = Values._cast(first), Values._cast(second)
        return Values(min(a.lo, b.lo), max(a.hi, b.hi))


def _down_array(a: np.ndarray) -> np.ndarray:
    return np.nextafter(a, -np.inf)


def _up_array(a: np.ndarray) -> np.ndarray:
    return np.nextafter(a, np.inf)


@dataclass(frozen=True, slots=True, eq=False)
class Cells:
    """Rows of ``[lo, hi]``, each rounded outward: one box per cell of ``verify reach``'s grids.

    The interpretation of :mod:`romanesco.envs.vocabulary` the cells method
    pushes its grid through, every row at once: each ``+ - * /`` is the
    exact real operation on the rows' bounds, rounded one float outward,
    which also encloses the kernel's own rounded operation (rounding to
    nearest is monotone). ``x * x`` with one operand twice is a square,
    never negative. ``cos`` and ``sin`` are the enclosures given with the
    rows (``trig``: the grid computes them once per column of cells), so a
    step may call them only on the rows it was given.

    >>> x = Cells(np.array([-1.0]), np.array([2.0]))
    >>> float((x * x).lo[0]), bool((x + 1.0).hi[0] > 3.0)
    (0.0, True)
    """

    lo: np.ndarray
    hi: np.ndarray
    trig: tuple[tuple[np.ndarray, np.ndarray] | None, tuple[np.ndarray, np.ndarray] | None] = (
        None,
        None,
    )

    __array_ufunc__ = None  # NumPy scalars defer to these operators

    def __add__(self, other: Cells | float) -> Cells:
        if isinstance(other, Cells):
            return Cells(_down_array(self.lo + other.lo), _up_array(self.hi + other.hi))
        return Cells(_down_array(other + self.lo), _up_array(other + self.hi))

    def __radd__(self, other: float) -> Cells:
        return self + other

    def __sub__(self, other: Cells | float) -> Cells:
        if isinstance(other, Cells):
            return Cells(_down_array(self.lo - other.hi), _up_array(self.hi - other.lo))
        return Cells(_down_array(self.lo - other), _up_array(self.hi - other))

    def __rsub__(self, other: float) -> Cells:
        return Cells(_down_array(other - self.hi), _up_array(other - self.lo))

    def __mul__(self, other: Cells | float) -> Cells:
        if other is self:
            # As the kernel squares: monotone in |x|, never negative.
            a, b = self.lo, self.hi
            low = np.where((a <= 0.0) & (b >= 0.0), 0.0, np.minimum(a * a, b * b))
            return Cells(np.maximum(_down_array(low), 0.0), _up_array(np.maximum(a * a, b * b)))
        if isinstance(other, Cells):
            corners = (
                self.lo * other.lo,
                self.lo * other.hi,
                self.hi * other.lo,
                self.hi * other.hi,
            )
            return Cells(
                _down_array(np.minimum.reduce(corners)), _up_array(np.maximum.reduce(corners))
            )
        k = float(other)
        if k >= 0.0:
            return Cells(_down_array(k * self.lo), _up_array(k * self.hi))
        return Cells(_down_array(k * self.hi), _up_array(k * self.lo))

    def __rmul__(self, other: float) -> Cells:
        return self * other

    def __truediv__(self, other: Cells | float) -> Cells:
        if isinstance(other, Cells):
            if not np.all(other.lo > 0.0):
                raise ZeroDivisionError("a divisor's range reaches 0")
            corners = (
                self.lo / other.lo,
                self.lo / other.hi,
                self.hi / other.lo,
                self.hi / other.hi,
            )
            return Cells(
                _down_array(np.minimum.reduce(corners)), _up_array(np.maximum.reduce(corners))
            )
        k = float(other)
        if not k > 0.0:
            raise ZeroDivisionError(f"a cell's divisor must be a positive constant, got {k!r}")
        return Cells(_down_array(self.lo / k), _up_array(self.hi / k))

    def clip(self, low: float, high: float) -> Cells:
        # min(max(v, low), high) is monotone in v: exact on the bounds.
        return Cells(np.clip(self.lo, low, high), np.clip(self.hi, low, high))

    def cos(self) -> Cells:
        if self.trig[0] is None:
            raise ValueError("cos of cells not given with their enclosure of cos")
        return Cells(*self.trig[0])

    def sin(self) -> Cells:
        if self.trig[1] is None:
            raise ValueError("sin of cells not given with their enclosure of sin")
        return Cells(*self.trig[1])


# What a comparison of a Values the set does not decide returns.
_UNDECIDED = Undecided(Values)
