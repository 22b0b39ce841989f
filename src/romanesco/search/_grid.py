"""Predicate grids: the thresholds a search may put on each feature."""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from romanesco.envs import EnvSpec
from romanesco.errors import SpecError
from romanesco.tree import broccoli_threshold

__all__ = ["PredicateGrid"]

# Broccoli treats L / i within this distance of an integer as that integer.
_INTEGRAL_SLACK = 1e-6


@dataclass(frozen=True, slots=True)
class PredicateGrid:
    """Per feature, a sorted tuple of distinct finite canonical thresholds.

    A split on feature ``f`` tests ``obs[f] <= t`` for ``t`` in
    ``thresholds[f]``; a feature with no thresholds is never split on.

    Specs (:meth:`parse`):

    - ``increment:i1,i2,...`` reproduces the paper: for the feature's range
      ``[lo, hi]`` and increment ``i``, Broccoli's thresholds ``lo + k i`` for
      ``k = 1..K``, with ``K = round(L / i) - 1`` when ``L / i`` is within 1e-6
      of an integer and ``floor(L / i)`` otherwise (``L = hi - lo``), each
      converted exactly to the canonical form. An increment of 0 gives the
      feature no thresholds.
    - ``count:k1,k2,...``: ``k`` evenly spaced interior points of the range,
      ``lo + (hi - lo) j / (k + 1)`` for ``j = 1..k``.
    - ``list:a,b;c;...``: explicit canonical thresholds, features separated
      by ``;`` (an empty entry gives a feature none).

    ``increment:`` and ``count:`` with a single value apply it to every feature.

    Examples
    --------
    >>> from romanesco.envs import make
    >>> grid = PredicateGrid.parse("count:1,0", make("broccoli/mcc").spec)
    >>> grid.thresholds
    ((-0.30000000000000004,), ())
    """

    thresholds: tuple[tuple[float, ...], ...]
    spec: str | None = None

    def __post_init__(self) -> None:
        for feature, values in enumerate(self.thresholds):
            for value in values:
                if not (isinstance(value, float) and math.isfinite(value)):
                    raise SpecError(
                        f"grid thresholds must be finite floats, "
                        f"got {value!r} for feature {feature}"
                    )
            if any(a >= b for a, b in itertools.pairwise(values)):
                raise SpecError(
                    f"grid thresholds of feature {feature} must be sorted and distinct, "
                    f"got {list(values)}"
                )

    @property
    def n_features(self) -> int:
        return len(self.thresholds)

    @property
    def usable_features(self) -> tuple[int, ...]:
        """Features with at least one threshold, ascending."""
        return tuple(f for f, values in enumerate(self.thresholds) if values)

    def padded(self) -> tuple[np.ndarray, np.ndarray]:
        """``(values[F, T_max], sizes[F])`` for the compiled search (padding is +inf)."""
        width = max((len(v) for v in self.thresholds), default=0)
        values = np.full((self.n_features, max(width, 1)), np.inf)
        for f, thresholds in enumerate(self.thresholds):
            values[f, : len(thresholds)] = thresholds
        sizes = np.array([len(v) for v in self.thresholds], dtype=np.int64)
        return values, sizes

    @classmethod
    def parse(cls, spec: str, env: EnvSpec) -> PredicateGrid:
        """Build the grid a spec string names, for the environment's features."""
        if not isinstance(spec, str):
            raise SpecError(f"grid must be a spec string, got {spec!r}")
        kind, sep, body = spec.partition(":")
        if not sep or kind not in ("increment", "count", "list"):
            raise SpecError(
                f"grid must look like 'increment:...', 'count:...' or 'list:...', got {spec!r}"
            )
        if kind == "list":
            return cls(_parse_list(spec, body, env), spec=spec)
        numbers = _numbers(spec, body, len(env.features), env)
        if kind == "increment":
            return cls(
                tuple(
                    increment_thresholds(lo, hi, step)
                    for (lo, hi), step in zip(env.ranges, numbers, strict=True)
                ),
                spec=spec,
            )
        counts = []
        for value in numbers:
            if value != int(value):
                raise SpecError(f"grid count must be whole numbers, got {value!r} in {spec!r}")
            counts.append(int(value))
        return cls(
            tuple(
                count_thresholds(lo, hi, count)
                for (lo, hi), count in zip(env.ranges, counts, strict=True)
            ),
            spec=spec,
        )

    def to_json(self) -> dict[str, Any]:
        return {"spec": self.spec, "thresholds": [list(v) for v in self.thresholds]}


def increment_thresholds(low: float, high: float, increment: float) -> tuple[float, ...]:
    """Broccoli's thresholds ``low + k * increment``, converted to canonical form."""
    if increment == 0.0:
        return ()
    length = high - low
    ratio = length / increment
    nearest = round(ratio)
    count = nearest - 1 if abs(ratio - nearest) < _INTEGRAL_SLACK else math.floor(ratio)
    broccoli = [low + k * increment for k in range(1, count + 1)]
    return tuple(sorted({broccoli_threshold(t) for t in broccoli}))


def count_thresholds(low: float, high: float, count: int) -> tuple[float, ...]:
    """``count`` evenly spaced interior points of ``[low, high]``."""
    return tuple(sorted({low + (high - low) * j / (count + 1) for j in range(1, count + 1)}))


def _numbers(spec: str, body: str, n_features: int, env: EnvSpec) -> list[float]:
    parts = body.split(",")
    if len(parts) == 1:
        parts = parts * n_features  # one value for every feature
    if len(parts) != n_features:
        raise SpecError(
            f"grid {spec!r} must give {n_features} values, one per feature of {env.id} "
            f"({', '.join(env.features)}), got {len(parts)}"
        )
    numbers = []
    for part in parts:
        try:
            value = float(part)
        except ValueError:
            raise SpecError(f"grid values must be numbers, got {part!r} in {spec!r}") from None
        if not math.isfinite(value) or value < 0:
            raise SpecError(f"grid values must be finite and >= 0, got {part!r} in {spec!r}")
        numbers.append(value)
    for (lo, hi), feature in zip(env.ranges, env.features, strict=True):
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise SpecError(
                f"grid {spec!r} needs a finite range for feature {feature!r}, got [{lo}, {hi}]"
            )
    return numbers


def _parse_list(spec: str, body: str, env: EnvSpec) -> tuple[tuple[float, ...], ...]:
    chunks = body.split(";")
    if len(chunks) != len(env.features):
        raise SpecError(
            f"grid {spec!r} must give {len(env.features)} ';'-separated threshold lists, "
            f"one per feature of {env.id}, got {len(chunks)}"
        )
    features: list[tuple[float, ...]] = []
    for feature, chunk in enumerate(chunks):
        values: Sequence[float] = []
        if chunk.strip():
            try:
                values = [float(part) for part in chunk.split(",")]
            except ValueError:
                raise SpecError(
                    f"grid thresholds must be numbers, got {chunk!r} for feature {feature} "
                    f"in {spec!r}"
                ) from None
        if not all(math.isfinite(v) for v in values):
            raise SpecError(f"grid thresholds must be finite, got {chunk!r} in {spec!r}")
        if len(set(values)) != len(values):
            raise SpecError(f"grid thresholds of feature {feature} repeat a value in {spec!r}")
        features.append(tuple(sorted(values)))
    return tuple(features)
