"""The exact conversions behind the float and fixed-point variants, and the literals."""

from __future__ import annotations

import math
import struct
from fractions import Fraction

import numpy as np
import pytest
import z3
from hypothesis import given, settings
from hypothesis import strategies as st

from romanesco.errors import ExportError, SpecError
from romanesco.exporters import (
    CType,
    fixed_action,
    fixed_threshold,
    float32_action,
    float32_threshold,
    parse_c_type,
)
from romanesco.exporters._numbers import FLOAT32_MAX, c_hex, smt_fp64, smt_rational

from .strategies import thresholds

float32s = st.floats(width=32, allow_nan=True, allow_infinity=True)
int32s = st.integers(-(2**31), 2**31 - 1)
q_formats = st.integers(0, 31).map(lambda n: CType("fixed", 32 - n, n))


def as_float32(value: float) -> np.float32:
    return np.float32(value)


@settings(max_examples=2000)
@given(threshold=thresholds, x=float32s)
def test_float32_threshold_decides_every_float_as_the_double_threshold(
    threshold: float, x: float
) -> None:
    rounded = float32_threshold(threshold)
    assert as_float32(rounded.value) == rounded.value  # the literal is a float
    in_float = (
        as_float32(x) <= as_float32(rounded.value)
        if rounded.op == "<="
        else as_float32(x) < as_float32(rounded.value)
    )
    assert bool(in_float) == (x <= threshold)


@given(threshold=thresholds)
def test_float32_threshold_is_the_largest_float_not_above(threshold: float) -> None:
    rounded = float32_threshold(threshold)
    if rounded.op == "<":
        assert threshold < -FLOAT32_MAX and rounded.value == -FLOAT32_MAX
        return
    assert rounded.value <= threshold
    with np.errstate(over="ignore"):
        above = float(np.nextafter(np.float32(rounded.value), np.float32(np.inf)))
    assert above > threshold


def test_float32_threshold_rounds_down_where_nearest_would_cross() -> None:
    # The nearest float to 0.1 is above it: a peer tool's (float)0.1 sends 0.1f the wrong way.
    assert float(np.float32(0.1)) > 0.1
    assert float32_threshold(0.1).value == float.fromhex("0x1.999998p-4") < 0.1


@settings(max_examples=2000)
@given(threshold=thresholds, q=int32s, c_type=q_formats)
def test_fixed_threshold_decides_every_int32_as_the_double_threshold(
    threshold: float, q: int, c_type: CType
) -> None:
    fixed = fixed_threshold(threshold, c_type)
    value = Fraction(q, 2**c_type.fraction_bits)
    decided = fixed.always if fixed.always is not None else q <= fixed.value
    assert decided == (value <= Fraction(threshold))
    if fixed.always is None:
        assert -(2**31) <= fixed.value < 2**31 - 1


def test_fixed_threshold_floors_negative_fractions_instead_of_truncating() -> None:
    q16 = parse_c_type("fixed:Q16.16")
    # -0.1 * 65536 = -6553.6: truncation would give -6553 and send q = -6553 the wrong way.
    assert fixed_threshold(-0.1, q16).value == -6554
    assert fixed_threshold(0.1, q16).value == 6553
    q32 = parse_c_type("fixed:Q32.0")
    assert fixed_threshold(-0.5, q32).value == -1
    assert fixed_threshold(2.0**31, q32).always is True
    assert fixed_threshold(-(2.0**31) - 0.5, q32).always is False
    assert fixed_threshold(-(2.0**31), q32).value == -(2**31)


def test_fixed_action_rounds_to_nearest_and_refuses_out_of_range() -> None:
    q16 = parse_c_type("fixed:Q16.16")
    assert fixed_action(0.1, q16).value == 6554 and not fixed_action(0.1, q16).exact
    assert fixed_action(-1.0, q16).value == -65536 and fixed_action(-1.0, q16).exact
    assert fixed_action(-32768.0, q16).value == -(2**31)
    with pytest.raises(ExportError, match=r"^action must lie in the fixed:Q1.31 range .*got 1.0$"):
        fixed_action(1.0, parse_c_type("fixed:Q1.31"))


def test_float32_action_is_the_nearest_float_and_refuses_overflow() -> None:
    assert float32_action(0.1) == float(np.float32(0.1))
    assert math.copysign(1.0, float32_action(-0.0)) == -1.0
    with pytest.raises(ExportError, match=r"^action must round to a finite float, got 1e\+300$"):
        float32_action(1e300)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("fixed:Q8.8", "(m + n = 16)"),
        ("fixed:Q0.32", "(m + n = 32)"),
        ("fixed:16.16", "got 'fixed:16.16'"),
        ("long double", "got 'long double'"),
        ("fixed:Q16.x", "got 'fixed:Q16.x'"),
    ],
)
def test_bad_c_types_are_refused_by_name(text: str, message: str) -> None:
    with pytest.raises(SpecError, match=r"^c_type must be double, float or fixed:Qm.n") as info:
        parse_c_type(text)
    assert message in str(info.value)


@given(st.floats(allow_nan=False, allow_infinity=False))
def test_hex_literals_read_back_exactly(value: float) -> None:
    assert float.fromhex(c_hex(value)) == value
    assert math.copysign(1.0, float.fromhex(c_hex(value))) == math.copysign(1.0, value)


@settings(max_examples=300)
@given(st.floats(allow_nan=False, allow_infinity=False))
def test_smt_literals_denote_the_exact_double(value: float) -> None:
    real = z3.simplify(z3.parse_smt2_string(f"(assert (= 0.0 {smt_rational(value)}))")[0].arg(1))
    assert Fraction(str(real.as_fraction())) == Fraction(value)
    fp = z3.parse_smt2_string(f"(assert (= {smt_fp64(value)} {smt_fp64(value)}))")[0].arg(0)
    bits = z3.simplify(z3.fpToIEEEBV(fp)).as_long()
    assert bits == struct.unpack("<Q", struct.pack("<d", value))[0]


def test_smt_real_literals_are_never_decimals() -> None:
    for value in (0.1, -3.0, 1e300, 5e-324, -0.0):
        assert "." not in smt_rational(value)
