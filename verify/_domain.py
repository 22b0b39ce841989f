"""Input domains of the exports, their z3 sorts, and exact conversions of values.

A domain is what one observation feature is in an export: ``f64`` (float64,
the Python, C double and SMT-LIB FloatingPoint exports), ``f32`` (the C
float export), ``i32`` (the C fixed-point export, an int32 ``q`` standing for
``q / 2**n``) or ``real`` (the SMT-LIB Real export).
"""

from __future__ import annotations

import math
import struct
from fractions import Fraction
from typing import Any, Literal

import z3

__all__ = [
    "Domain",
    "bits_of",
    "float_of_fraction",
    "input_sort",
    "value_of",
    "z3_value",
]

Domain = Literal["f64", "f32", "i32", "real"]

_FORMATS: dict[str, tuple[int, int, int]] = {
    # precision (significand bits, hidden bit included), minimum normal exponent, maximum exponent
    "f64": (53, -1022, 1023),
    "f32": (24, -126, 127),
}


def input_sort(domain: Domain) -> Any:
    """The z3 sort of one feature in ``domain``."""
    if domain == "f64":
        return z3.Float64()
    if domain == "f32":
        return z3.Float32()
    if domain == "i32":
        return z3.BitVecSort(32)
    return z3.RealSort()


def float_of_fraction(value: Fraction | float, domain: Literal["f64", "f32"]) -> float:
    """Round the exact value ``value`` to ``domain`` (to nearest, ties to even).

    Done on the exact value, so a literal with more digits than a double
    holds is rounded once, the way a C compiler rounds it, never twice.
    Returns a Python float holding the result exactly (``inf`` on overflow);
    a float zero keeps its sign.
    """
    precision, minimum_exponent, maximum_exponent = _FORMATS[domain]
    if value == 0:
        return value if isinstance(value, float) else 0.0
    value = Fraction(value)
    sign = -1.0 if value < 0 else 1.0
    magnitude = abs(value)
    exponent = magnitude.numerator.bit_length() - magnitude.denominator.bit_length()
    if Fraction(2) ** exponent > magnitude:
        exponent -= 1
    exponent = max(exponent, minimum_exponent)  # subnormals share the smallest exponent
    quantum = Fraction(2) ** (exponent - precision + 1)
    units = magnitude / quantum
    rounded = round(units)  # round() on a Fraction rounds half to even
    result = rounded * quantum
    if result >= Fraction(2) ** (maximum_exponent + 1):
        return sign * math.inf
    return sign * float(result)  # exact: the result is representable


def bits_of(value: float, domain: Literal["f64", "f32"]) -> int:
    """The IEEE bit pattern of ``value`` (which must be exactly a value of ``domain``)."""
    if domain == "f64":
        (bits,) = struct.unpack("<Q", struct.pack("<d", value))
    else:
        (bits,) = struct.unpack("<I", struct.pack("<f", value))
    result: int = bits
    return result


def z3_value(value: float | int | Fraction, domain: Domain) -> Any:
    """A z3 literal of ``domain`` holding ``value`` exactly."""
    if domain == "i32":
        return z3.BitVecVal(int(value), 32)
    if domain == "real":
        fraction = Fraction(value)
        return z3.RealVal(f"{fraction.numerator}/{fraction.denominator}")
    return z3.FPVal(float(value), input_sort(domain))


def value_of(expression: Any, domain: Domain) -> float | int | Fraction:
    """The Python value of a z3 numeral of ``domain`` (NaN for any NaN)."""
    if domain == "i32":
        return int(expression.as_signed_long())
    if domain == "real":
        return Fraction(str(expression.as_fraction()))
    if expression.isNaN():
        return math.nan
    if expression.isInf():
        return -math.inf if expression.isNegative() else math.inf
    bits = z3.simplify(z3.fpToIEEEBV(expression)).as_long()
    if domain == "f64":
        result: float = struct.unpack("<d", struct.pack("<Q", bits))[0]
    else:
        result = struct.unpack("<f", struct.pack("<I", bits))[0]
    return result
