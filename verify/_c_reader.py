"""Read a ``c`` export back with pycparser: one ``static inline`` function of if/else.

Before pycparser sees the text, comments are removed and the preprocessor
lines are checked and dropped. Only what the exporter writes is accepted:
``#include`` of a standard header, the include guard (``#ifndef G`` /
``#define G`` ... ``#endif``), object-like ``#define``s, and a format guard
``#if ...`` whose first branch holds only ``#error`` lines (its ``#else``
branch is the code). Any other conditional is refused, so the reader never
reads code the compiler would skip.

Inside the function: ``if``/``else`` (with or without braces), ``return``
of a constant or of ``c ? a : b``, ``(void)obs;``, and conditions comparing
``obs[i]`` with a constant through ``<= < >= > == !=``, joined by
``&& || !``. Constants are read exactly: a hex float with
:func:`float.fromhex`-like exact parsing, a decimal one rounded once from
its exact value. Comparisons follow C's usual arithmetic conversions.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from fractions import Fraction
from typing import Any, Literal

from pycparser import c_ast, c_parser

from romanesco.errors import ExportError

from ._domain import Domain, float_of_fraction
from ._program import (
    Action,
    All,
    Any_,
    Arithmetic,
    Choose,
    Compare,
    Condition,
    Not,
    Operator,
    Program,
    Truth,
)

__all__ = ["CPolicy", "read_c"]

_TYPES: dict[str, Domain] = {"double": "f64", "float": "f32", "int32_t": "i32"}
_FLIPPED: dict[str, Operator] = {"<=": ">=", "<": ">", ">=": "<=", ">": "<", "==": "==", "!=": "!="}
_PRELUDE = "typedef int int32_t;"  # pycparser must know the type name; C's own stdint.h does it
_INT64 = (-(2**63), 2**63 - 1)


@dataclass(frozen=True, slots=True)
class CPolicy:
    """A read-back C export: name, the ``obs`` array's element domain and length, the result."""

    name: str
    input_domain: Domain
    n_inputs: int
    output_domain: Domain
    program: Program


def _fail(node: Any, message: str) -> ExportError:
    coord = getattr(node, "coord", None)
    line = getattr(coord, "line", None)
    return ExportError(f"c artifact, line {line}: {message}" if line else f"c artifact: {message}")


def _strip_comments(text: str) -> str:
    """Replace comments by spaces, keeping line breaks (the subset has no string literals)."""
    pattern = re.compile(r"/\*.*?\*/|//[^\n]*", re.S)
    return pattern.sub(lambda match: re.sub(r"[^\n]", " ", match.group(0)), text)


def _preprocess(text: str) -> str:
    """Check and blank the preprocessor lines; return code with the same line numbers."""
    if "\\\n" in text:
        raise ExportError("c artifact: line continuations are outside the exported subset")
    lines = _strip_comments(text).split("\n")
    out: list[str] = []
    # One entry per open conditional: "guard" (include guard), "refuse" (#if ... #error),
    # "code" (the #else branch of a refusal).
    stack: list[str] = []
    pending_guard: str | None = None
    for number, line in enumerate(lines, start=1):
        stripped = line.strip()
        if not stripped.startswith("#"):
            if stack and stack[-1] == "refuse" and stripped:
                raise ExportError(
                    f"c artifact, line {number}: code inside an #if branch that is not an #error "
                    "guard is outside the exported subset"
                )
            out.append(line)
            pending_guard = None if stripped else pending_guard
            continue
        words = stripped[1:].split()
        directive = words[0] if words else ""
        out.append("")
        if directive == "include" and re.fullmatch(r"#\s*include\s*<[a-z0-9_]+\.h>", stripped):
            continue
        if directive == "ifndef" and len(words) == 2:
            stack.append("guard")
            pending_guard = words[1]
            continue
        if directive == "define" and len(words) >= 2 and re.fullmatch(r"[A-Za-z_]\w*", words[1]):
            if pending_guard is not None and words[1] != pending_guard:
                raise ExportError(
                    f"c artifact, line {number}: the include guard defines {words[1]}"
                )
            pending_guard = None
            continue
        if directive == "if":
            stack.append("refuse")
            continue
        if directive == "error" and stack and stack[-1] == "refuse":
            continue
        if directive == "else" and stack and stack[-1] == "refuse":
            stack[-1] = "code"
            continue
        if directive == "endif" and stack:
            stack.pop()
            continue
        raise ExportError(
            f"c artifact, line {number}: unsupported preprocessor line {stripped!r} (the reader "
            "accepts #include <...>, the include guard, #define and an #if/#error/#else guard)"
        )
    if stack:
        raise ExportError("c artifact: an #if or #ifndef is never closed by #endif")
    return "\n".join(out)


