"""The enclosures of ``verify reach``: each contains the exact result and the float one.

Exact references are rationals (:class:`fractions.Fraction`): cos and sin
by their Taylor series with a rational bound on the tail, the affine
operations by evaluating the forms at the drawn symbol values exactly.
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from romanesco.envs.kernel import f32 as kernel_f32
from romanesco.verify._interval import cos_bounds, f32_bounds, sin_bounds
from romanesco.verify._interval_affine import (
    Affine,
    add,
    add_const,
    clip,
    cos,
    div,
    div_const,
    join,
    mul,
    mul_const,
    renormalise,
    round32,
    sin,
    sub,
    sub_const,
)

moderate = st.floats(-4.0, 4.0, allow_nan=False)
widths = st.sampled_from([0.0, 1e-12, 1e-7, 1e-4, 1e-2, 0.5, 2.0])


def exact_trig(x: float, sine: bool) -> tuple[Fraction, Fraction]:
    """Rational bounds of cos(x) or sin(x) for |x| <= 6: 40 Taylor terms and the tail."""
    q = Fraction(x)
    total, term, k = Fraction(0), Fraction(1) if not sine else q, 1 if sine else 0
    for _ in range(40):
        total += term
        term = -term * q * q / ((k + 1) * (k + 2))
        k += 2
    tail = abs(term)  # alternating series, decreasing terms from here on: |tail| <= next term
    return total - tail, total + tail


def inside(value: float | Fraction, bounds: tuple[float, float]) -> bool:
    return Fraction(bounds[0]) <= Fraction(value) <= Fraction(bounds[1])


@settings(max_examples=80, deadline=None)
@given(moderate, widths, st.floats(0.0, 1.0))
def test_cos_and_sin_bounds_contain_the_exact_and_the_libm_values(
    start: float, width: float, where: float
) -> None:
    lo, hi = start, start + width
    x = min(max(lo + where * (hi - lo), lo), hi)
    for function, sine, bounds in ((math.cos, False, cos_bounds), (math.sin, True, sin_bounds)):
        enclosure = bounds(lo, hi)
        low, high = exact_trig(x, sine)
        assert inside(low, enclosure) and inside(high, enclosure)
        assert inside(function(x), enclosure)
        assert inside(float(np.cos(x) if not sine else np.sin(x)), enclosure)


def test_trig_bounds_reach_the_extrema_inside_the_interval() -> None:
    assert cos_bounds(-0.1, 0.1)[1] >= 1.0 and cos_bounds(3.0, 3.3)[0] <= -1.0
    assert sin_bounds(1.5, 1.6)[1] >= 1.0 and sin_bounds(-1.6, -1.5)[0] <= -1.0
    assert cos_bounds(0.2, 0.3)[1] < 1.0  # and no extremum where there is none


@settings(max_examples=150, deadline=None)
@given(st.floats(-1e6, 1e6, allow_nan=False), widths, st.floats(0.0, 1.0))
def test_float32_bounds_contain_every_rounding(start: float, width: float, where: float) -> None:
    lo, hi = start, start + width
    x = min(max(lo + where * (hi - lo), lo), hi)
    assert inside(kernel_f32(x), f32_bounds(lo, hi))


def form(center: float, coeffs: list[float], error: float) -> Affine:
    return Affine(center, np.array(coeffs), error)


def value(x: Affine, symbols: list[Fraction]) -> Fraction:
    """The form's value without its private error, exactly."""
    return Fraction(x.center) + sum(
        (Fraction(float(a)) * e for a, e in zip(x.coeffs, symbols, strict=False)), Fraction(0)
    )


def contains(x: Affine, symbols: list[Fraction], concrete: float) -> bool:
    """``concrete`` is the form's value at ``symbols`` up to its private error (exact test)."""
    return abs(Fraction(concrete) - value(x, symbols)) <= Fraction(x.error)


@st.composite
def points_of_forms(draw: st.DrawFn) -> tuple[list[Affine], list[Fraction], list[float]]:
    """Two forms over two shared symbols, a symbol choice and the float each form takes there."""
    symbols = [Fraction(draw(st.integers(-64, 64)), 64) for _ in range(2)]
    forms, values = [], []
    for _ in range(2):
        center = draw(st.floats(-4.0, 4.0))
        coeffs = [
            draw(st.sampled_from([0.0, 1e-9, 1e-5, 1e-3, 0.1]))
            * draw(st.sampled_from([1.0, -1.0, 0.37]))
            for _ in range(2)
        ]
        exact = Fraction(center) + sum(
            (Fraction(a) * e for a, e in zip(coeffs, symbols, strict=True)), Fraction(0)
        )
        concrete = float(exact)  # the nearest float: within the form once its error is 1 ulp
        forms.append(form(center, coeffs, math.ulp(abs(concrete))))
        values.append(concrete)
    return forms, symbols, values


