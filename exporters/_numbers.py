"""Exact number handling for the exporters: literals, float32 and fixed-point thresholds.

Nothing here rounds for display. Every conversion that changes a value
(a threshold to float32, a threshold or an action to fixed point) is a
named function with the guarantee it gives written next to it.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass
from fractions import Fraction
from typing import Literal

from romanesco.errors import ExportError, SpecError

__all__ = [
    "FLOAT32_MAX",
    "INT32_MAX",
    "INT32_MIN",
    "CType",
    "FixedAction",
    "FixedThreshold",
    "Float32Threshold",
    "c_hex",
    "fixed_action",
    "fixed_threshold",
    "float32_action",
    "float32_threshold",
    "float_bits",
    "float_key",
    "parse_c_type",
    "smt_fp64",
    "smt_rational",
]

#: The largest finite float32, as a Python float (exact).
FLOAT32_MAX = float.fromhex("0x1.fffffep+127")
INT32_MIN = -(2**31)
INT32_MAX = 2**31 - 1


@dataclass(frozen=True, slots=True)
class CType:
    """The C variant: ``double``, ``float`` or fixed point ``Qm.n`` on int32.

    Fixed point uses the ARM convention: ``m`` counts the integer bits
    including the sign, so ``m + n == 32``; the int32 ``q`` stands for
    ``q / 2**n``.

    Examples
    --------
    >>> parse_c_type("fixed:Q16.16")
    CType(kind='fixed', integer_bits=16, fraction_bits=16)
    >>> str(parse_c_type("float"))
    'float'
    """

    kind: Literal["double", "float", "fixed"]
    integer_bits: int = 0
    fraction_bits: int = 0

    def __str__(self) -> str:
        if self.kind == "fixed":
            return f"fixed:Q{self.integer_bits}.{self.fraction_bits}"
        return self.kind


def parse_c_type(text: str | CType) -> CType:
    """Parse ``double``, ``float`` or ``fixed:Qm.n`` (``m >= 1``, ``n >= 0``, ``m + n == 32``).

    Raises
    ------
    SpecError
        Naming ``c_type`` and the text that arrived.
    """
    if isinstance(text, CType):
        return text
    if text == "double":
        return CType("double")
    if text == "float":
        return CType("float")
    expected = "double, float or fixed:Qm.n with m >= 1, n >= 0 and m + n == 32"
    prefix = "fixed:Q"
    if isinstance(text, str) and text.startswith(prefix):
        m_text, dot, n_text = text[len(prefix) :].partition(".")
        if dot and m_text.isdigit() and n_text.isdigit() and m_text.isascii() and n_text.isascii():
            m, n = int(m_text), int(n_text)
            if m >= 1 and m + n == 32:
                return CType("fixed", m, n)
            raise SpecError(
                f"c_type must be {expected} (int32 inputs), got {text!r} (m + n = {m + n})"
            )
    raise SpecError(f"c_type must be {expected}, got {text!r}")


def c_hex(value: float) -> str:
    """C99 hex-float text for a float64, exact: ``0.75`` -> ``0x1.8p-1``.

    >>> c_hex(0.1), c_hex(-0.0), c_hex(5e-324)
    ('0x1.999999999999ap-4', '-0x0p+0', '0x0.0000000000001p-1022')
    """
    mantissa, exponent = value.hex().split("p")
    if "." in mantissa:
        mantissa = mantissa.rstrip("0").rstrip(".")
    return f"{mantissa}p{exponent}"


def _float32_bits(value: float) -> int:
    bits: int = struct.unpack("<I", struct.pack("<f", value))[0]
    return bits


def _float32_from_bits(bits: int) -> float:
    value: float = struct.unpack("<f", struct.pack("<I", bits))[0]
    return value


def _float32_nearest(value: float) -> float | None:
    """The float32 nearest to ``value`` (ties to even), or None when that overflows."""
    try:
        return _float32_from_bits(_float32_bits(value))
    except OverflowError:
        return None


def _float32_below(value: float) -> float:
    """The next float32 toward -inf from the float32 ``value`` (finite, > -FLT_MAX)."""
    bits = _float32_bits(value)
    if value > 0:
        return _float32_from_bits(bits - 1)
    if value == 0:
        return -_float32_from_bits(1)
    return _float32_from_bits(bits + 1)


@dataclass(frozen=True, slots=True)
class Float32Threshold:
    """How a float64 threshold ``t`` is decided on float32 inputs.

    ``op`` is ``"<="`` with ``value`` the largest float32 ``f <= t`` (for every
    float32 ``x``, ``x <= t`` iff ``x <= f``), or ``"<"`` with ``value =
    -FLT_MAX`` when ``t < -FLT_MAX`` (then only ``-inf`` is ``<= t``).
    """

    op: Literal["<=", "<"]
    value: float


def float32_threshold(threshold: float) -> Float32Threshold:
    """Round a float64 threshold down to float32 without changing any float32 decision.

    For a float32 ``x``, ``x <= t`` iff ``x <= f`` where ``f`` is the largest
    float32 not above ``t``: if ``x <= t`` then ``x`` is itself a float32 not
    above ``t``, so ``x <= f``; the converse follows from ``f <= t``. NaN fails
    both. Above ``FLT_MAX`` that float is ``FLT_MAX`` (``+inf`` still fails);
    below ``-FLT_MAX`` there is none, and only ``-inf`` passes: ``x < -FLT_MAX``.

    >>> float32_threshold(0.1)
    Float32Threshold(op='<=', value=0.09999999403953552)
    >>> float32_threshold(1e300).value == FLOAT32_MAX, float32_threshold(-1e300).op
    (True, '<')
    """
    if threshold > FLOAT32_MAX:
        return Float32Threshold("<=", FLOAT32_MAX)
    if threshold < -FLOAT32_MAX:
        return Float32Threshold("<", -FLOAT32_MAX)
    nearest = _float32_nearest(threshold)
    assert nearest is not None  # within +-FLT_MAX the nearest float32 is finite
    if nearest > threshold:
        nearest = _float32_below(nearest)
    return Float32Threshold("<=", nearest)


def float32_action(action: float) -> float:
    """The float32 nearest to ``action`` (ties to even), what ``(float)action`` gives.

    Raises
    ------
    ExportError
        When that float32 would be infinite.
    """
    nearest = _float32_nearest(action)
    if nearest is None:
        raise ExportError(f"action must round to a finite float, got {action!r}")
    return nearest


def float_bits(value: float, kind: Literal["f64", "f32"]) -> int:
    """The IEEE 754 bit pattern of ``value`` (a float32 value for ``f32``), as an integer.

    >>> hex(float_bits(-1.0, "f64")), hex(float_bits(0.5, "f32"))
    ('0xbff0000000000000', '0x3f000000')
    """
    if kind == "f64":
        bits: int = struct.unpack("<Q", struct.pack("<d", value))[0]
        return bits
    return _float32_bits(value)


def float_key(value: float, kind: Literal["f64", "f32"]) -> int:
    """The unsigned key of a non-NaN float whose integer order is the floating-point order.

    A positive pattern gets the sign bit set, a negative one is complemented,
    and ``-0.0`` takes the key of ``0.0``; so ``x <= t`` iff ``key(x) <= key(t)``
    for every non-NaN ``x``. The C bits variant computes the same key.

    >>> float_key(-0.0, "f64") == float_key(0.0, "f64") == 2**63
    True
    >>> float_key(-1.0, "f32") < float_key(-0.5, "f32") < float_key(1e-45, "f32")
    True
    """
    width = 64 if kind == "f64" else 32
    bits = 0 if value == 0 else float_bits(value, kind)
    sign = 1 << (width - 1)
    return (~bits & (2 * sign - 1)) if bits & sign else bits | sign


@dataclass(frozen=True, slots=True)
class FixedThreshold:
    """How a float64 threshold ``t`` is decided on Qm.n inputs ``q`` (int32).

    ``always`` is True (every input goes ``le``), False (every input goes
    ``gt``) or None, and then ``q <= value`` decides, ``value`` being an int32.
    """

    always: bool | None
    value: int


def fixed_threshold(threshold: float, c_type: CType) -> FixedThreshold:
    """Turn a float64 threshold into an integer one, exact for every int32 input.

    For an integer ``q``, ``q / 2**n <= t`` iff ``q <= t * 2**n`` iff
    ``q <= floor(t * 2**n)``; the floor is taken on the exact rational value
    of ``t``, never on a rounded product. When the floor is at least
    ``INT32_MAX`` every input passes, and below ``INT32_MIN`` none does.

    >>> fixed_threshold(0.1, parse_c_type("fixed:Q16.16"))
    FixedThreshold(always=None, value=6553)
    >>> fixed_threshold(-1e10, parse_c_type("fixed:Q16.16")).always
    False
    """
    floor = math.floor(Fraction(threshold) * 2**c_type.fraction_bits)
    if floor >= INT32_MAX:
        return FixedThreshold(True, INT32_MAX)
    if floor < INT32_MIN:
        return FixedThreshold(False, INT32_MIN)
    return FixedThreshold(None, floor)


@dataclass(frozen=True, slots=True)
class FixedAction:
    """An action in Qm.n: the int32 ``value`` nearest to ``action * 2**n`` (ties to even)."""

    value: int
    exact: bool


def fixed_action(action: float, c_type: CType) -> FixedAction:
    """The Qm.n integer nearest to ``action`` (ties to even).

    Raises
    ------
    ExportError
        When the action lies outside the range of Qm.n.
    """
    scaled = Fraction(action) * 2**c_type.fraction_bits
    value = round(scaled)
    if not INT32_MIN <= value <= INT32_MAX:
        low = Fraction(INT32_MIN, 2**c_type.fraction_bits)
        high = Fraction(INT32_MAX, 2**c_type.fraction_bits)
        raise ExportError(
            f"action must lie in the {c_type} range [{float(low)!r}, {float(high)!r}], "
            f"got {action!r}"
        )
    return FixedAction(value, value == scaled)


def smt_rational(value: float) -> str:
    """An exact SMT-LIB Real term for a float64: ``(/ 3602879701896397 36028797018963968)``.

    Always a quotient, integers too (``(/ 3 1)``): a bare numeral is an Int to
    z3, and a decimal is an exact decimal fraction, not the double. Negative
    values use ``(- x)``.

    >>> smt_rational(0.5), smt_rational(-3.0), smt_rational(-0.0)
    ('(/ 1 2)', '(- (/ 3 1))', '(/ 0 1)')
    """
    fraction = Fraction(value)
    magnitude = abs(fraction)
    text = f"(/ {magnitude.numerator} {magnitude.denominator})"
    return f"(- {text})" if fraction < 0 else text


def smt_fp64(value: float) -> str:
    """The exact SMT-LIB FloatingPoint 11 53 literal of a float64, by its bit pattern.

    >>> smt_fp64(1.0)
    '(fp #b0 #b01111111111 #x0000000000000)'
    """
    (bits,) = struct.unpack("<Q", struct.pack("<d", value))
    sign = bits >> 63
    exponent = (bits >> 52) & 0x7FF
    significand = bits & ((1 << 52) - 1)
    return f"(fp #b{sign} #b{exponent:011b} #x{significand:013x})"
