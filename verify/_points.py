"""Boundary points for the differential runs: where an export could go wrong.

Per feature: every threshold the tree tests on it and its two neighbours in
the input domain, plus the domain's special values (+-0, +-inf, NaN, the
extremes, the smallest subnormals; for int32 the ends of the range). Points
combine them across features three ways: each split's values with the other
features set so that the split is reached, one point inside every leaf's
box, and the full product of the per-feature values, or a seeded sample of
it when the product is larger than ``limit``.
"""

from __future__ import annotations

import math
from fractions import Fraction
from typing import Any

import numpy as np
import numpy.typing as npt

from romanesco.tree import Leaf, Node, Split

from ._semantics import Semantics

__all__ = ["boundary_points"]

_INT32_MIN, _INT32_MAX = -(2**31), 2**31 - 1
_F64_SPECIAL = [0.0, -0.0, math.inf, -math.inf, math.nan, 1.7976931348623157e308]
_F64_SPECIAL += [-1.7976931348623157e308, 5e-324, -5e-324]
_F32_MAX = float.fromhex("0x1.fffffep+127")
_F32_TINY = float.fromhex("0x1p-149")
_F32_SPECIAL = [0.0, -0.0, math.inf, -math.inf, math.nan, _F32_MAX, -_F32_MAX, _F32_TINY]
_F32_SPECIAL += [-_F32_TINY]
_I32_SPECIAL = [0, 1, -1, _INT32_MIN, _INT32_MIN + 1, _INT32_MAX, _INT32_MAX - 1]


def _float32(value: float) -> np.float32:
    with np.errstate(over="ignore"):
        return np.float32(value)


def _near(threshold: float, semantics: Semantics) -> list[float | int]:
    """The threshold and its neighbours in the input domain."""
    if semantics.domain in ("f64", "real"):
        return [
            threshold,
            math.nextafter(threshold, -math.inf),
            math.nextafter(threshold, math.inf),
        ]
    if semantics.domain == "f32":
        nearest = _float32(threshold)
        down = np.nextafter(nearest, np.float32(-np.inf))
        up = np.nextafter(nearest, np.float32(np.inf))
        return [
            float(value) for value in (nearest, down, up, np.nextafter(down, np.float32(-np.inf)))
        ]
    scaled = math.floor(Fraction(threshold) * 2**semantics.fraction_bits)
    return [min(max(scaled + step, _INT32_MIN), _INT32_MAX) for step in (-1, 0, 1)]


def _specials(semantics: Semantics) -> list[float | int]:
    if semantics.domain == "f32":
        return list(_F32_SPECIAL)
    if semantics.domain == "i32":
        return list(_I32_SPECIAL)
    if semantics.domain == "real":
        return [value for value in _F64_SPECIAL if math.isfinite(value)]
    return list(_F64_SPECIAL)


def _inside(lower: float | None, upper: float | None, semantics: Semantics) -> float | int:
    """A value of the domain meant to satisfy ``lower < x <= upper`` (a coverage aid only)."""
    if semantics.domain == "i32":
        scale = 2**semantics.fraction_bits
        if upper is not None:
            value = math.floor(Fraction(upper) * scale)
        elif lower is not None:
            value = math.floor(Fraction(lower) * scale) + 1
        else:
            value = 0
        return min(max(value, _INT32_MIN), _INT32_MAX)
    if upper is not None:
        chosen = upper
    elif lower is not None:
        chosen = math.nextafter(lower, math.inf)
    else:
        chosen = 0.0
    if semantics.domain == "f32":
        rounded = float(_float32(chosen))
        if rounded > chosen:
            rounded = float(np.nextafter(np.float32(rounded), np.float32(-np.inf)))
        return rounded if upper is not None else float(_float32(chosen))
    return chosen


def boundary_points(
    root: Node, n_features: int, semantics: Semantics, limit: int = 2048, seed: int = 0
) -> npt.NDArray[Any]:
    """Rows of input values (the domain's dtype), deduplicated bit for bit."""
    with np.errstate(over="ignore"):  # float32 neighbours of FLT_MAX are infinities
        return _boundary_points(root, n_features, semantics, limit, seed)


def _boundary_points(
    root: Node, n_features: int, semantics: Semantics, limit: int, seed: int
) -> npt.NDArray[Any]:
    values: list[list[float | int]] = [_specials(semantics) for _ in range(n_features)]
    for node in root.nodes():
        if isinstance(node, Split) and node.feature < n_features:
            values[node.feature] += _near(node.threshold, semantics)
    columns = [
        [_unkey(key) for key in dict.fromkeys(_key(value) for value in column)] for column in values
    ]
    if semantics.domain == "real":
        columns = [[value for value in column if math.isfinite(value)] for column in columns]
    rows: list[list[float | int]] = []

    def witness(bounds: dict[int, tuple[float | None, float | None]]) -> list[float | int]:
        point: list[float | int] = [0 if semantics.domain == "i32" else 0.0] * n_features
        for feature, (lower, upper) in bounds.items():
            if feature < n_features:
                point[feature] = _inside(lower, upper, semantics)
        return point

    def walk(node: Node, bounds: dict[int, tuple[float | None, float | None]]) -> None:
        base = witness(bounds)
        if isinstance(node, Leaf):
            rows.append(base)
            return
        if node.feature < n_features:
            for value in columns[node.feature]:
                rows.append([*base[: node.feature], value, *base[node.feature + 1 :]])
        lower, upper = bounds.get(node.feature, (None, None))
        below = node.threshold if upper is None else min(upper, node.threshold)
        above = node.threshold if lower is None else max(lower, node.threshold)
        walk(node.le, {**bounds, node.feature: (lower, below)})
        walk(node.gt, {**bounds, node.feature: (above, upper)})

    walk(root, {})
    total = math.prod(len(column) for column in columns) if n_features else 1
    if total <= limit:
        grids = np.meshgrid(*[np.array(column, dtype=object) for column in columns], indexing="ij")
        rows += [list(row) for row in zip(*(grid.ravel() for grid in grids), strict=True)]
    else:
        generator = np.random.default_rng(seed)
        for _ in range(limit):
            rows.append([column[int(generator.integers(len(column)))] for column in columns])
    dtype = {"f64": np.float64, "real": np.float64, "f32": np.float32, "i32": np.int32}[
        semantics.domain
    ]
    if semantics.domain == "real":  # Real has no NaN and no infinities
        rows = [row for row in rows if all(math.isfinite(value) for value in row)]
    points = np.array(rows, dtype=dtype).reshape(len(rows), n_features)
    _, first = np.unique(points.view(np.uint8).reshape(len(rows), -1), axis=0, return_index=True)
    return points[np.sort(first)]


def _key(value: float | int) -> tuple[str, str | int]:
    # Floats are compared by their exact hex text, which tells -0.0 from 0.0 and keeps NaN.
    return ("float", value.hex()) if isinstance(value, float) else ("int", value)


def _unkey(key: tuple[str, str | int]) -> float | int:
    _, value = key
    return float.fromhex(value) if isinstance(value, str) else value
