"""Policy properties: small assertions over a tree's features and its action, proved by z3.

The language, lowest precedence first::

    formula    := disjunct ["->" formula]          (implication, right-associative)
    disjunct   := conjunct {"or" conjunct}
    conjunct   := negation {"and" negation}
    negation   := "not" negation | "(" formula ")" | comparison
    comparison := operand ("<" | "<=" | ">" | ">=" | "==" | "!=") operand
    operand    := feature name | "action" | decimal literal

Parentheses, ``not`` and ``->`` nest at most :data:`MAX_NESTING` levels
deep (each counts one); a longer ``and`` or ``or`` chain is fine, at any
length. Deeper expressions are refused with the column where the limit
is passed, never a :class:`RecursionError`.

A decimal literal (``-0.07``, ``1e-3``) is the exact decimal it spells (a
:class:`fractions.Fraction` of the text, never a rounded float), and every
comparison is exact: a float64 feature ``x`` and a decimal ``c`` compare as
the numbers they are (never ``c`` rounded to a double). Features are float64 as in the tree (a NaN
feature goes to ``gt``). By default the property is checked for every
finite observation; ``include_nonfinite=True`` also admits NaN and
infinite features, where comparisons follow IEEE 754 (anything with NaN is
false but ``!=``; infinities are beyond every number).

Examples
--------
>>> from romanesco.tree import Leaf, Split, TreeDocument
>>> document = TreeDocument(Split(1, 0.0, Leaf(-1.0), Leaf(1.0)), ("position", "velocity"))
>>> check_property(document, "velocity > 0 -> action >= 0").proved
True
>>> check = check_property(document, "velocity >= 0 -> action > 0")
>>> check.proved, check.counterexample.observation[1] == 0, check.counterexample.action
(False, True, -1.0)
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import z3

from romanesco.errors import RomanescoError, SpecError
from romanesco.tree import Node, TreeDocument

from ._domain import float_of_fraction, value_of
from ._semantics import Semantics

__all__ = [
    "Action",
    "And",
    "Comparison",
    "Feature",
    "Formula",
    "Implies",
    "Not",
    "Number",
    "Or",
    "PropertyCheck",
    "PropertyCounterexample",
    "check_property",
    "holds",
    "parse_property",
]

COMPARISONS = ("<", "<=", ">", ">=", "==", "!=")
#: How deep parentheses, ``not`` and ``->`` may nest in one expression.
MAX_NESTING = 100
_KEYWORDS = ("and", "or", "not", "action")
_TOKEN = re.compile(
    r"(?P<space>\s+)"
    r"|(?P<number>[-+]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?)"
    r"|(?P<symbol>->|<=|>=|==|!=|<|>|\(|\))"
    r"|(?P<name>[A-Za-z_][A-Za-z_0-9]*)"
)


@dataclass(frozen=True, slots=True)
class Feature:
    """The observation feature ``obs[index]``, written by its name."""

    index: int
    name: str


@dataclass(frozen=True, slots=True)
class Action:
    """The tree's action on the observation."""


@dataclass(frozen=True, slots=True)
class Number:
    """A decimal literal, held exactly."""

    value: Fraction
    text: str


Operand = Feature | Action | Number


@dataclass(frozen=True, slots=True)
class Comparison:
    op: str
    left: Operand
    right: Operand


@dataclass(frozen=True, slots=True)
class Not:
    operand: Formula


@dataclass(frozen=True, slots=True)
class And:
    left: Formula
    right: Formula


@dataclass(frozen=True, slots=True)
class Or:
    left: Formula
    right: Formula


@dataclass(frozen=True, slots=True)
class Implies:
    premise: Formula
    conclusion: Formula


Formula = Comparison | Not | And | Or | Implies


@dataclass(frozen=True, slots=True)
class _Token:
    kind: str  # "number", "symbol", "name" or "end"
    text: str
    column: int  # 0-based


