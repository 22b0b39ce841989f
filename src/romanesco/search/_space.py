"""The search space and its canonical enumeration order.

Every tree of depth <= D with <= N splits, thresholds from a
:class:`PredicateGrid`, leaf actions from an :class:`ActionSet`. The canonical
order, which breaks ties between equally good trees, is lexicographic in

1. the number of splits (fewer first);
2. the shape, in the order :func:`shapes` lists them;
3. the features of the splits, in preorder, ascending;
4. the actions of the leaves, left to right, ascending;
5. the thresholds of the splits, in preorder, ascending.

The naive search walks exactly this order; the pruned search walks it too,
only skipping trees whose trace equals that of a tree it already rolled out.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator
from dataclasses import dataclass
from functools import cache
from typing import NamedTuple

import numpy as np

from romanesco.errors import SpecError
from romanesco.search._actions import ActionSet
from romanesco.search._grid import PredicateGrid
from romanesco.tree import MAX_DEPTH, Leaf, Node, Split

__all__ = ["SearchSpace", "Shape", "shapes"]

# A nested shape: None is a leaf, (le, gt) a split.
_Nested = tuple["_Nested", "_Nested"] | None


class Shape(NamedTuple):
    """A tree skeleton in preorder.

    ``le[j]`` and ``gt[j]`` are the children of split ``j``: a split index
    ``>= 0``, or ``-(i + 1)`` for leaf ``i`` (leaves numbered left to right).
    (A named tuple: its class is made in a sixth of a frozen dataclass's time.)
    """

    le: tuple[int, ...]
    gt: tuple[int, ...]

    @property
    def size(self) -> int:
        return len(self.le)

    @property
    def n_leaves(self) -> int:
        return self.size + 1

    def build(
        self, features: tuple[int, ...], thresholds: tuple[float, ...], actions: tuple[float, ...]
    ) -> Node:
        """The tree with these split features and thresholds and these leaf actions."""

        def node(code: int) -> Node:
            if code < 0:
                return Leaf(actions[-code - 1])
            return Split(features[code], thresholds[code], node(self.le[code]), node(self.gt[code]))

        return node(0) if self.size else Leaf(actions[0])


@cache
def _nested(size: int, depth: int) -> tuple[_Nested, ...]:
    if size == 0:
        return (None,)
    if depth == 0:
        return ()
    out: list[_Nested] = []
    for le_size in range(size):
        for le in _nested(le_size, depth - 1):
            for gt in _nested(size - 1 - le_size, depth - 1):
                out.append((le, gt))
    return tuple(out)


def _flatten(nested: _Nested) -> Shape:
    le: list[int] = []
    gt: list[int] = []
    leaves = 0

    def visit(node: _Nested) -> int:
        nonlocal leaves
        if node is None:
            leaves += 1
            return -leaves
        index = len(le)
        le.append(0)
        gt.append(0)
        le[index] = visit(node[0])
        gt[index] = visit(node[1])
        return index

    visit(nested)
    return Shape(tuple(le), tuple(gt))


def shapes(max_depth: int, max_nodes: int) -> tuple[Shape, ...]:
    """Every shape of depth <= ``max_depth`` with <= ``max_nodes`` splits, in canonical order.

    Shapes of one size are listed by the size of their ``le`` subtree,
    smallest first, then recursively in the same order.

    Examples
    --------
    >>> [s.size for s in shapes(2, 3)]
    [0, 1, 2, 2, 3]
    """
    return tuple(
        _flatten(nested) for size in range(max_nodes + 1) for nested in _nested(size, max_depth)
    )


@dataclass(frozen=True, slots=True)
class SearchSpace:
    """Trees of depth <= ``depth`` with <= ``max_nodes`` splits over a grid and actions."""

    grid: PredicateGrid
    actions: ActionSet
    depth: int
    max_nodes: int

    def __post_init__(self) -> None:
        if not isinstance(self.depth, int) or not 0 <= self.depth <= MAX_DEPTH:
            raise SpecError(f"depth must be an integer in [0, {MAX_DEPTH}], got {self.depth!r}")
        if not isinstance(self.max_nodes, int) or self.max_nodes < 0:
            raise SpecError(f"max_nodes must be an integer >= 0, got {self.max_nodes!r}")

    @property
    def shapes(self) -> tuple[Shape, ...]:
        # A shape with splits is only in the space if some feature has thresholds.
        limit = self.max_nodes if self.grid.usable_features else 0
        return shapes(self.depth, min(limit, 2**self.depth - 1))

    def feature_assignments(self, shape: Shape) -> Iterator[tuple[int, ...]]:
        return itertools.product(self.grid.usable_features, repeat=shape.size)

    def count(self) -> int:
        """Number of trees in the space."""
        n_actions = len(self.actions.values)
        total = 0
        for shape in self.shapes:
            for features in self.feature_assignments(shape):
                thresholds = np.prod([len(self.grid.thresholds[f]) for f in features], dtype=object)
                total += int(thresholds) * n_actions**shape.n_leaves
        return total

    def trees(self) -> Iterator[Node]:
        """Every tree of the space in canonical order (for small spaces and tests)."""
        for shape in self.shapes:
            for features in self.feature_assignments(shape):
                for actions in itertools.product(self.actions.values, repeat=shape.n_leaves):
                    grids = [self.grid.thresholds[f] for f in features]
                    for thresholds in itertools.product(*grids):
                        yield shape.build(features, thresholds, actions)