def read_c(text: str) -> CPolicy:
    """Parse a C export into a :class:`CPolicy`.

    Raises
    ------
    ExportError
        On a parse error or anything outside the exported subset.
    """
    code = _PRELUDE + _preprocess(text)  # the prelude shares line 1, so lines keep their numbers
    try:
        unit = c_parser.CParser().parse(code, filename="artifact")
    except c_parser.ParseError as error:
        raise ExportError(f"c artifact: cannot parse: {error}") from error
    functions = [item for item in unit.ext if isinstance(item, c_ast.FuncDef)]
    others = [
        item
        for item in unit.ext
        if not isinstance(item, c_ast.FuncDef)
        and not (isinstance(item, c_ast.Typedef) and item.name == "int32_t")
    ]
    if others:
        raise _fail(others[0], f"unsupported top-level {type(others[0]).__name__}")
    if len(functions) != 1:
        raise ExportError(f"c artifact must define exactly one function, got {len(functions)}")
    function = functions[0]
    declaration = function.decl
    function_type = declaration.type
    if not isinstance(function_type, c_ast.FuncDecl):
        raise _fail(declaration, "expected a function")
    output_domain = _scalar(function_type.type, "the return type")
    parameters = function_type.args.params if function_type.args else []
    if len(parameters) != 1:
        raise _fail(declaration, f"{declaration.name} must take one parameter, const T obs[N]")
    parameter = parameters[0]
    array = parameter.type
    if (
        parameter.name != "obs"
        or not isinstance(array, c_ast.ArrayDecl)
        or not isinstance(array.type, c_ast.TypeDecl)
        or "const" not in array.type.quals
        or not isinstance(array.dim, c_ast.Constant)
        or array.dim.type != "int"
    ):
        raise _fail(parameter, "the parameter must be const T obs[N] with a constant N")
    input_domain = _scalar(array.type, "obs")
    n_inputs = _integer_literal(array.dim.value, array.dim)
    reader = _FunctionReader(input_domain, output_domain, n_inputs)
    program = reader.block(list(function.body.block_items or []), function.body)
    return CPolicy(declaration.name, input_domain, n_inputs, output_domain, program)


def _scalar(node: Any, what: str) -> Domain:
    if (
        isinstance(node, c_ast.TypeDecl)
        and isinstance(node.type, c_ast.IdentifierType)
        and len(node.type.names) == 1
        and node.type.names[0] in _TYPES
    ):
        return _TYPES[node.type.names[0]]
    raise _fail(node, f"{what} must be double, float or int32_t")


def _integer_literal(text: str, node: Any) -> int:
    body = text.rstrip("lL")
    if body != text.rstrip("uUlL"):
        raise _fail(node, f"unsigned constant {text} is outside the exported subset")
    try:
        if re.fullmatch(r"0[xX][0-9a-fA-F]+", body):
            return int(body, 16)
        if re.fullmatch(r"0[0-7]*", body):
            return int(body, 8)
        if re.fullmatch(r"[1-9][0-9]*", body):
            return int(body)
    except ValueError:
        pass
    raise _fail(node, f"unsupported integer constant {text}")


def _float_literal(text: str, node: Any) -> tuple[float, Domain]:
    """An exact reading of a C floating constant: its value in its own type."""
    suffix = text[-1] if text[-1] in "fFlL" else ""
    if suffix in ("l", "L"):
        raise _fail(node, f"long double constant {text} is outside the exported subset")
    body = text[:-1] if suffix else text
    domain: Domain = "f32" if suffix else "f64"
    hex_match = re.fullmatch(r"0[xX]([0-9a-fA-F]*)(?:\.([0-9a-fA-F]*))?[pP]([+-]?[0-9]+)", body)
    if hex_match:
        whole, fraction, exponent = hex_match.groups()
        fraction = fraction or ""
        digits = int((whole or "0") + fraction, 16) if (whole or fraction) else 0
        value = Fraction(digits) * Fraction(2) ** (int(exponent) - 4 * len(fraction))
    else:
        try:
            value = Fraction(body)  # exact decimal
        except ValueError as error:
            raise _fail(node, f"unsupported floating constant {text}") from error
    return float_of_fraction(value, "f32" if domain == "f32" else "f64"), domain