def _error(expression: str, column: int, message: str) -> SpecError:
    return SpecError(
        f"expression: {message} at column {column + 1}\n  {expression}\n  {' ' * column}^"
    )


def _tokens(expression: str) -> list[_Token]:
    tokens = []
    position = 0
    while position < len(expression):
        match = _TOKEN.match(expression, position)
        if match is None:
            raise _error(expression, position, f"unexpected character {expression[position]!r}")
        kind = match.lastgroup
        assert kind is not None
        if kind != "space":
            tokens.append(_Token(kind, match.group(), position))
        position = match.end()
    tokens.append(_Token("end", "", len(expression)))
    return tokens


class _Parser:
    def __init__(self, expression: str, features: tuple[str, ...]) -> None:
        self.expression = expression
        self.features = {name: index for index, name in enumerate(features)}
        self.tokens = _tokens(expression)
        self.position = 0
        self.nesting = 0

    def peek(self) -> _Token:
        return self.tokens[self.position]

    def take(self) -> _Token:
        token = self.tokens[self.position]
        self.position += 1
        return token

    def fail(self, token: _Token, expected: str) -> SpecError:
        found = "the end" if token.kind == "end" else repr(token.text)
        return _error(self.expression, token.column, f"expected {expected}, got {found}")

    def parse(self) -> Formula:
        formula = self.formula()
        if self.peek().kind != "end":
            raise self.fail(self.peek(), "'and', 'or', '->' or the end")
        return formula

    def nest(self, token: _Token) -> None:
        """One level deeper (a parenthesis, 'not' or '->'); refused past MAX_NESTING."""
        self.nesting += 1
        if self.nesting > MAX_NESTING:
            raise _error(
                self.expression,
                token.column,
                f"nesting deeper than {MAX_NESTING} levels (each parenthesis, 'not' and '->' "
                "counts one)",
            )

    def formula(self) -> Formula:
        # a -> b -> c is a -> (b -> c): a loop, then a fold from the right.
        parts = [self.disjunct()]
        while self.peek().text == "->":
            self.nest(self.take())
            parts.append(self.disjunct())
        self.nesting -= len(parts) - 1
        result = parts[-1]
        for premise in reversed(parts[:-1]):
            result = Implies(premise, result)
        return result

    def disjunct(self) -> Formula:
        terms = [self.conjunct()]
        while self.peek().text == "or":
            self.take()
            terms.append(self.conjunct())
        return _balanced(Or, terms)

    def conjunct(self) -> Formula:
        terms = [self.negation()]
        while self.peek().text == "and":
            self.take()
            terms.append(self.negation())
        return _balanced(And, terms)

    def negation(self) -> Formula:
        token = self.peek()
        if token.text == "not":
            self.nest(self.take())
            negated = Not(self.negation())
            self.nesting -= 1
            return negated
        if token.text == "(":
            self.nest(self.take())
            inner = self.formula()
            if self.peek().text != ")":
                raise self.fail(self.peek(), "')'")
            self.take()
            self.nesting -= 1
            return inner
        left = self.operand()
        op = self.peek()
        if op.text not in COMPARISONS:
            raise self.fail(op, f"a comparison ({' '.join(COMPARISONS)})")
        self.take()
        return Comparison(op.text, left, self.operand())

    def operand(self) -> Operand:
        token = self.take()
        if token.kind == "number":
            return Number(Fraction(token.text), token.text)
        if token.text == "action":
            return Action()
        if token.kind == "name" and token.text not in _KEYWORDS:
            if token.text not in self.features:
                names = ", ".join(self.features)
                raise _error(
                    self.expression,
                    token.column,
                    f"unknown feature {token.text!r} (the tree's features: {names})",
                )
            return Feature(self.features[token.text], token.text)
        raise self.fail(token, "a feature name, 'action' or a number")


