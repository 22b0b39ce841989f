"""The walks every exporter shares; the languages supply only syntax.

A target turns each :class:`~romanesco.tree.Split` into a :data:`Test`
(its comparison as text, or a constant when its input domain makes the
comparison always true or always false) and each :class:`~romanesco.tree.Leaf`
into a :class:`Value`; a walk then lays them out in one of four shapes:

- :func:`walk_statements`: nested if/else blocks (Python, C), spelled by a
  :class:`BlockSyntax`;
- :func:`walk_expression`: a nested conditional expression (SMT-LIB ``ite``),
  spelled by an :class:`ExpressionSyntax`;
- :func:`leaf_boxes`: one box per leaf, the bounds on each feature that lead
  there (SMT-LIB rules, if-then rules);
- :func:`tree_graph`: numbered nodes and labelled edges (DOT, PNG).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from romanesco.tree import Leaf, Node, Split

__all__ = [
    "BlockSyntax",
    "Box",
    "Comparison",
    "Constant",
    "ExpressionSyntax",
    "Graph",
    "GraphEdge",
    "Test",
    "Value",
    "leaf_boxes",
    "tree_graph",
    "walk_expression",
    "walk_statements",
]


@dataclass(frozen=True, slots=True)
class Comparison:
    """A split's comparison as code, and a note for the reader of that code."""

    text: str
    note: str = ""


@dataclass(frozen=True, slots=True)
class Constant:
    """A split decided the same way for every input of the domain."""

    goes_le: bool
    note: str = ""


Test = Comparison | Constant


@dataclass(frozen=True, slots=True)
class Value:
    """A leaf's action as code, and a note."""

    text: str
    note: str = ""


@dataclass(frozen=True, slots=True)
class BlockSyntax:
    """How a language spells if/else blocks and returns."""

    indent: str
    if_line: Callable[[str], str]
    else_line: str
    end_line: str | None
    return_line: Callable[[str], str]
    comment: Callable[[str], str]


def walk_statements(
    root: Node,
    syntax: BlockSyntax,
    test: Callable[[Split], Test],
    value: Callable[[Leaf], Value],
    level: int = 1,
) -> list[str]:
    """Lay out ``root`` as nested if/else blocks, one list item per line."""
    lines: list[str] = []

    def line(depth: int, code: str, note: str) -> None:
        lines.append(syntax.indent * depth + code + (syntax.comment(note) if note else ""))

    def walk(node: Node, depth: int) -> None:
        if isinstance(node, Leaf):
            leaf = value(node)
            line(depth, syntax.return_line(leaf.text), leaf.note)
            return
        decided = test(node)
        if isinstance(decided, Constant):
            lines.append(syntax.indent * depth + syntax.comment(decided.note).lstrip())
            walk(node.le if decided.goes_le else node.gt, depth)
            return
        line(depth, syntax.if_line(decided.text), decided.note)
        walk(node.le, depth + 1)
        lines.append(syntax.indent * depth + syntax.else_line)
        walk(node.gt, depth + 1)
        if syntax.end_line is not None:
            lines.append(syntax.indent * depth + syntax.end_line)

    walk(root, level)
    return lines


@dataclass(frozen=True, slots=True)
class ExpressionSyntax:
    """How a language spells a conditional expression and a line comment."""

    indent: str
    open_conditional: Callable[[str], str]
    close: str
    comment: Callable[[str], str]


def walk_expression(
    root: Node,
    syntax: ExpressionSyntax,
    test: Callable[[Split], Test],
    value: Callable[[Leaf], Value],
    level: int = 1,
) -> list[str]:
    """Lay out ``root`` as one nested conditional expression over several lines."""
    rows: list[list[str]] = []  # [code, note]

    def walk(node: Node, depth: int) -> None:
        if isinstance(node, Leaf):
            leaf = value(node)
            rows.append([syntax.indent * depth + leaf.text, leaf.note])
            return
        decided = test(node)
        if isinstance(decided, Constant):
            # A constant split adds nothing to the term; its note goes on the line before.
            rows.append(["", decided.note])
            walk(node.le if decided.goes_le else node.gt, depth)
            return
        rows.append([syntax.indent * depth + syntax.open_conditional(decided.text), decided.note])
        walk(node.le, depth + 1)
        walk(node.gt, depth + 1)
        last = next(row for row in reversed(rows) if row[0])
        last[0] += syntax.close

    walk(root, level)
    lines = []
    for code, note in rows:
        if not code:
            lines.append(syntax.indent * level + syntax.comment(note).lstrip())
        else:
            lines.append(code + (syntax.comment(note) if note else ""))
    return lines


@dataclass(frozen=True, slots=True)
class Box:
    """The inputs that reach one leaf: per feature, ``lower < x`` and ``x <= upper``.

    ``lower`` bounds come from ``gt`` branches, so a feature with only a
    lower bound admits NaN too; ``upper`` bounds come from ``le`` branches.
    ``bounds`` maps a feature index to ``(lower, upper)``, either one None
    when absent, in increasing feature order.
    """

    leaf: Leaf
    bounds: dict[int, tuple[float | None, float | None]] = field(default_factory=dict)

    @property
    def empty(self) -> bool:
        """True when no input reaches the leaf (some ``upper <= lower``)."""
        return any(
            lower is not None and upper is not None and upper <= lower
            for lower, upper in self.bounds.values()
        )


def leaf_boxes(root: Node) -> list[Box]:
    """One :class:`Box` per leaf, leaves in preorder.

    Several ``le`` bounds on one feature meet in the smallest, several
    ``gt`` bounds in the largest: ``x <= a and x <= b`` iff ``x <= min(a, b)``,
    and ``not x <= a and not x <= b`` iff ``not x <= max(a, b)``, NaN included.
    """
    boxes: list[Box] = []

    def walk(node: Node, bounds: dict[int, tuple[float | None, float | None]]) -> None:
        if isinstance(node, Leaf):
            boxes.append(Box(node, dict(sorted(bounds.items()))))
            return
        lower, upper = bounds.get(node.feature, (None, None))
        walk(
            node.le,
            {
                **bounds,
                node.feature: (
                    lower,
                    node.threshold if upper is None else min(upper, node.threshold),
                ),
            },
        )
        walk(
            node.gt,
            {
                **bounds,
                node.feature: (
                    node.threshold if lower is None else max(lower, node.threshold),
                    upper,
                ),
            },
        )

    walk(root, {})
    return boxes


@dataclass(frozen=True, slots=True)
class GraphEdge:
    """An edge from ``parent`` to ``child`` (node numbers); ``le`` for the ``<=`` side."""

    parent: int
    child: int
    le: bool


@dataclass(frozen=True, slots=True)
class Graph:
    """The tree's nodes numbered in preorder, its edges, and each node's depth."""

    nodes: tuple[Node, ...]
    edges: tuple[GraphEdge, ...]
    depths: tuple[int, ...]


def tree_graph(root: Node) -> Graph:
    """Number the nodes of ``root`` in preorder and list the edges, ``le`` before ``gt``."""
    nodes: list[Node] = []
    depths: list[int] = []
    edges: list[GraphEdge] = []

    def walk(node: Node, depth: int) -> int:
        number = len(nodes)
        nodes.append(node)
        depths.append(depth)
        if isinstance(node, Split):
            edges.append(GraphEdge(number, walk(node.le, depth + 1), True))
            edges.append(GraphEdge(number, walk(node.gt, depth + 1), False))
        return number

    walk(root, 0)
    edges.sort(key=lambda edge: (edge.parent, not edge.le))
    return Graph(tuple(nodes), tuple(edges), tuple(depths))
