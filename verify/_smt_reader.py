"""Read the SMT-LIB exports back with z3's own parser (:func:`z3.parse_smt2_string`).

Before z3 sees the file, a tokenizer of the SMT-LIB 2.6 lexicon (``;``
comments, string literals with ``""`` escapes, ``|quoted symbols|``, both
able to hold ``;`` and line breaks) splits it into top-level commands, and
only this grammar is accepted:

- ``smtlib`` and ``smtlib-fp``: exactly one command, ``(define-fun NAME
  ((P1 S) ... (Pn S)) S BODY)`` with ``n`` the tree's feature count and ``S``
  ``Real`` or ``(_ FloatingPoint 11 53)`` (``Float64``); nothing else, not
  ``define-fun-rec``, ``set-info`` or a second definition. z3 then parses
  the whole file, and the reader applies ``NAME`` to fresh inputs.
- ``smtlib-rules``: ``(declare-const obs_i (_ FloatingPoint 11 53))`` for
  inputs, one more ``declare-const`` of that sort for the action, and
  ``(assert ...)`` commands, which are the rules.

Parameter names must be distinct. The terms z3 builds must use only total,
fully specified operations (:data:`_OPERATIONS`): Boolean connectives,
``ite``, ``=``, comparisons, numerals and floating-point literals, ``-``,
``+``, ``*`` and ``/`` by a non-zero numeral over ``Real``, ``fp.neg``,
``fp.abs`` and the ``fp.is*`` tests over ``Float64``. Not quantifiers,
other functions, ``/`` by a term (``(/ x 0.0)`` is unspecified, and solvers
give it different values), ``fp.min`` and ``fp.max`` (unspecified on zeros
of both signs), conversions or rounded operations.

Anything else is an :class:`ExportError` naming the line and the command.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any

import z3

from romanesco.errors import ExportError

__all__ = ["SmtFunction", "SmtRules", "read_smt_function", "read_smt_rules"]

_FP64 = "(_ FloatingPoint 11 53)"
_FP64_SORTS = {_FP64, "Float64"}

#: Core and theory symbols a function may not be named: z3 overloads them, other solvers refuse.
_RESERVED = frozenset(
    [
        "true",
        "false",
        "not",
        "and",
        "or",
        "xor",
        "ite",
        "distinct",
        "let",
        "forall",
        "exists",
        "match",
        "par",
        "as",
        "div",
        "mod",
        "abs",
        "fp",
        "RNE",
        "roundNearestTiesToEven",
    ]
)

#: The z3 operations a read-back term may use: total and fully specified in SMT-LIB.
_OPERATIONS = frozenset(
    getattr(z3, f"Z3_OP_{name}")
    for name in (
        "TRUE",
        "FALSE",
        "AND",
        "OR",
        "NOT",
        "ITE",
        "EQ",
        "DISTINCT",
        "IMPLIES",
        "XOR",
        "IFF",
        "ANUM",
        "TO_REAL",
        "UMINUS",
        "ADD",
        "SUB",
        "MUL",
        "LE",
        "LT",
        "GE",
        "GT",
        "BNUM",
        "FPA_NUM",
        "FPA_PLUS_INF",
        "FPA_MINUS_INF",
        "FPA_NAN",
        "FPA_PLUS_ZERO",
        "FPA_MINUS_ZERO",
        "FPA_FP",
        "FPA_LE",
        "FPA_LT",
        "FPA_GE",
        "FPA_GT",
        "FPA_EQ",
        "FPA_NEG",
        "FPA_ABS",
        "FPA_IS_NAN",
        "FPA_IS_INF",
        "FPA_IS_ZERO",
        "FPA_IS_NEGATIVE",
        "FPA_IS_POSITIVE",
        "FPA_IS_NORMAL",
        "FPA_IS_SUBNORMAL",
    )
)


@dataclass(frozen=True, slots=True)
class SmtFunction:
    """A read-back ``define-fun``: its name and its body applied to ``inputs``."""

    name: str
    inputs: tuple[Any, ...]
    term: Any


@dataclass(frozen=True, slots=True)
class SmtRules:
    """Read-back rules: the inputs, the output constant and the assertions over them."""

    inputs: tuple[Any, ...]
    output: Any
    assertions: tuple[Any, ...]


@dataclass(frozen=True, slots=True)
class _Token:
    text: str
    line: int


Expression = _Token | list["Expression"]


def _tokens(text: str, what: str) -> list[_Token]:
    """The SMT-LIB 2.6 tokens of ``text``: parentheses, strings, quoted symbols, the rest."""
    tokens: list[_Token] = []
    index, line, size = 0, 1, len(text)
    while index < size:
        char = text[index]
        if char == "\n":
            line += 1
            index += 1
        elif char.isspace():
            index += 1
        elif char == ";":
            end = text.find("\n", index)
            index = size if end < 0 else end
        elif char in "()":
            tokens.append(_Token(char, line))
            index += 1
        elif char == '"':
            end = index + 1
            while True:
                end = text.find('"', end)
                if end < 0:
                    raise ExportError(f"{what} artifact, line {line}: a string is never closed")
                if text.startswith('""', end):
                    end += 2  # an escaped quote
                    continue
                break
            tokens.append(_Token(text[index : end + 1], line))
            line += text.count("\n", index, end)
            index = end + 1
        elif char == "|":
            end = text.find("|", index + 1)
            if end < 0:
                raise ExportError(f"{what} artifact, line {line}: a |symbol| is never closed")
            tokens.append(_Token(text[index : end + 1], line))
            line += text.count("\n", index, end)
            index = end + 1
        else:
            match = re.compile(r'[^\s()";|]+').match(text, index)
            assert match is not None
            tokens.append(_Token(match.group(0), line))
            index = match.end()
    return tokens


def _commands(text: str, what: str) -> list[list[Expression]]:
    """The top-level commands of ``text``, each a nested list of tokens."""
    stack: list[list[Expression]] = [[]]
    for token in _tokens(text, what):
        if token.text == "(":
            opened: list[Expression] = [token]  # the opening token keeps its line
            stack[-1].append(opened)
            stack.append(opened)
        elif token.text == ")":
            if len(stack) == 1:
                raise ExportError(f"{what} artifact, line {token.line}: an unmatched ')'")
            stack.pop()
        else:
            if len(stack) == 1:
                raise ExportError(
                    f"{what} artifact, line {token.line}: {token.text!r} outside a command"
                )
            stack[-1].append(token)
    if len(stack) != 1:
        raise ExportError(f"{what} artifact: a '(' is never closed")
    commands = []
    for item in stack[0]:
        assert isinstance(item, list)
        commands.append(item)
    return commands


def _line(command: list[Expression]) -> int:
    first = command[0]
    assert isinstance(first, _Token)
    return first.line


def _head(command: list[Expression]) -> str:
    """The command's name (``define-fun``), or ``''`` when it has none."""
    return command[1].text if len(command) > 1 and isinstance(command[1], _Token) else ""


