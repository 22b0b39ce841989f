"""What the three SMT-LIB targets share: input names, comments, the syntax table."""

from __future__ import annotations

from romanesco.tree import TreeDocument

from ._names import python_quoted
from ._walk import ExpressionSyntax

__all__ = ["FP64", "SYNTAX", "feature_comments", "input_name"]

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
