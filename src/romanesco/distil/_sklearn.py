"""scikit-learn's ``DecisionTreeRegressor``, imported when needed, and its exact conversion.

scikit-learn computes on float32 features: it converts ``X`` to float32,
chooses float64 thresholds (midpoints of float32 values) and predicts with
``float32(x) <= threshold``, promoted to float64, which is exact. The
converted tree asks ``x <= threshold`` of the float64 ``x``; for every
float32 input (the observations of the faithful environments are float32
values) that is the same comparison, so the two trees send it to the same
leaf, whose value is scikit-learn's float64 leaf value bit for bit. Two
differences remain, both outside what the environments give: a float64
input that float32 cannot hold is compared as itself here, rounded there;
and NaN goes to ``gt`` here (as in every romanesco tree), while
scikit-learn sends it to the child that saw more training samples.
"""

from __future__ import annotations

import importlib
from types import ModuleType
from typing import Any

from romanesco.errors import RomanescoError
from romanesco.teacher import MissingExtraError
from romanesco.tree import Leaf, Node, Split

__all__ = ["require_sklearn", "tree_from_sklearn"]


def require_sklearn() -> ModuleType:
    """``sklearn.tree``, or :class:`MissingExtraError` naming the extra to install."""
    try:
        return importlib.import_module("sklearn.tree")
    except ImportError as error:
        raise MissingExtraError(
            f"scikit-learn is needed for distil and is not installed ({error}); install the "
            "distil extra: pip install -c constraints.txt 'romanesco[distil]'"
        ) from None


def tree_from_sklearn(estimator: Any) -> Node:
    """The fitted single-output ``DecisionTreeRegressor`` as a romanesco tree.

    Examples
    --------
    >>> import numpy as np
    >>> from sklearn.tree import DecisionTreeRegressor
    >>> fitted = DecisionTreeRegressor(max_depth=1).fit([[0.0], [1.0]], [-1.0, 1.0])
    >>> print(tree_from_sklearn(fitted))
    if obs[0] <= 0.5:
        action -1.0
    else:
        action 1.0
    """
    structure = getattr(estimator, "tree_", None)
    if structure is None:
        raise RomanescoError(f"estimator must be a fitted DecisionTreeRegressor, got {estimator!r}")
    if structure.n_outputs != 1:
        raise RomanescoError(f"estimator must have one output, got {structure.n_outputs}")
    left, right = structure.children_left, structure.children_right
    feature, threshold, value = structure.feature, structure.threshold, structure.value

    def node(index: int) -> Node:
        if left[index] == right[index]:  # scikit-learn's leaves have both children -1
            return Leaf(float(value[index, 0, 0]))
        return Split(
            int(feature[index]),
            float(threshold[index]),
            node(int(left[index])),
            node(int(right[index])),
        )

    return node(0)