def _balanced(join: type[And] | type[Or], terms: list[Formula]) -> Formula:
    """``t1 op t2 op ...`` as a balanced tree (and, or are associative): log-deep, not linear."""
    if len(terms) == 1:
        return terms[0]
    middle = len(terms) // 2
    return join(_balanced(join, terms[:middle]), _balanced(join, terms[middle:]))


def parse_property(expression: str, features: tuple[str, ...]) -> Formula:
    """Parse ``expression`` over the feature names ``features``.

    Raises :class:`SpecError` naming the column of the first bad token, with
    the expression and a caret under it.

    >>> parse_property("not x < 1e-3", ("x",))
    Not(operand=Comparison(op='<', left=Feature(index=0, name='x'), right=Number(value=Fraction(1, 1000), text='1e-3')))
    """  # noqa: E501
    if not isinstance(expression, str):
        raise SpecError(f"expression must be a string, got {expression!r}")
    return _Parser(expression, features).parse()


def _compare(op: str, left: Any, right: Any) -> bool:
    result: bool = {
        "<": left < right,
        "<=": left <= right,
        ">": left > right,
        ">=": left >= right,
        "==": left == right,
        "!=": left != right,
    }[op]
    return result


def holds(formula: Formula, observation: tuple[float, ...], action: float) -> bool:
    """Evaluate ``formula`` exactly on one observation and the action taken there.

    Floats compare with decimals as exact rationals (Python's mixed
    float/Fraction comparisons are exact), NaN as IEEE 754 says.
    """

    def value(operand: Operand) -> float | Fraction:
        if isinstance(operand, Feature):
            return float(observation[operand.index])
        if isinstance(operand, Action):
            return float(action)
        return operand.value

    def walk(node: Formula) -> bool:
        if isinstance(node, Comparison):
            return _compare(node.op, value(node.left), value(node.right))
        if isinstance(node, Not):
            return not walk(node.operand)
        if isinstance(node, And):
            return walk(node.left) and walk(node.right)
        if isinstance(node, Or):
            return walk(node.left) or walk(node.right)
        return (not walk(node.premise)) or walk(node.conclusion)

    return walk(formula)


def _below(value: Fraction) -> float:
    """The largest float64 (``-inf`` included) that is <= ``value``."""
    nearest = float_of_fraction(value, "f64")
    return math.nextafter(nearest, -math.inf) if nearest > value else nearest


def _above(value: Fraction) -> float:
    """The smallest float64 (``inf`` included) that is >= ``value``."""
    nearest = float_of_fraction(value, "f64")
    return math.nextafter(nearest, math.inf) if nearest < value else nearest


def _z3_compare(op: str, left: Any, right: Any) -> Any:
    """An exact z3 comparison of two float64 terms, or of a float64 term and a decimal.

    ``x op c`` for a decimal ``c`` becomes a float64 comparison with the
    double next to ``c`` on the proper side (``x <= c`` is ``x <= below(c)``),
    which is exact for every double, the infinities and NaN included, and
    keeps the formula in floating point (fast for z3; no reals).
    """
    if isinstance(left, Fraction):  # put the float64 on the left: c op x is x (mirrored op) c
        mirrored = {"<": ">", "<=": ">=", ">": "<", ">=": "<=", "==": "==", "!=": "!="}
        return _z3_compare(mirrored[op], right, left)
    if not isinstance(right, Fraction):
        if op == "!=":
            return z3.Not(z3.fpEQ(left, right))
        return {"<": z3.fpLT, "<=": z3.fpLEQ, ">": z3.fpGT, ">=": z3.fpGEQ, "==": z3.fpEQ}[op](
            left, right
        )
    below, above = _below(right), _above(right)

    def double(value: float) -> Any:
        return z3.FPVal(value, z3.Float64())

    exact = below == right  # the decimal is a double
    if op in ("==", "!="):
        equal = z3.fpEQ(left, double(below)) if exact else z3.BoolVal(False)
        return equal if op == "==" else z3.Not(equal)
    if op == "<=":
        return z3.fpLEQ(left, double(below))
    if op == "<":
        return z3.fpLT(left, double(below)) if exact else z3.fpLEQ(left, double(below))
    if op == ">=":
        return z3.fpGEQ(left, double(above))
    return z3.fpGT(left, double(above)) if exact else z3.fpGEQ(left, double(above))


