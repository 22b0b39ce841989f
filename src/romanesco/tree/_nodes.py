"""The tree IR: :class:`Leaf`, :class:`Split` and their evaluation."""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import TypeAlias

import numpy as np
import numpy.typing as npt

from romanesco.errors import SpecError

__all__ = ["MAX_DEPTH", "Leaf", "Node", "Split", "format_tree"]

#: The deepest tree the IR admits, counted in Splits on a root-to-leaf path.
MAX_DEPTH = 64


def finite_float_or_none(value: object) -> float | None:
    """Return ``value`` as a finite Python float, or None when it is not one.

    Ints and numpy scalars are accepted; bools are not numbers here.
    """
    if isinstance(value, bool | np.bool_) or not isinstance(
        value, int | float | np.integer | np.floating
    ):
        return None
    try:
        number = float(value)
    except OverflowError:
        return None
    return number if math.isfinite(number) else None


def index_or_none(value: object) -> int | None:
    """Return ``value`` as a non-negative Python int, or None when it is not one."""
    if isinstance(value, bool | np.bool_) or not isinstance(value, int | np.integer):
        return None
    return int(value) if value >= 0 else None


@dataclass(frozen=True, slots=True)
class Leaf:
    """A leaf: the policy outputs ``action``.

    Parameters
    ----------
    action : float
        A finite number, stored as a Python float.

    Examples
    --------
    >>> Leaf(1).act([0.3, -2.0])
    1.0
    """

    action: float

    def __post_init__(self) -> None:
        action = finite_float_or_none(self.action)
        if action is None:
            raise SpecError(f"action must be a finite float, got {self.action!r}")
        object.__setattr__(self, "action", action)

    @property
    def size(self) -> int:
        """Number of Split nodes: 0."""
        return 0

    @property
    def depth(self) -> int:
        """Longest root-to-leaf count of Splits: 0."""
        return 0

    @property
    def n_features_required(self) -> int:
        """Shortest observation the tree can read: 0."""
        return 0

    def nodes(self) -> Iterator[Node]:
        """Yield the nodes in preorder: just this leaf."""
        yield self

    def act(self, obs: npt.ArrayLike) -> float:
        """Return the action for one observation (see :meth:`Split.act`)."""
        return _act(self, obs)

    def act_batch(self, obs: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """Return the actions for a batch of observations (see :meth:`Split.act_batch`)."""
        return _act_batch(self, obs)

    def __str__(self) -> str:
        return format_tree(self)


@dataclass(frozen=True, slots=True)
class Split:
    """An internal node: ``obs[feature] <= threshold`` goes to ``le``, otherwise to ``gt``.

    A NaN feature value therefore goes to ``gt``. There is no tolerance.

    Parameters
    ----------
    feature : int
        Index into the observation, >= 0.
    threshold : float
        A finite number, stored as a Python float.
    le, gt : Node
        The subtrees for ``obs[feature] <= threshold`` and for its negation.

    Raises
    ------
    SpecError
        If an argument is malformed or the tree would be deeper than
        :data:`MAX_DEPTH`.

    Examples
    --------
    >>> tree = Split(0, 0.5, Leaf(-1.0), Leaf(1.0))
    >>> tree.act([0.5]), tree.act([float("nan")])
    (-1.0, 1.0)
    >>> tree.size, tree.depth
    (1, 1)
    """

    feature: int
    threshold: float
    le: Node
    gt: Node

    def __post_init__(self) -> None:
        feature = index_or_none(self.feature)
        if feature is None:
            raise SpecError(f"feature must be a non-negative int, got {self.feature!r}")
        threshold = finite_float_or_none(self.threshold)
        if threshold is None:
            raise SpecError(f"threshold must be a finite float, got {self.threshold!r}")
        for name, child in (("le", self.le), ("gt", self.gt)):
            if not isinstance(child, Leaf | Split):
                raise SpecError(f"{name} must be a Leaf or a Split, got {child!r}")
        if self.depth > MAX_DEPTH:
            raise SpecError(f"depth must be <= {MAX_DEPTH}, got {self.depth}")
        object.__setattr__(self, "feature", feature)
        object.__setattr__(self, "threshold", threshold)

    @property
    def size(self) -> int:
        """Number of Split nodes in the tree."""
        return 1 + self.le.size + self.gt.size

    @property
    def depth(self) -> int:
        """Longest root-to-leaf count of Splits."""
        return 1 + max(self.le.depth, self.gt.depth)

    @property
    def n_features_required(self) -> int:
        """Shortest observation the tree can read: one more than its largest feature index."""
        return max(self.feature + 1, self.le.n_features_required, self.gt.n_features_required)

    def nodes(self) -> Iterator[Node]:
        """Yield the nodes in preorder: this split, then ``le``'s nodes, then ``gt``'s.

        Examples
        --------
        >>> [node.size for node in Split(0, 0.0, Leaf(1.0), Leaf(2.0)).nodes()]
        [1, 0, 0]
        """
        yield self
        yield from self.le.nodes()
        yield from self.gt.nodes()

    def act(self, obs: npt.ArrayLike) -> float:
        """Return the action for one observation.

        Parameters
        ----------
        obs : array_like, shape (d,)
            One observation; its values are converted to float64 first, so a
            float32 observation is compared exactly.

        Returns
        -------
        float
            The action of the leaf the observation reaches.

        Examples
        --------
        >>> Split(1, -0.25, Leaf(0.0), Leaf(2.0)).act([9.0, -0.25])
        0.0
        """
        return _act(self, obs)

    def act_batch(self, obs: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """Return the actions for a batch of observations.

        Row ``i`` of the result equals ``self.act(obs[i])`` bit for bit.

        Parameters
        ----------
        obs : array_like, shape (n, d)
            One observation per row, converted to float64 first.

        Returns
        -------
        ndarray of float64, shape (n,)

        Examples
        --------
        >>> Split(0, 0.5, Leaf(-1.0), Leaf(1.0)).act_batch([[0.0], [0.7], [float("nan")]])
        array([-1.,  1.,  1.])
        """
        return _act_batch(self, obs)

    def __str__(self) -> str:
        return format_tree(self)


Node: TypeAlias = Leaf | Split


def _act(node: Node, obs: npt.ArrayLike) -> float:
    values = np.asarray(obs, dtype=np.float64)
    if values.ndim != 1:
        raise SpecError(f"obs must be one observation (1-D), got shape {values.shape}")
    _check_length(node, values.shape[0])
    while isinstance(node, Split):
        node = node.le if values[node.feature] <= node.threshold else node.gt
    return node.action


def _act_batch(node: Node, obs: npt.ArrayLike) -> npt.NDArray[np.float64]:
    values = np.asarray(obs, dtype=np.float64)
    if values.ndim != 2:
        raise SpecError(f"obs must be a batch of shape (n, d), got shape {values.shape}")
    _check_length(node, values.shape[1])
    actions = np.empty(values.shape[0], dtype=np.float64)
    _fill(node, values, np.arange(values.shape[0]), actions)
    return actions


def _fill(
    node: Node,
    values: npt.NDArray[np.float64],
    rows: npt.NDArray[np.intp],
    actions: npt.NDArray[np.float64],
) -> None:
    if isinstance(node, Leaf):
        actions[rows] = node.action
        return
    goes_le = values[rows, node.feature] <= node.threshold
    _fill(node.le, values, rows[goes_le], actions)
    _fill(node.gt, values, rows[~goes_le], actions)


def _check_length(node: Node, length: int) -> None:
    if length < node.n_features_required:
        raise SpecError(
            f"obs has {length} features, but the tree reads feature {node.n_features_required - 1}"
        )


def format_tree(node: Node, feature_names: Sequence[str] | None = None) -> str:
    """Render a tree as indented if/else text with repr-exact numbers.

    Parameters
    ----------
    node : Node
        The tree.
    feature_names : sequence of str, optional
        Names to print instead of ``obs[i]``; at least ``node.n_features_required``.

    Returns
    -------
    str
        One line per node, four spaces per level, no trailing newline.

    Examples
    --------
    >>> tree = Split(1, 0.1, Leaf(-1.0), Leaf(1.0))
    >>> print(format_tree(tree, ["position", "velocity"]))
    if velocity <= 0.1:
        action -1.0
    else:
        action 1.0
    """
    if feature_names is not None and len(feature_names) < node.n_features_required:
        raise SpecError(
            f"feature_names must name at least {node.n_features_required} features, "
            f"got {len(feature_names)}"
        )
    lines: list[str] = []
    _format(node, feature_names, 0, lines)
    return "\n".join(lines)


def _format(node: Node, feature_names: Sequence[str] | None, level: int, lines: list[str]) -> None:
    indent = "    " * level
    if isinstance(node, Leaf):
        lines.append(f"{indent}action {node.action!r}")
        return
    name = f"obs[{node.feature}]" if feature_names is None else feature_names[node.feature]
    lines.append(f"{indent}if {name} <= {node.threshold!r}:")
    _format(node.le, feature_names, level + 1, lines)
    lines.append(f"{indent}else:")
    _format(node.gt, feature_names, level + 1, lines)
