"""What the three SMT-LIB targets share: input names, comments, the syntax table."""

from __future__ import annotations

from collections.abc import Callable, Sequence

from romanesco.tree import Leaf, Split, TreeDocument

from ._names import python_quoted
from ._target import ExportOptions
from ._walk import Comparison, ExpressionSyntax, Value, walk_expression

__all__ = ["FP64", "SYNTAX", "feature_comments", "input_name", "render_define_fun"]

FP64 = "(_ FloatingPoint 11 53)"

SYNTAX = ExpressionSyntax(
    indent="  ",
    open_conditional=lambda condition: f"(ite {condition}",
    close=")",
    comment=lambda note: f"  ; {note}",
)


def input_name(feature: int) -> str:
    """The SMT-LIB symbol of ``obs[feature]``: ``obs_3``."""
    return f"obs_{feature}"


def feature_comments(document: TreeDocument) -> list[str]:
    """One ``;`` comment line per feature: its symbol and its name (ASCII-escaped)."""
    return [
        f";   {input_name(index)}  {python_quoted(name)}"
        for index, name in enumerate(document.features)
    ]


def render_define_fun(
    document: TreeDocument,
    options: ExportOptions,
    *,
    sort: str,
    less_or_equal: str,
    literal: Callable[[float], str],
    header: Sequence[str],
) -> str:
    """The tree as one ``define-fun`` of ``sort`` inputs and output, after ``header`` comments.

    ``less_or_equal`` is the comparison symbol and ``literal`` writes a
    threshold or action exactly in the sort.
    """
    names = document.features

    def test(split: Split) -> Comparison:
        return Comparison(
            f"({less_or_equal} {input_name(split.feature)} {literal(split.threshold)})",
            f"{python_quoted(names[split.feature])} <= {split.threshold!r}",
        )

    def value(leaf: Leaf) -> Value:
        return Value(literal(leaf.action), repr(leaf.action))

    params = " ".join(f"({input_name(index)} {sort})" for index in range(len(names)))
    lines = [
        *header,
        *feature_comments(document),
        f"(define-fun {options.name} ({params}) {sort}",
        *walk_expression(document.root, SYNTAX, test, value),
        ")",
        "",
    ]
    return "\n".join(lines)
