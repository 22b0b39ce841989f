"""The float states of a box, every one of them: proofs by exhaustion for ``verify reach``.

A box of reals holds infinitely many states, but an environment stores its
state in floats, so a box of *stored* states holds finitely many: a
MountainCar state after gymnasium's first step is two float32 values, and
a tiny box of initial states holds few float64 values. When the affine
proof of a box stalls, :mod:`romanesco.verify.reach` counts the float
states of the box (or of the bounds of its reached sets after ``k`` steps)
with :func:`lattice_size` and, when they are few enough, rolls each of
:func:`lattice` out with the exact kernel: a proof by exhaustion.

Tiny velocities make a float32 box hold billions of states (a valley
bottom's velocities of ``1e-8`` hold ``1.7e9`` float32 values), but
MountainCar's step is monotone in the velocity for a fixed position (every
operation of it is, for the one action a velocity range takes), so a *run*
of consecutive float32 velocities at one float32 position steps to a run:
the kernel's values at the run's two ends bound every one in between.
:mod:`romanesco.verify.reach` rolls such runs out exactly (see
``_roll_runs``), one per float32 position, which enumerates every position
and covers every velocity.

The floats of a range are enumerated through their ordered integer codes
(the bits of a non-negative float grow with its value; a negative float's
code is minus its magnitude's), so a count is a subtraction and the values
are a ``numpy`` range; ``-0.0`` is listed beside ``+0.0`` when the range
holds zero, since a kernel may tell them apart.

Examples
--------
>>> float_count(1.0, 1.0 + 2**-21, "float32")
5
>>> [float(v) for v in float_values(-2**-149, 2**-149, "float32")]
[-1.401298464324817e-45, -0.0, 0.0, 1.401298464324817e-45]
>>> lattice_size([(1.0, 1.0 + 2**-51), (0.5, 0.5)], "float64")
3
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = [
    "below32",
    "codes32",
    "float_count",
    "float_values",
    "lattice",
    "lattice_size",
    "values32",
]

_TYPES: dict[str, tuple[Any, Any]] = {
    "float32": (np.float32, np.int32),
    "float64": (np.float64, np.int64),
}


def _code(value: Any, kind: str) -> int:
    """The ordered integer code of a float (``-0.0`` and ``+0.0`` share 0)."""
    _, integer = _TYPES[kind]
    bits = int(np.array(value).view(integer))
    sign = np.iinfo(integer).min
    return bits if bits >= 0 else -(bits - sign)


def _inner(lo: float, hi: float, kind: str) -> tuple[Any, Any] | None:
    """The least and greatest float of the format within ``[lo, hi]``, or None."""
    if math.isnan(lo) or math.isnan(hi) or lo > hi:
        return None
    floating, _ = _TYPES[kind]
    low, high = floating(lo), floating(hi)
    if float(low) < lo:
        low = np.nextafter(low, floating(np.inf))
    if float(high) > hi:
        high = np.nextafter(high, floating(-np.inf))
    if not (np.isfinite(low) and np.isfinite(high)) or low > high:
        return None
    return low, high


def float_count(lo: float, hi: float, kind: str) -> int:
    """How many floats of ``kind`` (``float32``/``float64``) lie in ``[lo, hi]``, both zeros."""
    inner = _inner(lo, hi, kind)
    if inner is None:
        return 0
    low, high = inner
    zero = 1 if low <= 0.0 <= high else 0
    return _code(high, kind) - _code(low, kind) + 1 + zero


def float_values(lo: float, hi: float, kind: str) -> np.ndarray:
    """Every float of ``kind`` in ``[lo, hi]``, ascending (``-0.0`` before ``0.0``), as float64."""
    inner = _inner(lo, hi, kind)
    if inner is None:
        return np.zeros(0)
    floating, integer = _TYPES[kind]
    low, high = inner
    codes = np.arange(_code(low, kind), _code(high, kind) + 1, dtype=np.int64)
    sign = int(np.iinfo(integer).min)
    bits = np.where(codes >= 0, codes, sign - codes)
    negative_zero = np.array([sign], dtype=np.int64)
    zero = np.flatnonzero(codes == 0)
    if zero.size:
        bits = np.insert(bits, zero[0], negative_zero)
    return bits.astype(integer).view(floating).astype(np.float64)


def lattice_size(ranges: Sequence[tuple[float, float]], kind: str) -> int:
    """The number of float points of ``kind`` in the box ``ranges`` (one range per variable)."""
    return math.prod(float_count(lo, hi, kind) for lo, hi in ranges)


def lattice(ranges: Sequence[tuple[float, float]], kind: str) -> np.ndarray:
    """Every float point of ``kind`` in the box ``ranges``, one row each."""
    axes = [float_values(lo, hi, kind) for lo, hi in ranges]
    grid = np.meshgrid(*axes, indexing="ij")
    return np.stack([g.ravel() for g in grid], axis=1)


def codes32(values: np.ndarray) -> np.ndarray:
    """The ordered integer codes of float32 values (held as float64); both zeros give 0."""
    bits = np.asarray(values, dtype=np.float64).astype(np.float32).view(np.int32).astype(np.int64)
    return np.where(bits >= 0, bits, -(bits - np.iinfo(np.int32).min))


def values32(codes: np.ndarray) -> np.ndarray:
    """The float32 values (as float64) of ordered codes; code 0 is ``+0.0``."""
    codes = np.asarray(codes, dtype=np.int64)
    bits = np.where(codes >= 0, codes, np.iinfo(np.int32).min - codes)
    return bits.astype(np.int32).view(np.float32).astype(np.float64)


def below32(threshold: float) -> float:
    """The greatest float32 ``<= threshold``."""
    value = np.float32(threshold)
    if float(value) > threshold:
        value = np.nextafter(value, np.float32(-np.inf))
    return float(value)
