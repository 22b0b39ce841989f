"""``--safe EXPR``: the property language of ``verify property`` over state variables.

The expression uses :mod:`romanesco.verify.property`'s grammar and exact
decimals, over the environment's state variables and its observation
features (``theta`` and ``cos_theta`` for the pendulum); ``action`` is not a
state and is refused. :func:`safe_holds` evaluates it exactly on one state,
:func:`safe_over` three-valued on the bounds of a set.

Examples
--------
>>> names = ("position", "velocity")
>>> formula = parse_safe("position >= -1.2 and velocity < 0.07", names)
>>> safe_holds(formula, (-0.5, 0.0))
True
>>> safe_over(formula, [(-0.5, -0.4), (0.0, 0.08)]) is None
True
"""

from __future__ import annotations

from fractions import Fraction

from romanesco.errors import SpecError

from .property import (
    Action,
    And,
    Comparison,
    Feature,
    Formula,
    Not,
    Number,
    Operand,
    Or,
    holds,
    parse_property,
)
from .reach_models import Tri, both, either

__all__ = ["parse_safe", "safe_holds", "safe_over"]


def parse_safe(expression: str, names: tuple[str, ...]) -> Formula:
    """Parse ``expression`` over ``names``; errors name ``--safe`` and the column."""
    try:
        formula = parse_property(expression, names)
    except SpecError as error:
        raise SpecError("--safe" + str(error).removeprefix("expression")) from None

    def check(node: Formula) -> None:
        if isinstance(node, Comparison):
            for side in (node.left, node.right):
                if isinstance(side, Action):
                    raise SpecError(
                        f"--safe: 'action' is not a state variable, got {expression!r} "
                        f"(use one of: {', '.join(names)})"
                    )
        elif isinstance(node, Not):
            check(node.operand)
        elif isinstance(node, And | Or):
            check(node.left)
            check(node.right)
        else:
            check(node.premise)
            check(node.conclusion)

    check(formula)
    return formula


def safe_holds(formula: Formula, values: tuple[float, ...]) -> bool:
    """The formula on one state's values (``names`` order), exactly."""
    return holds(formula, values, 0.0)


def _compare(
    op: str, left: tuple[Fraction | float, ...], right: tuple[Fraction | float, ...]
) -> Tri:
    (a, b), (c, d) = left, right  # left in [a, b], right in [c, d]
    if op in ("<", ">="):
        strict = b < c if op == "<" else a >= d
        never = a >= d if op == "<" else b < c
    elif op in (">", "<="):
        strict = a > d if op == ">" else b <= c
        never = b <= c if op == ">" else a > d
    else:
        equal_always = a == b == c == d
        disjoint = b < c or d < a
        strict = equal_always if op == "==" else disjoint
        never = disjoint if op == "==" else equal_always
    if strict:
        return True
    if never:
        return False
    return None


def safe_over(formula: Formula, bounds: list[tuple[float, float]]) -> Tri:
    """The formula over every state whose values lie in ``bounds``: True, False or None."""

    def value(operand: Operand) -> tuple[Fraction | float, Fraction | float]:
        if isinstance(operand, Feature):
            return bounds[operand.index]
        assert isinstance(operand, Number)
        return operand.value, operand.value

    def walk(node: Formula) -> Tri:
        if isinstance(node, Comparison):
            return _compare(node.op, value(node.left), value(node.right))
        if isinstance(node, Not):
            inner = walk(node.operand)
            return None if inner is None else not inner
        if isinstance(node, And):
            return both(walk(node.left), walk(node.right))
        if isinstance(node, Or):
            return either(walk(node.left), walk(node.right))
        premise = walk(node.premise)
        return either(None if premise is None else not premise, walk(node.conclusion))

    return walk(formula)
