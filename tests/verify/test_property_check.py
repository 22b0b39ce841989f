"""``romanesco verify property``: the expression language, z3's verdicts, the command."""

from __future__ import annotations

import math
import re
from fractions import Fraction
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from romanesco.cli import main
from romanesco.errors import SpecError
from romanesco.tree import Leaf, Node, Split, TreeDocument, write_tree
from romanesco.verify import check_property, parse_property
from romanesco.verify.property import (
    COMPARISONS,
    MAX_NESTING,
    Action,
    And,
    Comparison,
    Feature,
    Implies,
    Not,
    Number,
    Or,
    holds,
)

from ..tree.strategies import exactly, trees

FEATURES = ("position", "velocity")
OPERAND = "expected a feature name, 'action' or a number"
# velocity <= 0 -> push left; else push right (the paper's bang-bang mountain car policy).
BANG_BANG = TreeDocument(Split(1, 0.0, Leaf(-1.0), Leaf(1.0)), FEATURES)


def fraction_of(value: float) -> Fraction:
    assert math.isfinite(value)
    return Fraction(value)


def test_precedence_implication_loosest_and_right_associative() -> None:
    formula = parse_property("position < 1 -> velocity < 2 -> not action == 0", FEATURES)
    a = Comparison("<", Feature(0, "position"), Number(Fraction(1), "1"))
    b = Comparison("<", Feature(1, "velocity"), Number(Fraction(2), "2"))
    c = Not(Comparison("==", Action(), Number(Fraction(0), "0")))
    assert formula == Implies(a, Implies(b, c))


def test_and_binds_tighter_than_or_and_parentheses_override() -> None:
    a, b, c = "action > 0", "velocity > 0", "position > 0"
    loose = parse_property(f"{a} or {b} and {c}", FEATURES)
    assert isinstance(loose, Or) and isinstance(loose.right, And)
    grouped = parse_property(f"({a} or {b}) and {c}", FEATURES)
    assert isinstance(grouped, And) and isinstance(grouped.left, Or)


@pytest.mark.parametrize(
    ("text", "value"),
    [
        ("-0.07", Fraction(-7, 100)),
        ("1e-3", Fraction(1, 1000)),
        ("0.1", Fraction(1, 10)),
        (".5", Fraction(1, 2)),
        ("+2E2", Fraction(200)),
        ("0.30000000000000000000000001", Fraction(3 * 10**25 + 1, 10**26)),
    ],
)
def test_decimal_literals_are_exact(text: str, value: Fraction) -> None:
    formula = parse_property(f"velocity < {text}", FEATURES)
    assert formula == Comparison("<", Feature(1, "velocity"), Number(value, text))


@pytest.mark.parametrize(
    ("expression", "message"),
    [
        ("velocity > > 0", f"{OPERAND}, got '>' at column 12"),
        ("velocity > 0 ->", f"{OPERAND}, got the end at column 16"),
        ("(velocity > 0", "expected ')', got the end at column 14"),
        (
            "speed > 1",
            "unknown feature 'speed' (the tree's features: position, velocity) at column 1",
        ),
        ("velocity = 1", "unexpected character '=' at column 10"),
        ("velocity > 0 action", "expected 'and', 'or', '->' or the end, got 'action' at column 14"),
        ("velocity", "expected a comparison (< <= > >= == !=), got the end at column 9"),
        ("", f"{OPERAND}, got the end at column 1"),
    ],
)  # fmt: skip
def test_bad_expression_points_at_the_column(expression: str, message: str) -> None:
    column = int(message.rsplit(" ", 1)[1]) - 1
    expected = f"expression: {message}\n  {expression}\n  {' ' * column}^"
    with pytest.raises(SpecError, match=exactly(expected)):
        parse_property(expression, FEATURES)


def test_a_true_property_is_proved() -> None:
    check = check_property(BANG_BANG, "velocity > 0 -> action >= 0")
    assert check.proved and check.counterexample is None
    assert "finite" in check.domain


def test_a_violated_property_is_refuted_where_it_really_fails() -> None:
    check = check_property(BANG_BANG, "velocity >= 0 -> action > 0")
    assert not check.proved and check.counterexample is not None
    observation = check.counterexample.observation
    action = BANG_BANG.root.act(list(observation))
    assert check.counterexample.action == action
    # Evaluated independently of the library, with exact fractions: velocity >= 0 -> action > 0.
    velocity, taken = fraction_of(observation[1]), fraction_of(action)
    assert not ((not velocity >= 0) or taken > 0)
    assert fraction_of(observation[1]) == 0 and action == -1.0


def test_a_decimal_literal_is_compared_exactly_not_as_the_nearest_double() -> None:
    # float 0.1 is 0.1000000000000000055...: above the decimal 0.1.
    document = TreeDocument(Split(0, 0.1, Leaf(-1.0), Leaf(1.0)), ("x",))
    assert check_property(document, "x <= 0.1 -> action == -1").proved
    check = check_property(document, "action == -1 -> x <= 0.1")
    assert not check.proved and check.counterexample is not None
    (x,) = check.counterexample.observation
    assert x == 0.1 and Fraction(x) > Fraction("0.1")  # the one double between them
    assert document.root.act([x]) == -1.0


def test_nonfinite_features_are_excluded_unless_asked_for() -> None:
    document = TreeDocument(Split(0, 0.5, Leaf(-1.0), Leaf(1.0)), ("x",))
    expression = "x > 0.5 or action == -1"
    assert check_property(document, expression).proved
    check = check_property(document, expression, include_nonfinite=True)
    assert not check.proved and check.counterexample is not None
    (x,) = check.counterexample.observation
    assert math.isnan(x)  # NaN goes to gt, and NaN > 0.5 is false
    assert document.root.act([x]) == 1.0