def _text(expression: Expression) -> str:
    if isinstance(expression, _Token):
        return expression.text
    return "(" + " ".join(_text(item) for item in expression[1:]) + ")"


def _parse(text: str, what: str) -> list[Any]:
    try:
        return list(z3.parse_smt2_string(text))
    except z3.Z3Exception as error:
        message = error.value.decode() if isinstance(error.value, bytes) else str(error.value)
        raise ExportError(f"{what} artifact: z3 cannot parse it: {message.strip()}") from error


def _check_terms(terms: list[Any], known: list[Any], what: str) -> None:
    """Refuse any operation outside :data:`_OPERATIONS` and any constant not in ``known``."""
    names = {item.get_id() for item in known}
    seen: set[int] = set()
    stack = list(terms)
    while stack:
        node = stack.pop()
        if node.get_id() in seen:
            continue
        seen.add(node.get_id())
        if z3.is_quantifier(node) or z3.is_var(node):
            raise ExportError(f"{what} artifact: a quantifier is outside the grammar")
        kind = node.decl().kind()
        if kind == z3.Z3_OP_UNINTERPRETED:
            if node.num_args() or node.get_id() not in names:
                raise ExportError(
                    f"{what} artifact: the function {node.decl().name()} is outside the grammar"
                )
        elif kind == z3.Z3_OP_DIV:
            divisor = z3.simplify(node.arg(1))
            if not z3.is_rational_value(divisor) or divisor.as_fraction() == 0:
                divided = str(node.arg(1)).replace("romanesco_input_", "parameter ")
                raise ExportError(
                    f"{what} artifact: / by {divided}: only division by a non-zero numeral "
                    "is specified in SMT-LIB"
                )
        elif kind not in _OPERATIONS:
            raise ExportError(
                f"{what} artifact: the operation {node.decl().name()} is outside the grammar "
                "(only total, fully specified ones)"
            )
        stack.extend(node.children())


