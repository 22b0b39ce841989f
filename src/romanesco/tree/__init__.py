"""The decision-tree IR every romanesco producer makes and every consumer reads.

A tree is a :class:`Leaf` or a :class:`Split`; a Split sends an observation
to ``le`` when ``obs[feature] <= threshold`` and to ``gt`` otherwise (NaN
included), with no tolerance. Trees are stored as ``romanesco.tree/1`` JSON
through :class:`TreeDocument`, and Broccoli's tolerant ``>=`` nodes convert
exactly with :func:`broccoli_split`.

Examples
--------
>>> from romanesco.tree import Leaf, Split, TreeDocument, dumps_tree, loads_tree
>>> tree = Split(0, -0.5, Leaf(-1.0), Leaf(1.0))
>>> tree.act([-0.25])
1.0
>>> loads_tree(dumps_tree(TreeDocument(tree, ("position",)))).root == tree
True
"""

from romanesco.tree._broccoli import broccoli_ge, broccoli_split, broccoli_threshold
from romanesco.tree._json import (
    TREE_FORMAT,
    TreeDocument,
    dumps_tree,
    loads_tree,
    read_tree,
    write_tree,
)
from romanesco.tree._nodes import MAX_DEPTH, Leaf, Node, Split, format_tree

__all__ = [
    "MAX_DEPTH",
    "TREE_FORMAT",
    "Leaf",
    "Node",
    "Split",
    "TreeDocument",
    "broccoli_ge",
    "broccoli_split",
    "broccoli_threshold",
    "dumps_tree",
    "format_tree",
    "loads_tree",
    "read_tree",
    "write_tree",
]