def test_infinities_compare_beyond_every_number() -> None:
    document = TreeDocument(Split(0, 0.5, Leaf(-1.0), Leaf(1.0)), ("x",))
    check = check_property(document, "x < 1e308 or x != x", include_nonfinite=True)
    assert not check.proved and check.counterexample is not None
    (x,) = check.counterexample.observation
    assert x >= 1e308 and not math.isnan(x)


_operands = st.sampled_from(["x", "y", "action", "0", "-0.5", "0.25", "1e-3", "2"])


@st.composite
def expressions(draw: st.DrawFn, depth: int = 2) -> str:
    if depth == 0 or draw(st.booleans()):
        return f"{draw(_operands)} {draw(st.sampled_from(COMPARISONS))} {draw(_operands)}"
    kind = draw(st.sampled_from(["and", "or", "->", "not"]))
    if kind == "not":
        return f"not ({draw(expressions(depth - 1))})"
    return f"({draw(expressions(depth - 1))}) {kind} ({draw(expressions(depth - 1))})"


_values = st.sampled_from([0.0, -0.0, 0.25, -0.5, 1e-3, 2.0]) | st.floats(-3, 3)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    trees(n_features=2, max_depth=3),
    expressions(),
    st.lists(st.tuples(_values, _values), max_size=20),
)
def test_verdicts_agree_with_exact_evaluation(
    root: Node, expression: str, points: list[tuple[float, float]]
) -> None:
    document = TreeDocument(root, ("x", "y"))
    formula = parse_property(expression, document.features)
    check = check_property(document, expression)
    if check.proved:
        for point in points:
            assert holds(formula, point, root.act(list(point)))
    else:
        assert check.counterexample is not None
        observation = check.counterexample.observation
        assert all(math.isfinite(v) for v in observation)
        assert check.counterexample.action == root.act(list(observation))
        assert not holds(formula, observation, check.counterexample.action)


def test_holds_compares_floats_and_decimals_exactly() -> None:
    formula = parse_property("x > 0.1", ("x",))
    assert holds(formula, (0.1,), 0.0)  # the double 0.1 is above the decimal 0.1
    assert not holds(parse_property("x == 0.1", ("x",)), (0.1,), 0.0)
    assert holds(parse_property("x != x", ("x",)), (math.nan,), 0.0)


@pytest.fixture
def tree_file(tmp_path: Path) -> Path:
    path = tmp_path / "tree.json"
    write_tree(BANG_BANG, path)
    return path


def test_command_exit_codes(tree_file: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert (
        main(["verify", "property", str(tree_file), "--assert", "velocity > 0 -> action >= 0"]) == 0
    )
    assert capsys.readouterr().out.startswith("proved: velocity > 0 -> action >= 0\n")
    assert (
        main(["verify", "property", str(tree_file), "--assert", "velocity >= 0 -> action > 0"]) == 1
    )
    out = capsys.readouterr().out
    assert "refuted: velocity >= 0 -> action > 0" in out
    assert re.search(
        r"\n  counterexample: position = \S+, velocity = -?0\.0; action = -1\.0\n", out
    )
    assert main(["verify", "property", str(tree_file), "--assert", "velocity >> 0"]) == 2
    err = capsys.readouterr().err
    assert "error: --assert: expected a feature name, 'action' or a number, got '>' at col" in err
    assert "at column 11\n  velocity >> 0\n            ^" in err


def test_command_names_a_missing_tree(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    missing = tmp_path / "missing.json"
    assert main(["verify", "property", str(missing), "--assert", "action > 0"]) == 2
    assert f"TREE {str(missing)!r} cannot be read" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("expression", "column"),
    [
        ("(" * 500 + "velocity > 0" + ")" * 500, 101),
        ("not " * 1000 + "velocity > 0", 401),
        (" -> ".join(["velocity > 0"] * 200), 1614),
        ("(" * 60 + "not " * 41 + "velocity > 0" + ")" * 60, 221),
    ],
)
def test_nesting_past_the_limit_is_refused_at_its_column(expression: str, column: int) -> None:
    assert MAX_NESTING == 100
    with pytest.raises(SpecError) as raised:
        parse_property(expression, FEATURES)
    message = str(raised.value)
    assert message.startswith(
        "expression: nesting deeper than 100 levels (each parenthesis, 'not' and '->' counts "
        f"one) at column {column}\n"
    )


def test_nesting_up_to_the_limit_and_long_chains_are_proved() -> None:
    deep = "(" * 50 + "not " * 50 + "velocity > 0" + ")" * 50
    assert check_property(BANG_BANG, deep + " or velocity <= 0").proved
    chain = " or ".join(f"velocity > {k}" for k in range(3000)) + " or velocity <= 0"
    assert check_property(BANG_BANG, chain).proved
    conjunction = " and ".join(["action >= -1"] * 3000)
    assert check_property(BANG_BANG, conjunction).proved
    assert not check_property(BANG_BANG, conjunction + " and action > -1").proved


def test_a_long_chain_is_balanced_and_evaluates_as_the_chain() -> None:
    chain = " or ".join(f"velocity > {k}" for k in range(3000))
    formula = parse_property(chain, FEATURES)

    def depth(node: object) -> int:
        children = [getattr(node, name) for name in ("left", "right") if hasattr(node, name)]
        formulas = [c for c in children if isinstance(c, And | Or | Comparison)]
        return 1 + max((depth(c) for c in formulas), default=0)

    assert depth(formula) <= 14
    assert holds(formula, (0.0, 2999.5), 0.0) and not holds(formula, (0.0, 0.0), 0.0)
