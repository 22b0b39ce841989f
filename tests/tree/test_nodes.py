"""The IR: validation, size and depth, exact evaluation, text rendering."""

from __future__ import annotations

import dataclasses
import math
import pickle

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from romanesco.errors import SpecError
from romanesco.tree import MAX_DEPTH, Leaf, Node, Split, format_tree

from .strategies import exactly, probe_values, trees


def reference_act(node: Node, obs: list[float]) -> float:
    """The canonical predicate in plain Python floats, as an oracle."""
    if isinstance(node, Leaf):
        return node.action
    return reference_act(node.le if obs[node.feature] <= node.threshold else node.gt, obs)


def chain(depth: int) -> Node:
    node: Node = Leaf(0.0)
    for _ in range(depth):
        node = Split(0, 0.0, node, Leaf(1.0))
    return node


SMALL = Split(
    0,
    0.5,
    Leaf(1.0),
    Split(2, -0.25, Split(1, 0.0, Leaf(-1.0), Leaf(-0.0)), Leaf(0.1)),
)


def test_numbers_are_stored_as_python_floats_and_ints() -> None:
    leaf = Leaf(np.float32(0.1))  # type: ignore[arg-type]
    split = Split(np.int64(2), 1, leaf, leaf)  # type: ignore[arg-type]
    assert type(leaf.action) is float
    assert leaf.action.hex() == float(np.float32(0.1)).hex()
    assert type(split.feature) is int
    assert split.feature == 2
    assert type(split.threshold) is float
    assert split.threshold.hex() == "0x1.0000000000000p+0"


@pytest.mark.parametrize(
    ("action", "message"),
    [
        (math.nan, "action must be a finite float, got nan"),
        (math.inf, "action must be a finite float, got inf"),
        (np.float64(-np.inf), "action must be a finite float, got np.float64(-inf)"),
        (True, "action must be a finite float, got True"),
        ("1.0", "action must be a finite float, got '1.0'"),
        (None, "action must be a finite float, got None"),
        (10**400, f"action must be a finite float, got {10**400!r}"),
    ],
)
def test_leaf_refuses_non_finite_or_non_numeric_actions(action: object, message: str) -> None:
    with pytest.raises(SpecError, match=exactly(message)):
        Leaf(action)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        ((-1, 0.0), "feature must be a non-negative int, got -1"),
        ((True, 0.0), "feature must be a non-negative int, got True"),
        ((1.0, 0.0), "feature must be a non-negative int, got 1.0"),
        ((0, math.nan), "threshold must be a finite float, got nan"),
        ((0, -math.inf), "threshold must be a finite float, got -inf"),
        ((0, False), "threshold must be a finite float, got False"),
    ],
)
def test_split_refuses_bad_feature_or_threshold(
    arguments: tuple[object, object], message: str
) -> None:
    with pytest.raises(SpecError, match=exactly(message)):
        Split(*arguments, Leaf(0.0), Leaf(1.0))  # type: ignore[arg-type]


def test_split_refuses_children_that_are_not_nodes() -> None:
    with pytest.raises(SpecError, match=exactly("gt must be a Leaf or a Split, got 1.0")):
        Split(0, 0.0, Leaf(0.0), 1.0)  # type: ignore[arg-type]


def test_depth_is_capped() -> None:
    assert chain(MAX_DEPTH).depth == 64
    with pytest.raises(SpecError, match=exactly("depth must be <= 64, got 65")):
        Split(0, 0.0, chain(MAX_DEPTH), Leaf(1.0))


def test_nodes_are_frozen_slotted_hashable_and_picklable() -> None:
    with pytest.raises(dataclasses.FrozenInstanceError):
        SMALL.threshold = 0.0  # type: ignore[misc]
    assert not hasattr(SMALL, "__dict__")
    assert hash(SMALL) == hash(pickle.loads(pickle.dumps(SMALL)))
    assert pickle.loads(pickle.dumps(SMALL)) == SMALL


def test_size_depth_and_features_required() -> None:
    assert (Leaf(3.0).size, Leaf(3.0).depth, Leaf(3.0).n_features_required) == (0, 0, 0)
    assert (SMALL.size, SMALL.depth, SMALL.n_features_required) == (3, 3, 3)
    lopsided = Split(4, 0.0, Leaf(0.0), Split(1, 0.0, Leaf(0.0), Leaf(0.0)))
    assert (lopsided.size, lopsided.depth, lopsided.n_features_required) == (2, 2, 5)
    balanced = Split(0, 0.0, lopsided.gt, lopsided.gt)
    assert (balanced.size, balanced.depth) == (3, 2)


