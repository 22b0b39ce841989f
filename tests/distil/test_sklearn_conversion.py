"""scikit-learn's regression trees convert exactly: same leaf, same value, on float32 inputs."""

from __future__ import annotations

import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from sklearn.tree import DecisionTreeRegressor

from romanesco.distil import tree_from_sklearn
from romanesco.distil._sklearn import require_sklearn
from romanesco.errors import RomanescoError
from romanesco.teacher import MissingExtraError


def _probes(fitted: DecisionTreeRegressor, rng: np.random.Generator, width: int) -> np.ndarray:
    """Random float32 rows, and rows at and beside every threshold as float32 sees it."""
    rows = [rng.normal(0.0, 2.0, size=(200, width)).astype(np.float32)]
    tree = fitted.tree_
    for node in range(tree.node_count):
        if tree.children_left[node] == tree.children_right[node]:
            continue
        t = tree.threshold[node]
        below = np.float32(t)  # the float32 nearest the float64 threshold, on either side
        for value in (below, np.nextafter(below, np.float32(-np.inf)),
                      np.nextafter(below, np.float32(np.inf))):  # fmt: skip
            row = rng.normal(0.0, 2.0, size=(1, width)).astype(np.float32)
            row[0, tree.feature[node]] = value
            rows.append(row)
    return np.concatenate(rows)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), depth=st.integers(1, 6), leaves=st.integers(2, 20),
       width=st.integers(1, 4), n=st.integers(2, 300), coarse=st.booleans())  # fmt: skip
def test_converted_tree_decides_as_sklearn_on_float32(
    seed: int, depth: int, leaves: int, width: int, n: int, coarse: bool
) -> None:
    rng = np.random.default_rng(seed)
    x = rng.normal(0.0, 2.0, size=(n, width))
    if coarse:  # many ties and repeated values, as a rollout's observations have
        x = np.round(x, 1)
    y = np.sin(3.0 * x[:, 0]) + rng.normal(0.0, 0.1, size=n)
    fitted = DecisionTreeRegressor(max_depth=depth, max_leaf_nodes=leaves, random_state=0).fit(x, y)
    tree = tree_from_sklearn(fitted)
    assert tree.depth <= depth and tree.size <= leaves - 1
    assert tree.size == fitted.tree_.node_count // 2
    probes = _probes(fitted, rng, width)
    expected = fitted.predict(probes)
    assert tree.act_batch(probes).tobytes() == expected.tobytes()
    # The training rows themselves, which scikit-learn reads as float32.
    x32 = x.astype(np.float32)
    assert tree.act_batch(x32).tobytes() == fitted.predict(x32).tobytes()


def test_unfitted_and_multi_output_are_refused() -> None:
    with pytest.raises(RomanescoError, match="must be a fitted DecisionTreeRegressor"):
        tree_from_sklearn(DecisionTreeRegressor())
    two = DecisionTreeRegressor(max_depth=1).fit([[0.0], [1.0]], [[0.0, 1.0], [1.0, 0.0]])
    with pytest.raises(RomanescoError, match="must have one output, got 2"):
        tree_from_sklearn(two)


def test_missing_scikit_learn_names_the_extra(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "sklearn.tree", None)  # import then raises ImportError
    with pytest.raises(MissingExtraError, match=r"install the distil extra: .*romanesco\[distil\]"):
        require_sklearn()
