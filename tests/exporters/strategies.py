"""Hypothesis strategies and the hand-built tree shared by the exporter and verify tests."""

from __future__ import annotations

import math

from hypothesis import strategies as st

from romanesco.tree import Leaf, Node, Split, TreeDocument

FLOAT32_MAX = float.fromhex("0x1.fffffep+127")

#: Thresholds that have broken exporters: subnormals, +-0, huge magnitudes, 17-digit reprs,
#: values around the float32 range and the Q16.16 grid.
EDGE_THRESHOLDS = [
    0.0,
    -0.0,
    5e-324,
    -5e-324,
    1e-310,
    2.2250738585072014e-308,
    1.7976931348623157e308,
    -1.7976931348623157e308,
    1e300,
    -1e300,
    FLOAT32_MAX,
    math.nextafter(FLOAT32_MAX, math.inf),
    -math.nextafter(FLOAT32_MAX, math.inf),
    1e-45,
    0.1,
    -0.1,
    0.30000000000000004,
    1.0000000000000002,
    0.6666666666666666,
    -2.5,
    32768.0,
    -32768.0,
    32767.999984741211,
    -32768.000015258789,
    1 / 65536,
    math.nextafter(1 / 65536, 0.0),
]

thresholds = st.one_of(
    st.sampled_from(EDGE_THRESHOLDS),
    st.floats(allow_nan=False, allow_infinity=False),
    st.floats(-4.0, 4.0),
)

#: Actions every variant can hold (the Q16.16 range is [-32768, 32768)).
actions = st.one_of(
    st.sampled_from([0.0, -0.0, 1.0, -1.0, 0.1, 5e-324, 1e-45, 0.30000000000000004, -2.0]),
    st.floats(-30000.0, 30000.0),
)


def trees(n_features: int = 3, max_depth: int = 6) -> st.SearchStrategy[Node]:
    """Trees reading features ``0 .. n_features - 1``, at most ``max_depth`` deep."""
    leaves = st.builds(Leaf, actions)
    if max_depth == 0:
        return leaves
    subtrees = trees(n_features, max_depth - 1)
    splits = st.builds(Split, st.integers(0, n_features - 1), thresholds, subtrees, subtrees)
    return st.one_of(leaves, splits, splits)


@st.composite
def documents(draw: st.DrawFn, max_depth: int = 6) -> TreeDocument:
    """Documents with one to three features, names plain or not."""
    count = draw(st.integers(1, 3))
    plain = draw(st.booleans())
    if plain:
        names = tuple(f"feature_{index}" for index in range(count))
    else:
        names = tuple(
            draw(
                st.lists(
                    st.text(min_size=1, max_size=6), min_size=count, max_size=count, unique=True
                )
            )
        )
    return TreeDocument(draw(trees(count, max_depth)), names)


def golden_document() -> TreeDocument:
    """The hand-built tree of the golden files: every kind of threshold an exporter can botch."""
    return TreeDocument(
        Split(
            1,
            0.1,
            Split(0, -0.5, Leaf(-1.0), Leaf(0.30000000000000004)),
            Split(
                1,
                1e300,
                Split(0, -1e300, Leaf(5e-324), Leaf(-0.0)),
                Split(2, 5e-324, Leaf(0.25), Leaf(1.0)),
            ),
        ),
        ("position", "velocity", "angle (rad)"),
    )


def mutation_document() -> TreeDocument:
    """A tree whose thresholds and actions are all distinct and never equal, so each
    literal occurs in the artifacts only where it is meant to."""
    return TreeDocument(
        Split(
            0,
            0.1,
            Split(1, -2.5, Leaf(-1.0), Leaf(0.5)),
            Split(1, 3.75, Leaf(2.0), Leaf(-4.0)),
        ),
        ("position", "velocity"),
    )
