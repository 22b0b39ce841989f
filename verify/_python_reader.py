"""Read a ``python`` export back with :mod:`ast`: one function of if/else and returns.

The grammar is what the exporter writes and what a person editing it would
naturally write, and nothing else:

- the module: a docstring, assignments ``NAME = LITERAL`` whose targets are
  upper-case plain names (``FEATURES``; never a subscript, attribute,
  tuple, builtin such as ``float``, dunder or the function's name) and
  whose values are literals, and one ``def NAME(obs):`` without
  annotations, decorators, defaults or other parameters;
- in the function: an optional docstring, ``if``/``elif``/``else``,
  ``pass``, ``return`` of a float literal or of a conditional expression of
  them; conditions comparing ``float(obs[i])`` with a number on either
  side, joined by ``and``/``or``/``not``, or ``True``/``False`` (or an integer
  constant, ``if 0:``).

``float()`` is required: ``obs[i] <= t`` on a NumPy float32 observation
compares in float32 (NumPy rounds ``t``), so the artifact would not decide
as the tree does on such inputs, which are part of its domain. Anything else
is an :class:`ExportError` naming the line and the construct. The code is
never executed here.
"""

from __future__ import annotations

import ast
import re
import warnings
from dataclasses import dataclass

from romanesco.errors import ExportError

from ._program import Action, All, Any_, Choose, Compare, Condition, Not, Operator, Program, Truth

__all__ = ["PythonPolicy", "read_python"]

_OPERATORS: dict[type[ast.cmpop], Operator] = {
    ast.LtE: "<=",
    ast.Lt: "<",
    ast.GtE: ">=",
    ast.Gt: ">",
    ast.Eq: "==",
    ast.NotEq: "!=",
}
_FLIPPED: dict[Operator, Operator] = {
    "<=": ">=",
    "<": ">",
    ">=": "<=",
    ">": "<",
    "==": "==",
    "!=": "!=",
}


@dataclass(frozen=True, slots=True)
class PythonPolicy:
    """A read-back Python export: the function's name and its decision program."""

    name: str
    program: Program


def _fail(node: ast.AST | None, message: str) -> ExportError:
    line = getattr(node, "lineno", None)
    return ExportError(f"python artifact, line {line}: {message}" if line else message)


def read_python(text: str) -> PythonPolicy:
    """Parse a Python export into a :class:`PythonPolicy`.

    Raises
    ------
    ExportError
        On a syntax error or anything outside the exported subset.
    """
    try:
        with warnings.catch_warnings():  # "invalid decimal literal" and the like: not output
            warnings.simplefilter("ignore", SyntaxWarning)
            module = ast.parse(text)
    except SyntaxError as error:
        raise ExportError(f"python artifact, line {error.lineno}: {error.msg}") from error
    functions = [node for node in module.body if isinstance(node, ast.FunctionDef)]
    if len(functions) != 1:
        raise ExportError(f"python artifact must define exactly one function, got {len(functions)}")
    function = functions[0]
    for index, node in enumerate(module.body):
        if isinstance(node, ast.FunctionDef):
            continue
        if index == 0 and isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant):
            continue  # docstring
        if isinstance(node, ast.Assign):
            for target in node.targets:
                _check_target(target, function.name)
            if not _is_literal(node.value):
                raise _fail(node, f"an assigned value must be a literal: {ast.unparse(node.value)}")
            continue  # FEATURES = (...)
        raise _fail(node, f"unsupported module statement {type(node).__name__}")
    arguments = function.args
    if function.decorator_list:
        raise _fail(function.decorator_list[0], f"a decorator on {function.name}")
    if function.returns is not None:
        raise _fail(function.returns, f"a return annotation on {function.name}")
    if arguments.defaults or arguments.kw_defaults:
        raise _fail(function, f"a default argument value on {function.name}")
    if (
        [argument.arg for argument in arguments.args] != ["obs"]
        or arguments.vararg
        or arguments.kwarg
        or arguments.kwonlyargs
        or arguments.posonlyargs
    ):
        raise _fail(function, f"function {function.name} must take exactly one argument, obs")
    if arguments.args[0].annotation is not None:
        raise _fail(arguments.args[0], "an annotation on obs")
    body = list(function.body)
    if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
        body = body[1:]
    program = _block(body, function)
    return PythonPolicy(function.name, program)


