"""Hypothesis strategies (trees, documents, probing observations) and helpers for the tree tests."""

from __future__ import annotations

import math
import re

from hypothesis import strategies as st

from romanesco.tree import Leaf, Node, Split, TreeDocument

# Every finite float64, -0.0 and subnormals included, plus the round values grids make.
finite_floats = st.one_of(
    st.floats(allow_nan=False, allow_infinity=False),
    st.sampled_from([0.0, -0.0, 0.5, -0.5, 1.0, -1.0, 0.1, 0.45, 5e-324, -5e-324]),
)


def trees(n_features: int = 3, max_depth: int = 5) -> st.SearchStrategy[Node]:
    """Trees reading features ``0 .. n_features - 1``, at most ``max_depth`` deep."""
    leaves = st.builds(Leaf, finite_floats)
    if max_depth == 0:
        return leaves
    subtrees = trees(n_features, max_depth - 1)
    splits = st.builds(Split, st.integers(0, n_features - 1), finite_floats, subtrees, subtrees)
    return st.one_of(leaves, splits)


@st.composite
def documents(draw: st.DrawFn) -> TreeDocument:
    """Tree documents with one to four distinct feature names."""
    names = draw(st.lists(st.text(min_size=1), min_size=1, max_size=4, unique=True))
    return TreeDocument(draw(trees(len(names))), tuple(names))


def probe_values(root: Node) -> st.SearchStrategy[float]:
    """Feature values that sit on, beside and far from the tree's thresholds."""
    edges = [0.0, -0.0, math.nan, math.inf, -math.inf, 5e-324, -5e-324, 1.7976931348623157e308]
    for node in root.nodes():
        if isinstance(node, Split):
            below = math.nextafter(node.threshold, -math.inf)
            above = math.nextafter(node.threshold, math.inf)
            edges += [node.threshold, below, above, -node.threshold]
    return st.one_of(st.sampled_from(edges), st.floats())


def exactly(message: str) -> str:
    """A ``pytest.raises(match=...)`` pattern that accepts ``message`` and nothing else."""
    return "^" + re.escape(message) + "$"