class _FunctionReader:
    def __init__(self, input_domain: Domain, output_domain: Domain, n_inputs: int) -> None:
        self.input_domain = input_domain
        self.output_domain = output_domain
        self.n_inputs = n_inputs

    def block(self, items: list[Any], owner: Any) -> Program:
        if not items:
            raise _fail(owner, "a branch ends without returning a value")
        first, rest = items[0], items[1:]
        if isinstance(first, c_ast.Compound):
            return self.block(list(first.block_items or []) + rest, first)
        if isinstance(first, c_ast.Return):
            if first.expr is None:
                raise _fail(first, "return must give a value")
            return self.value(first.expr)
        if isinstance(first, c_ast.If):
            then = [first.iftrue] if first.iftrue is not None else []
            otherwise = [first.iffalse] if first.iffalse is not None else []
            return Choose(
                self.condition(first.cond),
                self.block(then + rest, first),
                self.block(otherwise + rest, first),
            )
        if (
            isinstance(first, c_ast.Cast)
            and _type_names(first.to_type) == ["void"]
            and isinstance(first.expr, c_ast.ID)
            and first.expr.name == "obs"
        ):
            return self.block(rest, owner)  # (void)obs; marks the parameter used
        if isinstance(first, c_ast.EmptyStatement):
            return self.block(rest, owner)
        raise _fail(first, f"unsupported statement {type(first).__name__}")

    def value(self, node: Any) -> Program:
        if isinstance(node, c_ast.TernaryOp):
            return Choose(
                self.condition(node.cond), self.value(node.iftrue), self.value(node.iffalse)
            )
        constant, domain = self.constant(node)
        return Action(self.convert(constant, domain, node))

    def convert(self, value: float | int, domain: Domain, node: Any) -> float | int:
        """Convert a constant to the return type, as the compiler does at compile time."""
        if self.output_domain == "i32":
            if domain != "i32":
                raise _fail(node, "an int32_t function must return an integer constant")
            if not -(2**31) <= int(value) < 2**31:
                raise _fail(node, f"{value} does not fit in int32_t")
            return int(value)
        target = self.output_domain
        assert target in ("f64", "f32")
        return float_of_fraction(float(value) if value == 0 else Fraction(value), target)

    def constant(self, node: Any) -> tuple[float | int, Domain]:
        """Fold a constant expression: literals, unary +/-, integer + and -, casts."""
        if isinstance(node, c_ast.Constant):
            if node.type in ("int", "long int", "long long int", "unsigned int", "long", "char"):
                if node.type == "char":
                    raise _fail(node, "character constants are outside the exported subset")
                return _integer_literal(node.value, node), "i32"
            if node.type in ("double", "float", "long double"):
                return _float_literal(node.value, node)
            raise _fail(node, f"unsupported constant {node.value}")
        if isinstance(node, c_ast.UnaryOp) and node.op in ("-", "+"):
            value, domain = self.constant(node.expr)
            return (-value if node.op == "-" else value), domain
        if isinstance(node, c_ast.BinaryOp) and node.op in ("+", "-"):
            left, left_domain = self.constant(node.left)
            right, right_domain = self.constant(node.right)
            if left_domain != "i32" or right_domain != "i32":
                raise _fail(node, "floating-point arithmetic is outside the exported subset")
            result = left + right if node.op == "+" else left - right
            if not _INT64[0] <= int(result) <= _INT64[1]:
                raise _fail(node, f"{result} overflows")
            return result, "i32"
        raise _fail(node, f"unsupported expression {type(node).__name__}")

    def feature(self, node: Any) -> int | None:
        if (
            isinstance(node, c_ast.ArrayRef)
            and isinstance(node.name, c_ast.ID)
            and node.name.name == "obs"
            and isinstance(node.subscript, c_ast.Constant)
        ):
            index = _integer_literal(node.subscript.value, node.subscript)
            if index >= self.n_inputs:
                raise _fail(node, f"obs[{index}] is out of bounds (obs has {self.n_inputs})")
            return index
        return None

    def condition(self, node: Any) -> Condition:
        if isinstance(node, c_ast.UnaryOp) and node.op == "!":
            return Not(self.condition(node.expr))
        if isinstance(node, c_ast.BinaryOp) and node.op in ("&&", "||"):
            pair = (self.condition(node.left), self.condition(node.right))
            return All(pair) if node.op == "&&" else Any_(pair)
        if isinstance(node, c_ast.Constant) and node.type == "int":
            return Truth(_integer_literal(node.value, node) != 0)
        if isinstance(node, c_ast.BinaryOp) and node.op in _FLIPPED:
            op: Operator = _FLIPPED[_FLIPPED[node.op]]
            feature, other = self.feature(node.left), node.right
            if feature is None:
                feature, other, op = self.feature(node.right), node.left, _FLIPPED[op]
            if feature is None:
                raise _fail(node, "a comparison must be obs[i] against a constant")
            constant, domain = self.constant(other)
            return Compare(feature, op, constant, self.arithmetic(domain, constant, node))
        raise _fail(node, f"unsupported condition {type(node).__name__}")

    def arithmetic(self, constant_domain: Domain, constant: float | int, node: Any) -> Arithmetic:
        """C's usual arithmetic conversions for obs[i] (input domain) against a constant."""
        pair = {self.input_domain, constant_domain}
        if "f64" in pair:
            chosen: Arithmetic = "f64"
        elif "f32" in pair:
            chosen = "f32"
        else:
            return "int"
        if constant_domain == "i32":
            # An integer constant converted to floating point must not round.
            target: Literal["f64", "f32"] = "f64" if chosen == "f64" else "f32"
            if float_of_fraction(Fraction(int(constant)), target) != constant:
                raise _fail(node, f"integer {constant} is not exactly representable")
        return chosen


def _type_names(node: Any) -> list[str]:
    inner = getattr(node, "type", None)
    inner = getattr(inner, "type", None)
    return list(getattr(inner, "names", []))
