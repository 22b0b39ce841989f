"""Affine forms with outward rounding: the sets ``verify reach`` pushes through an environment.

An :class:`Affine` form ``c + sum_i a_i e_i + r`` stands for every real value
it takes as the noise symbols ``e_i`` range over ``[-1, 1]`` and the private
error ``r`` over ``[-error, error]``. The symbols are shared by the state
variables of one set, so a form keeps the correlation between, for example,
a car's position and velocity: a linear map costs no width at all, where
plain intervals lose the "wrapping" area every step. Plain interval
arithmetic is the special case without symbols.

Soundness. Each operation computes the form of its exact real result and
adds to ``error`` (1) a bound on its own rounding of the center and every
coefficient (:func:`~romanesco.verify._interval.error64` of each, summed
upwards), (2) the remainder of any nonlinear term (a product's
``|X| |Y|``, a Taylor remainder of cos, sin and ``1/y``) and (3) the
rounding the *environment* makes when it evaluates the same operation in
float64 or float32. So for every choice of the symbols the environment's
value lies in the resulting form. :func:`renormalise` turns private errors
into fresh shared symbols after each step and folds the smallest symbols
into errors when there are too many (Girard's reduction), both sound.
An arithmetic operation on two single floats is the environment's own IEEE
operation and gives its result exactly, so a single state runs bit for bit.

Examples
--------
>>> x = Affine.box(-0.6, -0.4, symbol=0, symbols=1)
>>> y = add(x, mul_const(x, 2.0))       # 3 x, with no wrapping
>>> lo, hi = y.bounds()
>>> lo <= -1.8 and hi >= -1.2 and hi - lo < 0.6 + 1e-12
True
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from romanesco.envs.vocabulary import Undecided, both, either, negate

from ._interval import (
    cos_bounds,
    down,
    error32,
    error64,
    f32_bounds,
    sin_bounds,
    up,
    upper_sum,
)

__all__ = [
    "Affine",
    "add",
    "add_const",
    "clip",
    "cos",
    "div",
    "div_const",
    "hull",
    "join",
    "mul",
    "mul_const",
    "renormalise",
    "round32",
    "sin",
    "sub",
    "sub_const",
]

_EMPTY = np.zeros(0)


@dataclass(frozen=True, slots=True)
class Affine:
    """``center + coeffs . e + [-error, error]`` for symbols ``e`` in ``[-1, 1]``."""

    center: float
    coeffs: np.ndarray
    error: float

    @staticmethod
    def constant(value: float) -> Affine:
        """The single value ``value``."""
        if not math.isfinite(value):
            raise OverflowError("a value left the finite floats")
        return Affine(float(value), _EMPTY, 0.0)

    @staticmethod
    def interval(lo: float, hi: float) -> Affine:
        """Every value of ``[lo, hi]``, without a shared symbol."""
        if lo == hi:
            return Affine.constant(lo)
        center = lo + (hi - lo) / 2.0
        return Affine(center, _EMPTY, max(up(hi - center), up(center - lo)))

    @staticmethod
    def box(lo: float, hi: float, *, symbol: int, symbols: int) -> Affine:
        """Every value of ``[lo, hi]``, spanned by the shared symbol ``symbol`` of ``symbols``."""
        coeffs = np.zeros(symbols)
        if lo == hi:
            return Affine(float(lo), coeffs, 0.0)
        center = lo + (hi - lo) / 2.0
        coeffs[symbol] = max(up(hi - center), up(center - lo))
        return Affine(center, coeffs, 0.0)

    def radius(self) -> float:
        """An upper bound of ``sum |coeffs| + error``."""
        total = float(np.abs(self.coeffs).sum())
        # numpy's sum of n terms errs by at most n eps relative; 2^-40 covers n < 2^12.
        return upper_sum(total * (1.0 + 2.0**-40), self.error) if total else self.error

    def bounds(self) -> tuple[float, float]:
        """``(lo, hi)`` containing every value of the form."""
        radius = self.radius()
        if radius == 0.0:
            return self.center, self.center
        return down(self.center - radius), up(self.center + radius)

    def magnitude(self) -> float:
        """An upper bound of ``|value|`` over the form."""
        lo, hi = self.bounds()
        return max(abs(lo), abs(hi))

    def is_constant(self) -> bool:
        return self.error == 0.0 and not np.any(self.coeffs)

    # --- an environment's source over the form (romanesco.envs.vocabulary) ---
    # Each operator is the module function of the same operation, so a step
    # written once over floats runs here as the hand-written chain would:
    # ``x + 1.0`` is add_const, ``2.0 * x`` mul_const, ``1.0 - x`` sub_const.

    __array_ufunc__ = None  # NumPy scalars defer to these operators

    def __add__(self, other: Affine | float) -> Affine:
        return add(self, other) if isinstance(other, Affine) else add_const(self, float(other))

    def __radd__(self, other: float) -> Affine:
        return add_const(self, float(other))

    def __sub__(self, other: Affine | float) -> Affine:
        if isinstance(other, Affine):
            return sub(self, other)
        return add_const(self, -float(other))

    def __rsub__(self, other: float) -> Affine:
        return sub_const(float(other), self)

    def __mul__(self, other: Affine | float) -> Affine:
        return mul(self, other) if isinstance(other, Affine) else mul_const(self, float(other))

    def __rmul__(self, other: float) -> Affine:
        return mul_const(self, float(other))

    def __truediv__(self, other: Affine | float) -> Affine:
        return div(self, other) if isinstance(other, Affine) else div_const(self, float(other))

    def __rtruediv__(self, other: float) -> Affine:
        return div(Affine.constant(float(other)), self)

    def __neg__(self) -> Affine:
        return mul_const(self, -1.0)

    def __ge__(self, value: float) -> Any:
        lo, hi = self.bounds()
        return True if lo >= value else False if hi < value else _UNDECIDED

    def __gt__(self, value: float) -> Any:
        lo, hi = self.bounds()
        return True if lo > value else False if hi <= value else _UNDECIDED

    def __le__(self, value: float) -> Any:
        return negate(self.__gt__(value))

    def __lt__(self, value: float) -> Any:
        return negate(self.__ge__(value))

    def f32(self) -> Affine:
        return round32(self)

    def clip(self, low: float, high: float) -> Affine:
        return clip(self, low, high)

    def cos(self) -> Affine:
        return cos(self)

    def sin(self) -> Affine:
        return sin(self)

    def fmod(self, divisor: float) -> Affine:
        """The kernel's ``fmod`` for ``|x| < 2 divisor`` (its exact fast path)."""
        lo, hi = self.bounds()
        if -divisor < lo and hi < divisor:
            return self
        if divisor <= lo and hi < 2.0 * divisor:
            return add_const(self, -divisor)
        if -2.0 * divisor < lo and hi <= -divisor:
            return add_const(self, divisor)
        if -2.0 * divisor < lo and hi < 2.0 * divisor:
            # Straddles a wrap: the hull of the pieces' values.
            pieces = []
            if lo < divisor and hi > -divisor:
                pieces.append((max(lo, -divisor), min(hi, divisor)))
            if hi >= divisor:
                pieces.append(add_const(Affine.interval(divisor, hi), -divisor).bounds())
            if lo <= -divisor:
                pieces.append(add_const(Affine.interval(lo, -divisor), divisor).bounds())
            return Affine.interval(min(p[0] for p in pieces), max(p[1] for p in pieces))
        raise OverflowError("an angle left the range the model wraps (|x| < 4 pi)")

    def within(self, low: float, high: float, tolerance: float) -> Any:
        """Broccoli's ``low <= x <= high`` with ``tolerance`` of slack on each side."""
        lo, hi = self.bounds()

        def near(bound: float) -> Any:
            # fl(x - bound) is monotone in x, so its range is [fl(lo - bound), fl(hi - bound)].
            d_lo, d_hi = lo - bound, hi - bound
            if d_lo >= tolerance or d_hi <= -tolerance:
                return False
            if d_lo > -tolerance and d_hi < tolerance:
                return True
            return _UNDECIDED

        return both(either(self > low, near(low)), either(self < high, near(high)))

    @staticmethod
    def hull_of(first: Affine | float, second: Affine | float) -> Affine:
        """Every value of ``first`` and of ``second`` (a branch either way), as an interval."""
        if not isinstance(first, Affine):
            return hull(_as_affine(second), float(first))
        if not isinstance(second, Affine):
            return hull(first, float(second))
        lo, hi = first.bounds()
        low, high = second.bounds()
        return Affine.interval(min(lo, low), max(hi, high))