def _z3_formula(formula: Formula, inputs: list[Any], action: Any) -> Any:
    def value(operand: Operand) -> Any:
        if isinstance(operand, Feature):
            return inputs[operand.index]
        if isinstance(operand, Action):
            return action
        return operand.value

    def walk(node: Formula) -> Any:
        if isinstance(node, Comparison):
            left, right = value(node.left), value(node.right)
            if isinstance(left, Fraction) and isinstance(right, Fraction):
                return z3.BoolVal(_compare(node.op, left, right))
            return _z3_compare(node.op, left, right)
        if isinstance(node, Not):
            return z3.Not(walk(node.operand))
        if isinstance(node, And):
            return z3.And(walk(node.left), walk(node.right))
        if isinstance(node, Or):
            return z3.Or(walk(node.left), walk(node.right))
        return z3.Implies(walk(node.premise), walk(node.conclusion))

    return walk(formula)


@dataclass(frozen=True, slots=True)
class PropertyCounterexample:
    """An observation where the property fails, and the tree's action there."""

    features: tuple[str, ...]
    observation: tuple[float, ...]
    action: float

    def __str__(self) -> str:
        values = ", ".join(
            f"{name} = {value!r}"
            for name, value in zip(self.features, self.observation, strict=True)
        )
        return f"{values}; action = {self.action!r}"


@dataclass(frozen=True, slots=True)
class PropertyCheck:
    """The outcome: ``proved``, or a ``counterexample``; ``domain`` says what was quantified."""

    expression: str
    proved: bool
    counterexample: PropertyCounterexample | None
    domain: str


def check_property(
    document: TreeDocument, expression: str, *, include_nonfinite: bool = False
) -> PropertyCheck:
    """Prove ``expression`` for every observation, or find one where it fails.

    The counterexample is checked before it is returned: the tree's
    :meth:`~romanesco.tree.Leaf.act` on it and :func:`holds` must agree that
    the property fails there.
    """
    formula = parse_property(expression, document.features)
    semantics = Semantics("f64")
    inputs = semantics.inputs(len(document.features))
    action = semantics.tree_term(document.root, inputs)
    solver = z3.Solver()
    if not include_nonfinite:
        for item in inputs:
            solver.add(z3.Not(z3.fpIsNaN(item)), z3.Not(z3.fpIsInf(item)))
    solver.add(z3.Not(_z3_formula(formula, inputs, action)))
    domain = (
        "every observation (NaN and infinite features included)"
        if include_nonfinite
        else "every finite observation (NaN and infinite features excluded)"
    )
    verdict = solver.check()
    if verdict == z3.unsat:
        return PropertyCheck(expression, True, None, domain)
    if verdict != z3.sat:
        raise RomanescoError(f"z3 could not decide the property {expression!r}: {verdict}")
    model = solver.model()
    observation = tuple(
        float(value_of(model.eval(item, model_completion=True), "f64")) for item in inputs
    )
    taken = _act(document.root, observation)
    if holds(formula, observation, taken):
        raise RomanescoError(
            f"internal error: z3 refuted {expression!r} at {observation!r}, "
            f"but the tree acts {taken!r} there and the property holds"
        )
    if not include_nonfinite and not all(math.isfinite(v) for v in observation):
        raise RomanescoError(f"internal error: z3 returned a non-finite point {observation!r}")
    return PropertyCheck(
        expression, False, PropertyCounterexample(document.features, observation, taken), domain
    )


def _act(root: Node, observation: tuple[float, ...]) -> float:
    return float(root.act(list(observation)))