@settings(max_examples=200, deadline=None)
@given(points_of_forms(), st.floats(-3.0, 3.0).filter(lambda c: abs(c) > 1e-3))
def test_affine_operations_contain_the_float_result_at_the_same_symbols(
    drawn: tuple[list[Affine], list[Fraction], list[float]], constant: float
) -> None:
    (x, y), symbols, (a, b) = drawn
    assert contains(x, symbols, a) and contains(y, symbols, b)
    assert contains(add(x, y), symbols, a + b)
    assert contains(sub(x, y), symbols, a - b)
    assert contains(mul(x, y), symbols, a * b)
    assert contains(add_const(x, constant), symbols, a + constant)
    assert contains(sub_const(constant, x), symbols, constant - a)
    assert contains(mul_const(x, constant), symbols, constant * a)
    assert contains(div_const(x, constant), symbols, a / constant)
    assert contains(cos(x), symbols, math.cos(a))
    assert contains(sin(x), symbols, math.sin(a))
    assert contains(round32(x), symbols, kernel_f32(a))
    assert inside(min(max(a, -1.0), 1.0), clip(x, -1.0, 1.0).bounds())
    shifted = add_const(y, 5.0)  # bounded away from 0
    assert contains(div(x, shifted), symbols, a / (b + 5.0))


@settings(max_examples=100, deadline=None)
@given(points_of_forms())
def test_renormalised_forms_still_contain_the_point(
    drawn: tuple[list[Affine], list[Fraction], list[float]],
) -> None:
    (x, y), symbols, (a, b) = drawn
    state = [cos(x), mul(x, y)]
    concrete = [math.cos(a), a * b]
    for most in (1, 2, 8):
        renormalised = renormalise(state, keep=1, most=most)
        for new, value_ in zip(renormalised, concrete, strict=True):
            assert new.error == 0.0
            assert inside(value_, new.bounds())
    # With room for every symbol, the fresh ones hold the old errors: pick them to match.
    wide = renormalise(state, keep=2, most=16)
    for row, (old, new) in enumerate(zip(state, wide, strict=True)):
        residual = Fraction(concrete[row]) - value(old, symbols)
        extended = symbols + [Fraction(0)] * (new.coeffs.shape[0] - 2)
        own = 2 + [k for k, s in enumerate(state) if s.error > 0].index(row)
        extended[own] = residual / Fraction(float(new.coeffs[own]))
        assert abs(extended[own]) <= 1
        assert value(new, extended) == Fraction(concrete[row])


def test_a_linear_map_costs_no_width() -> None:
    x = Affine.box(-0.6, -0.4, symbol=0, symbols=1)
    lo, hi = sub(mul_const(x, 3.0), mul_const(x, 2.0)).bounds()
    assert lo <= -0.6 and hi >= -0.4 and hi - lo < 0.2 + 1e-12


def test_rounding_to_float32_collapses_a_narrow_set_to_one_value() -> None:
    x = Affine.interval(0.1, math.nextafter(0.1, 1.0))
    collapsed = round32(x)
    assert collapsed.is_constant() and collapsed.center == kernel_f32(0.1)


@settings(max_examples=100, deadline=None)
@given(points_of_forms(), points_of_forms())
def test_a_join_contains_both_sets_at_the_same_symbols(
    first: tuple[list[Affine], list[Fraction], list[float]],
    second: tuple[list[Affine], list[Fraction], list[float]],
) -> None:
    (x1, y1), symbols, (a1, b1) = first
    (x2, y2), _, _ = second
    joined = join([x1, y1], [x2, y2])
    # The first set's point is the join's at the same symbols and d = 1.
    assert contains(joined[0], [*symbols, Fraction(1)], a1)
    assert contains(joined[1], [*symbols, Fraction(1)], b1)
    # The second set's forms, at the same symbols, are the join's at d = -1.
    for old, new in zip((x2, y2), joined, strict=True):
        exact = value(old, symbols)
        assert abs(exact - value(new, [*symbols, Fraction(-1)])) <= Fraction(new.error) - Fraction(
            old.error
        )