def _check_target(target: ast.expr, function: str) -> None:
    """A module-level assignment may bind only an upper-case constant name."""
    if not isinstance(target, ast.Name):
        raise _fail(target, f"an assignment target must be a plain name, got {ast.unparse(target)}")
    name = target.id
    if not re.fullmatch(r"[A-Z][A-Z0-9_]*", name) or name == function:
        raise _fail(
            target,
            f"an assignment target must be an upper-case constant name (not a builtin such as "
            f"float, a dunder or the function {function}), got {name}",
        )


def _is_literal(node: ast.expr) -> bool:
    try:
        ast.literal_eval(node)
    except ValueError:
        return False
    return True


def _block(statements: list[ast.stmt], owner: ast.AST) -> Program:
    if not statements:
        raise _fail(owner, "a branch ends without returning a value")
    first, rest = statements[0], statements[1:]
    if isinstance(first, ast.Return):
        if first.value is None:
            raise _fail(first, "return must give a value")
        return _value(first.value)
    if isinstance(first, ast.Pass):
        return _block(rest, owner)
    if isinstance(first, ast.If):
        # Statements after the if run when a branch falls through to them.
        return Choose(
            _condition(first.test),
            _block(first.body + rest, first),
            _block(first.orelse + rest, first),
        )
    raise _fail(first, f"unsupported statement {type(first).__name__}")


def _value(node: ast.expr) -> Program:
    if isinstance(node, ast.IfExp):
        return Choose(_condition(node.test), _value(node.body), _value(node.orelse))
    number = _number(node)
    if not isinstance(number, float):
        raise _fail(node, f"return value must be a float literal, got {ast.unparse(node)}")
    return Action(number)


def _number(node: ast.expr) -> float | int | None:
    sign = 1
    while isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub | ast.UAdd):
        if isinstance(node.op, ast.USub):
            sign = -sign
        node = node.operand
    if not isinstance(node, ast.Constant) or isinstance(node.value, bool):
        return None
    value = node.value
    if isinstance(value, float):
        return value if sign > 0 else -value
    if isinstance(value, int):
        return value * sign
    return None


def _feature(node: ast.expr) -> int | None:
    """``i`` for ``float(obs[i])``; None for anything that is no feature at all."""
    converted = (
        isinstance(node, ast.Call)
        and isinstance(node.func, ast.Name)
        and node.func.id == "float"
        and len(node.args) == 1
        and not node.keywords
    )
    index = _subscript(node.args[0] if converted else node)  # type: ignore[attr-defined]
    if index is not None and not converted:
        raise _fail(
            node,
            f"compare float({ast.unparse(node)}), as the exporter does: without float() a "
            "NumPy float32 observation is compared in float32, not as the tree compares it",
        )
    return index


def _subscript(node: ast.expr) -> int | None:
    if (
        isinstance(node, ast.Subscript)
        and isinstance(node.value, ast.Name)
        and node.value.id == "obs"
        and isinstance(node.slice, ast.Constant)
        and type(node.slice.value) is int
        and node.slice.value >= 0
    ):
        return node.slice.value
    return None


def _condition(node: ast.expr) -> Condition:
    if isinstance(node, ast.BoolOp):
        operands = tuple(_condition(value) for value in node.values)
        return All(operands) if isinstance(node.op, ast.And) else Any_(operands)
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.Not):
        return Not(_condition(node.operand))
    if isinstance(node, ast.Constant) and type(node.value) in (bool, int):
        return Truth(bool(node.value))  # if 0: / if 1: a dead or a certain branch
    if isinstance(node, ast.Compare):
        if len(node.ops) != 1:
            raise _fail(node, f"chained comparisons are not supported: {ast.unparse(node)}")
        op_type = type(node.ops[0])
        if op_type not in _OPERATORS:
            raise _fail(node, f"unsupported comparison {ast.unparse(node)}")
        op = _OPERATORS[op_type]
        left, right = node.left, node.comparators[0]
        feature, constant = _feature(left), _number(right)
        if feature is None:
            feature, constant, op = _feature(right), _number(left), _FLIPPED[op]
        if feature is None or constant is None:
            raise _fail(node, f"a comparison must be obs[i] against a number: {ast.unparse(node)}")
        if isinstance(constant, int):
            # Python compares a float with an int exactly; keep it exact or refuse.
            if float(constant) != constant:
                raise _fail(node, f"integer {constant} is not exactly a float64")
            constant = float(constant)
        return Compare(feature, op, constant, "f64")
    raise _fail(node, f"unsupported condition {ast.unparse(node)}")