def read_smt_function(text: str, n_inputs: int, real: bool) -> SmtFunction:
    """Read an ``smtlib`` (``real``) or ``smtlib-fp`` export for ``n_inputs`` features."""
    what = "smtlib" if real else "smtlib-fp"
    sort_text = "Real" if real else _FP64
    sorts = {"Real"} if real else _FP64_SORTS
    commands = _commands(text, what)
    for command in commands:
        if _head(command) != "define-fun":
            raise ExportError(
                f"{what} artifact, line {_line(command)}: the command {_head(command) or '()'} "
                "is outside the grammar (one define-fun and comments)"
            )
    if len(commands) != 1:
        lines = ", ".join(str(_line(command)) for command in commands)
        raise ExportError(
            f"{what} artifact must hold exactly one define-fun, got {len(commands)} (lines {lines})"
        )
    (command,) = commands
    where = f"{what} artifact, line {_line(command)}"
    if len(command) != 6 or not isinstance(command[2], _Token) or not isinstance(command[3], list):
        raise ExportError(f"{where}: expected (define-fun NAME ((P S) ...) S BODY)")
    name = command[2].text
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name) or name in _RESERVED:
        raise ExportError(f"{where}: the function's name must be a plain symbol, got {name}")
    parameters = command[3][1:]
    if len(parameters) != n_inputs:
        raise ExportError(
            f"{where}: {name} takes {len(parameters)} parameters, the tree has {n_inputs} features"
        )
    for parameter in parameters:
        if not (
            isinstance(parameter, list)
            and len(parameter) == 3
            and isinstance(parameter[1], _Token)
            and re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", parameter[1].text)
            and _text(parameter[2]) in sorts
        ):
            raise ExportError(
                f"{where}: a parameter must be (NAME {sort_text}), got {_text(parameter)}"
            )
    names = [parameter[1].text for parameter in parameters]  # type: ignore[index,union-attr]
    doubled = sorted({item for item in names if names.count(item) > 1})
    if doubled:
        raise ExportError(f"{where}: the parameter {doubled[0]} is declared twice")
    if _text(command[4]) not in sorts:
        raise ExportError(f"{where}: {name} must return {sort_text}, got {_text(command[4])}")
    sort = z3.RealSort() if real else z3.Float64()
    inputs = tuple(z3.Const(f"romanesco_input_{index}", sort) for index in range(n_inputs))
    output = z3.Const("romanesco_output", sort)
    declarations = "".join(
        f"(declare-const romanesco_input_{index} {sort_text})" for index in range(n_inputs)
    )
    call = f"({name} {' '.join(str(item) for item in inputs)})" if n_inputs else name
    assertions = _parse(
        f"{text}\n{declarations}(declare-const romanesco_output {sort_text})"
        f"(assert (= romanesco_output {call}))",
        what,
    )
    if len(assertions) != 1:
        raise ExportError(f"{what} artifact must hold no assertion, got {len(assertions) - 1}")
    (equation,) = assertions
    if not z3.is_eq(equation) or not equation.arg(0).eq(output):
        raise ExportError(f"{what} artifact: the define-fun does not return {sort_text}")
    _check_terms([equation.arg(1)], list(inputs), what)
    return SmtFunction(name, inputs, equation.arg(1))


def read_smt_rules(text: str, n_inputs: int) -> SmtRules:
    """Read an ``smtlib-rules`` export: inputs ``obs_0 .. obs_{n-1}`` and one output constant."""
    declared: list[tuple[str, str]] = []
    for command in _commands(text, "smtlib-rules"):
        head = _head(command)
        where = f"smtlib-rules artifact, line {_line(command)}"
        if head == "declare-const" and len(command) == 4 and isinstance(command[2], _Token):
            declared.append((command[2].text, _text(command[3])))
        elif head != "assert":
            raise ExportError(
                f"{where}: the command {head or '()'} is outside the grammar "
                "(declare-const, assert and comments)"
            )
    outputs = [name for name, _ in declared if not re.fullmatch(r"obs_[0-9]+", name)]
    if len(outputs) != 1:
        raise ExportError(
            f"smtlib-rules artifact must declare exactly one output besides obs_i, got {outputs}"
        )
    for name, sort in declared:
        if " ".join(sort.split()) not in _FP64_SORTS:
            raise ExportError(f"smtlib-rules artifact: {name} must be {_FP64}, got {sort}")
    assertions = _parse(text, "smtlib-rules")
    inputs = tuple(z3.FP(f"obs_{index}", z3.Float64()) for index in range(n_inputs))
    extra = {name for name, _ in declared if name.startswith("obs_")} - {
        f"obs_{index}" for index in range(n_inputs)
    }
    if extra:
        raise ExportError(
            f"smtlib-rules artifact declares inputs beyond obs_{n_inputs - 1}: {extra}"
        )
    output = z3.FP(outputs[0], z3.Float64())
    _check_terms(assertions, [*inputs, output], "smtlib-rules")
    return SmtRules(inputs, output, tuple(assertions))
