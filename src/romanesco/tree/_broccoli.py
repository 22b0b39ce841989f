"""Exact conversion of Broccoli's tolerant ``x >= t`` predicate to the canonical form.

Broccoli sends ``x`` to its true branch when ``x > t or |x - t| < 1e-6``. That
test is monotone in ``x``, so it equals ``x >= u`` for ``u`` the smallest
float64 that passes, and for every non-NaN ``x``, ``x >= u`` equals
``not (x <= prev(u))``. The canonical threshold is ``prev(u)``, found by
bisection over the ordered float64 bit patterns; subtracting 1e-6 from ``t``
rounds and would misplace it by an ulp or more.
"""

from __future__ import annotations

import math
import struct

from romanesco._broccoli import TOLERANCE
from romanesco.errors import SpecError
from romanesco.tree._nodes import Node, Split, finite_float_or_none

__all__ = ["broccoli_ge", "broccoli_split", "broccoli_threshold"]

_MAGNITUDE = 0x7FFF_FFFF_FFFF_FFFF
# Floats :func:`broccoli_threshold` walks from its guess before it bisects.
_WALK = 64


def broccoli_ge(value: float, threshold: float) -> bool:
    """Broccoli's predicate ``value >= threshold`` with its 1e-6 tolerance, in float64.

    Examples
    --------
    >>> broccoli_ge(0.4999995, 0.5), broccoli_ge(0.4999985, 0.5)
    (True, False)
    """
    value, threshold = float(value), float(threshold)
    return value > threshold or abs(value - threshold) < TOLERANCE


def broccoli_threshold(threshold: float) -> float:
    """Return the canonical threshold equivalent to Broccoli's ``x >= threshold``.

    The result ``c`` satisfies ``broccoli_ge(x, threshold) == (not (x <= c))``
    for every non-NaN float64 ``x``, and ``math.nextafter(c, math.inf)`` is the
    smallest float64 that passes Broccoli's test.

    Raises
    ------
    SpecError
        If ``threshold`` is not finite, or is the most negative float64, whose
        canonical threshold would be ``-inf``.

    Examples
    --------
    >>> broccoli_threshold(0.0)
    -1e-06
    >>> broccoli_threshold(1e300) == math.nextafter(1e300, -math.inf)
    True
    """
    number = finite_float_or_none(threshold)
    if number is None:
        raise SpecError(f"threshold must be a finite float, got {threshold!r}")
    # The test is monotone in x (x > t, or t - x, which falls as x rises, below the
    # tolerance), so the answer is the greatest float that fails it. It lies within a
    # few floats of t - TOLERANCE: walk there from that guess.
    guess = number - TOLERANCE
    for _ in range(_WALK):
        if not math.isfinite(guess) or broccoli_ge(guess, number):
            break
        above = math.nextafter(guess, math.inf)
        if broccoli_ge(above, number):
            return guess
        guess = above
    for _ in range(_WALK):
        below = math.nextafter(guess, -math.inf)
        if not math.isfinite(below) or not broccoli_ge(guess, number):
            break
        if not broccoli_ge(below, number):
            return below
        guess = below
    # Otherwise bisect. Invariant: the float at key `failing` fails the test, the one at
    # `passing` passes.
    failing, passing = _key(-math.inf), _key(number)
    while passing - failing > 1:
        middle = (failing + passing) // 2
        if broccoli_ge(_from_key(middle), number):
            passing = middle
        else:
            failing = middle
    canonical = _from_key(failing)
    if not math.isfinite(canonical):
        raise SpecError(
            f"threshold must be greater than the most negative float64, got {threshold!r}"
        )
    return canonical


def broccoli_split(feature: int, threshold: float, true_branch: Node, false_branch: Node) -> Split:
    """Return the canonical Split for a Broccoli node testing ``obs[feature] >= threshold``.

    Broccoli takes ``true_branch`` when :func:`broccoli_ge` holds; the Split
    sends exactly those observations to ``gt``. A NaN feature value, which
    Broccoli's environments never produce, is the one exception: Broccoli
    takes ``false_branch``, the Split ``gt``.

    Examples
    --------
    >>> from romanesco.tree import Leaf
    >>> broccoli_split(0, 0.0, true_branch=Leaf(1.0), false_branch=Leaf(-1.0))
    Split(feature=0, threshold=-1e-06, le=Leaf(action=-1.0), gt=Leaf(action=1.0))
    """
    return Split(feature, broccoli_threshold(threshold), le=false_branch, gt=true_branch)


def _key(value: float) -> int:
    """Map a non-NaN float64 to an int whose order is the floats' order (+-0.0 map to 0)."""
    (bits,) = struct.unpack("<q", struct.pack("<d", value))
    return bits if bits >= 0 else -(bits & _MAGNITUDE)


def _from_key(key: int) -> float:
    """Invert :func:`_key`; key 0 gives +0.0."""
    (value,) = struct.unpack("<d", struct.pack("<q", abs(key)))
    return value if key >= 0 else -value