def _as_affine(x: Affine | float) -> Affine:
    return x if isinstance(x, Affine) else Affine.constant(float(x))


def _aligned(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    if x.shape[0] == y.shape[0]:
        return x, y
    n = max(x.shape[0], y.shape[0])
    return np.pad(x, (0, n - x.shape[0])), np.pad(y, (0, n - y.shape[0]))


def _rounding(center: float, coeffs: np.ndarray) -> float:
    """Bound on the rounding of a computed center and coefficients (each within one ulp)."""
    if coeffs.shape[0] == 0:
        return error64(center)
    total = float(np.spacing(np.abs(coeffs)).sum()) * (1.0 + 2.0**-40)
    return upper_sum(error64(center), total)


def _finish(center: float, coeffs: np.ndarray, *errors: float) -> Affine:
    """A form from computed parts, plus our rounding and the environment's float64 rounding."""
    form = Affine(center, coeffs, upper_sum(_rounding(center, coeffs), *errors))
    if not math.isfinite(form.center) or not math.isfinite(form.error):
        raise OverflowError("an affine form left the finite floats")
    return Affine(center, coeffs, upper_sum(form.error, error64(form.magnitude())))


def _exact(x: Affine, y: Affine | None = None) -> bool:
    """Both operands single floats: the environment's IEEE operation is ours, bit for bit."""
    return x.is_constant() and (y is None or y.is_constant())


def add(x: Affine, y: Affine) -> Affine:
    """The environment's float64 ``x + y``."""
    if _exact(x, y):
        return Affine.constant(x.center + y.center)
    a, b = _aligned(x.coeffs, y.coeffs)
    return _finish(x.center + y.center, a + b, x.error, y.error)


def sub(x: Affine, y: Affine) -> Affine:
    """The environment's float64 ``x - y``."""
    if _exact(x, y):
        return Affine.constant(x.center - y.center)
    a, b = _aligned(x.coeffs, y.coeffs)
    return _finish(x.center - y.center, a - b, x.error, y.error)


def add_const(x: Affine, value: float) -> Affine:
    """The environment's float64 ``x + value``."""
    if _exact(x):
        return Affine.constant(x.center + value)
    return _finish(x.center + value, x.coeffs, x.error)


def sub_const(value: float, x: Affine) -> Affine:
    """The environment's float64 ``value - x``."""
    if _exact(x):
        return Affine.constant(value - x.center)
    return _finish(value - x.center, -x.coeffs, x.error)


def mul_const(x: Affine, value: float) -> Affine:
    """The environment's float64 ``value * x``."""
    if _exact(x):
        return Affine.constant(x.center * value)
    return _finish(x.center * value, x.coeffs * value, up(x.error * abs(value)))


def div_const(x: Affine, value: float) -> Affine:
    """The environment's float64 ``x / value`` for a nonzero ``value``."""
    if _exact(x):
        return Affine.constant(x.center / value)
    # x / value is not x times a float, so each part is divided and rounded on its own.
    return _finish(x.center / value, x.coeffs / value, up(x.error / abs(value)))


def mul(x: Affine, y: Affine) -> Affine:
    """The environment's float64 ``x * y``.

    With ``x = x0 + X + ex`` and ``y = y0 + Y + ey`` (``X``, ``Y`` the linear
    parts, of radii ``Rx``, ``Ry``): ``xy = x0 y0 + x0 Y + y0 X`` plus at most
    ``Rx Ry + (|x0| + Rx) ey + (|y0| + Ry) ex + ex ey``.
    """
    if _exact(x, y):
        return Affine.constant(x.center * y.center)
    a, b = _aligned(x.coeffs, y.coeffs)
    rx = float(np.abs(a).sum()) * (1.0 + 2.0**-40)
    ry = float(np.abs(b).sum()) * (1.0 + 2.0**-40)
    nonlinear = upper_sum(
        up(rx * ry),
        up(upper_sum(abs(x.center), rx) * y.error),
        up(upper_sum(abs(y.center), ry) * x.error),
        up(x.error * y.error),
    )
    left, right = a * y.center, b * x.center
    # Each coefficient is two products and a sum: the products' roundings are
    # added here, the sum's by _finish.
    products = float((np.spacing(np.abs(left)) + np.spacing(np.abs(right))).sum()) * (
        1.0 + 2.0**-40
    )
    return _finish(x.center * y.center, left + right, nonlinear, products)


def _linearised(
    x: Affine,
    value: tuple[float, float],
    slope: tuple[float, float],
    remainder: float,
    fallback: tuple[float, float],
    result_magnitude: float,
    extra: float,
) -> Affine:
    """``f(x) = f(c) + f'(c) (x - c) + R`` with enclosures of ``f(c)``, ``f'(c)`` and ``|R|``.

    ``value`` and ``slope`` enclose ``f(c)`` and ``f'(c)``; their midpoints
    become the form and their radii go to the error, ``(slope radius) *
    (radius of x - c)`` included. ``extra`` is the environment's own error
    of evaluating ``f``. When the interval ``fallback`` is narrower, it is
    used instead (correlation lost, width saved).
    """
    linear_radius = float(np.abs(x.coeffs).sum()) * (1.0 + 2.0**-40)
    spread = upper_sum(linear_radius, x.error)
    value_mid = value[0] + (value[1] - value[0]) / 2.0
    value_radius = max(up(value[1] - value_mid), up(value_mid - value[0]))
    slope_mid = slope[0] + (slope[1] - slope[0]) / 2.0
    slope_radius = max(up(slope[1] - slope_mid), up(slope_mid - slope[0]))
    errors = upper_sum(
        value_radius,
        up(slope_radius * spread),
        up(abs(slope_mid) * x.error),
        remainder,
        extra,
    )
    coeffs = x.coeffs * slope_mid
    form = Affine(value_mid, coeffs, upper_sum(_rounding(value_mid, coeffs), errors))
    interval = Affine.interval(*fallback)
    # The form keeps the correlation with x; the interval only wins when much narrower.
    if not math.isfinite(form.error) or 4.0 * interval.error <= form.radius():
        return interval
    return Affine(form.center, form.coeffs, upper_sum(form.error, error64(result_magnitude)))


def _trig(x: Affine, function: Callable[[float, float], tuple[float, float]]) -> Affine:
    """cos or sin, linearised at the center (``cos' = -sin``, ``sin' = cos``)."""
    lo, hi = x.bounds()
    fallback = function(lo, hi)
    spread = upper_sum(float(np.abs(x.coeffs).sum()) * (1.0 + 2.0**-40), x.error)
    c = x.center
    if function is cos_bounds:
        value, slope = cos_bounds(c, c), sin_bounds(c, c)
        slope = (-slope[1], -slope[0])
    else:
        value, slope = sin_bounds(c, c), cos_bounds(c, c)
    # |f''| <= 1 for cos and sin: the Lagrange remainder is at most spread^2 / 2.
    remainder = up(up(spread * spread) / 2.0)
    magnitude = max(abs(fallback[0]), abs(fallback[1]))
    # What the environment's libm call may add beyond the exact value: 2 ulps.
    extra = up(2.0 * math.ulp(min(1.0, magnitude)))
    return _linearised(x, value, slope, remainder, fallback, magnitude, extra)


def cos(x: Affine) -> Affine:
    """``math.cos(x)`` as the environment's libm computes it."""
    return _trig(x, cos_bounds)


def sin(x: Affine) -> Affine:
    """``math.sin(x)`` as the environment's libm computes it."""
    return _trig(x, sin_bounds)


def div(x: Affine, y: Affine) -> Affine:
    """The environment's float64 ``x / y``, for ``y`` bounded away from 0.

    ``1/y`` is linearised at ``c``: ``1/c - (y - c)/c^2 + R`` with
    ``|R| <= s^2 / m^3`` (``s`` the spread of ``y``, ``m`` the least ``|y|``).
    """
    lo, hi = y.bounds()
    if lo <= 0.0 <= hi:
        raise ZeroDivisionError("the divisor's range contains 0")
    if _exact(x, y):
        return Affine.constant(x.center / y.center)
    least = min(abs(lo), abs(hi))
    spread = y.radius()
    c = y.center
    inverse = (down(1.0 / c), up(1.0 / c))
    square = up(c * c)
    slope = (-up(1.0 / down(c * c)), -down(1.0 / square))
    remainder = up(up(spread * spread) / down(down(least * least) * least))
    fallback = (down(1.0 / hi), up(1.0 / lo))
    magnitude = up(1.0 / least)
    reciprocal = _linearised(y, inverse, slope, remainder, fallback, magnitude, 0.0)
    product = mul(x, reciprocal)
    # The environment divides once (one rounding, added by mul); the product of
    # x and 1/y is exact in the reals, so nothing else is lost.
    return product


def round32(x: Affine) -> Affine:
    """The environment's rounding of ``x`` to float32.

    When the whole form rounds to one float32 the result is that constant,
    exactly; else the form plus half the float32 gap at its largest
    magnitude (a real in a binade rounds by at most half that binade's gap).
    """
    lo, hi = x.bounds()
    low, high = f32_bounds(lo, hi)
    if low == high:
        return Affine.constant(low)
    gap = error32(max(abs(low), abs(high)))
    return Affine(x.center, x.coeffs, upper_sum(x.error, gap / 2.0))


def clip(x: Affine, low: float, high: float) -> Affine:
    """``min(max(x, low), high)``: exact where the bounds do not bite, else an interval."""
    lo, hi = x.bounds()
    if low <= lo and hi <= high:
        return x
    if hi <= low:
        return Affine.constant(low)
    if lo >= high:
        return Affine.constant(high)
    return Affine.interval(max(lo, low), min(hi, high))


def hull(x: Affine, value: float) -> Affine:
    """Every value of ``x`` and ``value`` (for a branch that may or may not set ``value``)."""
    lo, hi = x.bounds()
    return Affine.interval(min(lo, value), max(hi, value))


def renormalise(state: list[Affine], *, keep: int, most: int) -> list[Affine]:
    """Move each form's private error into a fresh shared symbol; fold small symbols.

    The first ``keep`` symbols (the initial box's) always stay; when there
    are more than ``most`` symbols, those of the smallest total weight go
    into the private errors first (sound: a symbol dropped from every form is
    covered by each form's own ``|coefficient|``).
    """
    n = max(form.coeffs.shape[0] for form in state)
    matrix = np.zeros((len(state), n))
    for row, form in enumerate(state):
        matrix[row, : form.coeffs.shape[0]] = form.coeffs
    errors = [form.error for form in state]
    if n + len(state) > most and n > keep:
        weights = np.abs(matrix[:, keep:]).sum(axis=0)
        order = np.argsort(weights, kind="stable")
        drop = order[: n + len(state) - most] + keep
        for row in range(len(state)):
            dropped = float(np.abs(matrix[row, drop]).sum()) * (1.0 + 2.0**-40)
            errors[row] = upper_sum(errors[row], dropped)
        matrix = np.delete(matrix, drop, axis=1)
    fresh = np.diag(errors)[:, [row for row, error in enumerate(errors) if error > 0.0]]
    matrix = np.hstack([matrix, fresh])
    return [Affine(form.center, matrix[row].copy(), 0.0) for row, form in enumerate(state)]


def join(first: list[Affine], second: list[Affine]) -> list[Affine]:
    """One set containing both sets of states (of the same shared symbols).

    With a fresh symbol ``d`` shared by every variable, each form becomes
    ``(x + y)/2 + d (cx - cy)/2``: ``d = 1`` gives the first set's value and
    ``d = -1`` the second's, up to ``sum |a_i - b_i| / 2`` (the coefficients'
    difference, which a product with ``d`` would need) and the larger private
    error, both added to the error.
    """
    n = max(form.coeffs.shape[0] for form in first + second)
    joined = []
    for x, y in zip(first, second, strict=True):
        a, b = (
            np.pad(x.coeffs, (0, n - x.coeffs.shape[0])),
            np.pad(y.coeffs, (0, n - y.coeffs.shape[0])),
        )
        center = (x.center + y.center) / 2.0
        coeffs = np.append((a + b) / 2.0, (x.center - y.center) / 2.0)
        spread = float(np.abs(a - b).sum()) * (1.0 + 2.0**-40) / 2.0
        error = upper_sum(_rounding(center, coeffs), up(spread), max(x.error, y.error))
        joined.append(Affine(center, coeffs, error))
    return joined


# What a comparison of a Affine the set does not decide returns.
_UNDECIDED = Undecided(Affine)