def test_nodes_are_yielded_in_preorder() -> None:
    described = [
        f"split {node.feature}" if isinstance(node, Split) else f"leaf {node.action}"
        for node in SMALL.nodes()
    ]
    assert described == [
        "split 0",
        "leaf 1.0",
        "split 2",
        "split 1",
        "leaf -1.0",
        "leaf -0.0",
        "leaf 0.1",
    ]


@pytest.mark.parametrize(
    ("value", "expected"),
    [
        (0.5, -1.0),  # equal to the threshold: le
        (math.nextafter(0.5, math.inf), 1.0),
        (math.nan, 1.0),  # NaN <= t is false: gt
        (math.inf, 1.0),
        (-math.inf, -1.0),
    ],
)
def test_canonical_predicate(value: float, expected: float) -> None:
    tree = Split(0, 0.5, Leaf(-1.0), Leaf(1.0))
    assert tree.act([value]) == expected
    assert tree.act_batch([[value]]).tolist() == [expected]


def test_signed_zeros_are_equal_for_the_predicate() -> None:
    positive, negative = Split(0, 0.0, Leaf(-1.0), Leaf(1.0)), Split(0, -0.0, Leaf(-1.0), Leaf(1.0))
    for tree in (positive, negative):
        assert tree.act_batch([[0.0], [-0.0], [5e-324]]).tolist() == [-1.0, -1.0, 1.0]


def test_float32_observations_are_compared_exactly() -> None:
    # float32(0.1) is above 0.1; comparing in float32 (numpy's rule for Python scalars) says equal.
    tree = Split(0, 0.1, Leaf(-1.0), Leaf(1.0))
    obs = np.array([[0.1]], dtype=np.float32)
    assert tree.act(obs[0]) == 1.0
    assert tree.act_batch(obs).tolist() == [1.0]


def test_leaf_and_empty_batches() -> None:
    assert Leaf(2.0).act([]) == 2.0
    assert Leaf(-0.0).act_batch(np.zeros((3, 0))).tolist() == [-0.0] * 3
    assert math.copysign(1.0, Leaf(-0.0).act_batch(np.zeros((1, 0)))[0]) == -1.0
    empty = SMALL.act_batch(np.zeros((0, 3)))
    assert empty.shape == (0,)
    assert empty.dtype == np.float64


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (
            lambda: SMALL.act([[0.0, 0.0, 0.0]]),
            "obs must be one observation (1-D), got shape (1, 3)",
        ),
        (lambda: SMALL.act([0.0, 0.0]), "obs has 2 features, but the tree reads feature 2"),
        (
            lambda: SMALL.act_batch([0.0, 0.0, 0.0]),
            "obs must be a batch of shape (n, d), got shape (3,)",
        ),
        (
            lambda: SMALL.act_batch(np.zeros((4, 1))),
            "obs has 1 features, but the tree reads feature 2",
        ),
    ],
)
def test_observations_of_the_wrong_shape_are_refused(call: object, message: str) -> None:
    with pytest.raises(SpecError, match=exactly(message)):
        call()  # type: ignore[operator]


@given(st.data())
def test_act_batch_equals_act_equals_reference_bit_for_bit(data: st.DataObject) -> None:
    tree = data.draw(trees())
    rows = data.draw(st.lists(st.lists(probe_values(tree), min_size=3, max_size=3), max_size=20))
    batch = tree.act_batch(np.array(rows, dtype=np.float64).reshape(len(rows), 3))
    assert batch.dtype == np.float64
    for row, from_batch in zip(rows, batch.tolist(), strict=True):
        assert tree.act(row).hex() == from_batch.hex() == reference_act(tree, row).hex()


def test_str_is_indented_if_else_text() -> None:
    assert str(SMALL) == (
        "if obs[0] <= 0.5:\n"
        "    action 1.0\n"
        "else:\n"
        "    if obs[2] <= -0.25:\n"
        "        if obs[1] <= 0.0:\n"
        "            action -1.0\n"
        "        else:\n"
        "            action -0.0\n"
        "    else:\n"
        "        action 0.1"
    )
    assert str(Leaf(5e-324)) == "action 5e-324"


def test_format_tree_with_names_prints_exact_numbers() -> None:
    tree = Split(1, 0.1 + 0.2, Leaf(-1.0), Leaf(1.0))
    assert format_tree(tree, ["position", "velocity"]) == (
        "if velocity <= 0.30000000000000004:\n    action -1.0\nelse:\n    action 1.0"
    )
    with pytest.raises(
        SpecError, match=exactly("feature_names must name at least 2 features, got 1")
    ):
        format_tree(tree, ["position"])
