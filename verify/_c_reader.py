"""Read a ``c`` export back with pycparser: one ``static inline`` function of if/else.

The reader accepts exactly this grammar and refuses anything else with the
line and the construct named, so it never reads code other than what a
compiler compiles:

- Bytes: LF or CRLF line ends (a lone CR is refused).
- Lexing: comments (``/* */``, ``//``) become spaces, found by a scanner
  that knows string and character literals; trigraphs, digraphs and
  backslash-newline continuations are refused (each can hide a directive).
- Directives, in this order: an optional include guard ``#ifndef G`` /
  ``#define G`` as the first two lines and its ``#endif`` as the last
  (``G`` not a reserved name); ``#include <float.h>`` and
  ``#include <stdint.h>``; object-like ``#define NAME_X INTEGER`` constants
  (decimal, defined once) whose name starts with the function's upper-case
  name and ``_`` and is never used in the code; at most one format guard
  ``#if C`` / ``#error`` / (``#elif C`` / ``#error``)... / ``#else`` / code /
  ``#endif`` whose conditions are the exporter's own
  (:data:`GUARD_CONDITIONS`), each branch holding exactly one ``#error``.
  Nothing else: no ``#ifdef``, ``#undef``, ``#pragma``, ``#line``, other
  includes. No macro, include guard or function is named with a reserved
  name (``_X``, ``__x``), a ``<float.h>``/``<stdint.h>`` name or a name a
  guard tests, so none can silence a guard.
- Top level: the function, and before it at most the exporter's
  :func:`~romanesco.exporters.constant_probe` typedef, which stops gcc's
  ``-fsingle-precision-constant``; an unsuffixed floating constant needs it.
- Code: one function ``T NAME(const T obs[N])``, ``T`` one of ``double``,
  ``float``, ``int32_t``; inside it ``if``/``else`` (with or without
  braces), ``return`` of a constant or of ``c ? a : b``, ``(void)obs;``, and
  conditions comparing ``obs[i]`` with a constant through
  ``<= < >= > == !=`` on either side, joined by ``&& || !``.
- The bits variant (``--c-compare bits``): the exporter's key prelude
  (:func:`~romanesco.exporters.bits_prelude`, compared as a syntax tree),
  conditions ``key[i] OP UINTw_C(K)``, leaves ``cell.bits = UINTw_C(B);``
  and one final ``return cell.value;``.
- Constants: integers (decimal, hex, octal, ``l``/``ll`` suffixes) of at
  most ``INT32_MAX`` in magnitude, typed as C types them where ``int`` has
  16 bits and 32: one that is ``unsigned`` for either (``0x8000`` on AVR),
  and unary ``-`` or binary ``+``/``-`` that overflows its type for either,
  is refused. Floating constants (hex or decimal, ``f`` suffix) must be
  exactly a value of their type, so their value is the same under every
  ``FLT_EVAL_METHOD`` (x87 keeps ``0.1`` in long double). Comparisons follow
  C's usual arithmetic conversions, except that ``int32_t`` against ``float``
  (a rounding conversion) is refused; a ``?:`` takes one type in both
  branches.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from fractions import Fraction
from typing import Any, Literal

from pycparser import c_ast, c_parser

from romanesco.errors import ExportError
from romanesco.exporters import GUARD_CONDITIONS, bits_prelude, c_hex, constant_probe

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
# pycparser must know the type names, which <stdint.h> gives a compiler; each sits on line 1.
_PRELUDE = (
    "typedef int int32_t; typedef unsigned int uint32_t; typedef unsigned long long uint64_t;"
)
_PRELUDE_ITEMS = 3
_INT32_MAX = 2**31 - 1
_INT16_MAX = 2**15 - 1
_INCLUDES = ("float.h", "stdint.h")
_GUARDS = {" ".join(condition.split()): condition for condition in GUARD_CONDITIONS}
_GUARD_NAMES = frozenset(
    word for condition in GUARD_CONDITIONS for word in re.findall(r"[A-Za-z_]\w*", condition)
)
#: Names <float.h> and <stdint.h> reserve (C99 7.7, 7.18, 7.26.8).
_HEADER_PREFIXES = ("FLT_", "DBL_", "LDBL_", "DECIMAL_DIG", "INT", "UINT", "PTRDIFF_", "SIZE_",
                    "SIG_ATOMIC_", "WCHAR_", "WINT_")  # fmt: skip
_DIGRAPHS = re.compile(r"<:|:>|<%|%>|%:")
_TRIGRAPH = re.compile(r"\?\?[=(/)'<!>-]")
_CONTINUATION = re.compile(r"\\[ \t\f\v\r]*\n")


@dataclass(frozen=True, slots=True)
class CPolicy:
    """A read-back C export.

    ``name``, the ``obs`` array's element domain and length, the result's
    domain and the decision ``program``; ``guards`` holds the format guard's
    conditions (empty without one); ``bits`` is 64 or 32 for the bits
    variant (then ``program`` compares keys and returns bit patterns), else 0;
    ``probe`` is whether the exporter's :func:`~romanesco.exporters.constant_probe`
    is there; ``n_features_macro`` is the value of ``NAME_N_FEATURES`` if defined.
    """

    name: str
    input_domain: Domain
    n_inputs: int
    output_domain: Domain
    program: Program
    guards: tuple[str, ...] = ()
    bits: int = 0
    probe: bool = False
    n_features_macro: int | None = None


def _fail(node: Any, message: str) -> ExportError:
    coord = getattr(node, "coord", None)
    line = getattr(coord, "line", None)
    return ExportError(f"c artifact, line {line}: {message}" if line else f"c artifact: {message}")


def _line_error(number: int, message: str) -> ExportError:
    return ExportError(f"c artifact, line {number}: {message}")


def _line_of(text: str, offset: int) -> int:
    return text.count("\n", 0, offset) + 1


def _scan(text: str) -> tuple[str, str, set[int]]:
    """Comments replaced by spaces, line breaks kept.

    Returns the code, the code with string and character literals blanked
    too (for checks that must not look inside them), and the lines on which
    a comment spanning several lines starts.
    """
    code: list[str] = []
    bare: list[str] = []
    spanning: set[int] = set()
    index, line, size = 0, 1, len(text)
    while index < size:
        char = text[index]
        if text.startswith("/*", index):
            end = text.find("*/", index + 2)
            if end < 0:
                raise _line_error(line, "a /* comment is never closed")
            chunk = text[index : end + 2]
            if "\n" in chunk:
                spanning.add(line)
            blank = re.sub(r"[^\n]", " ", chunk)
            code.append(blank)
            bare.append(blank)
            line += chunk.count("\n")
            index = end + 2
            continue
        if text.startswith("//", index):
            end = text.find("\n", index)
            end = size if end < 0 else end
            code.append(" " * (end - index))
            bare.append(" " * (end - index))
            index = end
            continue
        if char in "\"'":
            end = index + 1
            while end < size and text[end] != char:
                if text[end] == "\n":
                    raise _line_error(line, f"a {char} literal is not closed on its line")
                end += 2 if text[end] == "\\" else 1
            if end >= size:
                raise _line_error(line, f"a {char} literal is never closed")
            code.append(text[index : end + 1])
            bare.append(char + " " * (end - index - 1) + char)
            index = end + 1
            continue
        line += char == "\n"
        code.append(char)
        bare.append(char)
        index += 1
    return "".join(code), "".join(bare), spanning


@dataclass(frozen=True, slots=True)
class _Directives:
    """What the preprocessor lines declared: the macros and the format guard's conditions."""

    code: str
    bare: str
    macros: tuple[tuple[str, int, int], ...]  # name, value, line
    guards: tuple[str, ...]


def _preprocess(text: str) -> _Directives:
    """Check the preprocessor lines against the grammar and blank them, keeping line numbers."""
    for pattern, what in ((_TRIGRAPH, "a trigraph"), (_CONTINUATION, "a line continuation")):
        found = pattern.search(text)
        if found:
            raise _line_error(
                _line_of(text, found.start()),
                f"{what} ({found.group(0).strip()!r}) is outside the exported grammar",
            )
    code, bare, spanning = _scan(text)
    lines = code.split("\n")
    bare_lines = bare.split("\n")
    for number, line in enumerate(bare_lines, start=1):
        found = _DIGRAPHS.search(line)
        if found:
            raise _line_error(number, f"the digraph {found.group(0)!r} is outside the grammar")
    used = [number for number, line in enumerate(lines, start=1) if line.strip()]
    directives = [number for number in used if lines[number - 1].strip().startswith("#")]
    for number in directives:
        if number in spanning:
            raise _line_error(number, "a comment spanning lines inside a directive")
    handled: set[int] = set()
    first = lines[used[0] - 1].strip() if used else ""
    if first.startswith("#") and _words(first)[:1] == ["ifndef"]:
        words = _words(first)
        guard = words[1] if len(words) == 2 else ""
        if not re.fullmatch(r"[A-Za-z][A-Za-z0-9_]*", guard) or _reserved(guard):
            raise _line_error(used[0], f"{first!r} is not an include guard (#ifndef NAME)")
        if len(used) < 3 or _words(lines[used[1] - 1].strip()) != ["define", guard]:
            raise _line_error(
                used[0], f"the include guard #ifndef {guard} must be followed by #define {guard}"
            )
        if _words(lines[used[-1] - 1].strip()) != ["endif"]:
            raise _line_error(
                used[-1], f"the include guard #ifndef {guard} must end with the file's last line"
            )
        handled = {used[0], used[1], used[-1]}
    macros: list[tuple[str, int, int]] = []
    guards: list[str] = []
    state = "top"  # "top", "error" (an #if or #elif branch), "code" (its #else), "done"
    errors = 0  # the #error lines of the current branch
    out = list(lines)
    for number in used:
        if number in handled:
            out[number - 1] = ""
            continue
        stripped = lines[number - 1].strip()
        if not stripped.startswith("#"):
            if state == "error":
                raise _line_error(number, "code inside a guard's #if branch (only #error)")
            continue
        out[number - 1] = ""
        words = _words(stripped)
        directive = words[0] if words else ""
        rest = stripped[1:].strip()[len(directive) :].strip()
        if directive == "include" and state in ("top", "done"):
            included = re.fullmatch(r"<([a-z0-9_]+\.h)>", rest)
            if included and included.group(1) in _INCLUDES:
                continue
        elif directive == "define" and state in ("top", "done"):
            macro = re.fullmatch(r"([A-Za-z_][A-Za-z0-9_]*)\s+([0-9]+)", rest)
            value = macro.group(2) if macro else ""
            if macro and re.fullmatch(r"0|[1-9][0-9]*", value) and int(value) <= _INT32_MAX:
                macros.append((macro.group(1), int(macro.group(2)), number))
                continue
        elif directive in ("if", "elif") and (
            (directive == "if" and state == "top") or (directive == "elif" and state == "error")
        ):
            condition = " ".join(rest.split())
            if directive == "elif" and errors != 1:
                raise _missing_error(number, guards[-1])
            if condition in _GUARDS and (directive == "if" or guards):
                guards.append(_GUARDS[condition])
                state, errors = "error", 0
                continue
            raise _line_error(
                number, f"#{directive} {rest} is not one of the exporter's guard conditions"
            )
        elif directive == "error" and state == "error" and errors == 0:
            errors = 1
            continue
        elif directive == "else" and state == "error" and not rest:
            if errors != 1:
                raise _missing_error(number, guards[-1])
            state = "code"
            continue
        elif directive == "endif" and state == "code" and not rest:
            state = "done"
            continue
        raise _line_error(
            number,
            f"the directive {stripped!r} is outside the exported grammar (#include <float.h> or "
            "<stdint.h>, the include guard, #define of an integer constant, the format guard)",
        )
    if state in ("error", "code"):
        raise ExportError("c artifact: the format guard's #if is never closed by #endif")
    code_only = [bare_lines[index] if out[index] else "" for index in range(len(out))]
    return _Directives("\n".join(out), "\n".join(code_only), tuple(macros), tuple(guards))


def _missing_error(number: int, condition: str) -> ExportError:
    return _line_error(
        number,
        f"the guard's branch #if {condition} must hold exactly one #error (the exporter's "
        "guard refuses those builds; without it they compile)",
    )


def _reserved(name: str) -> bool:
    """A name the implementation or the included headers own, or that a guard tests.

    Defining one (``#define __FINITE_MATH_ONLY__ 0``, ``#define DBL_MANT_DIG 53``) could
    silence a guard, so no macro, include guard or function may be named so.
    """
    return (
        name.startswith("_")
        or name.startswith(_HEADER_PREFIXES)
        or name in _GUARD_NAMES
        or name == "defined"
    )


def _words(directive: str) -> list[str]:
    return directive[1:].split()


def read_c(text: str) -> CPolicy:
    """Parse a C export into a :class:`CPolicy`.

    Raises
    ------
    ExportError
        On a parse error or anything outside the grammar, naming the line.
    """
    text = text.replace("\r\n", "\n")  # a compiler's line end too
    if "\r" in text:
        raise _line_error(
            _line_of(text, text.index("\r")), "a carriage return not before a line feed"
        )
    directives = _preprocess(text)
    code = _PRELUDE + directives.code  # the prelude shares line 1, so lines keep their numbers
    try:
        unit = c_parser.CParser().parse(code, filename="artifact")
    except c_parser.ParseError as error:
        raise ExportError(f"c artifact: cannot parse: {error}") from error
    except AssertionError as error:  # pycparser's own, on an unmatched brace
        raise ExportError("c artifact: cannot parse: unbalanced braces") from error
    items = unit.ext[_PRELUDE_ITEMS:]
    functions = [item for item in items if isinstance(item, c_ast.FuncDef)]
    if len(functions) != 1:
        raise ExportError(f"c artifact must define exactly one function, got {len(functions)}")
    function = functions[0]
    declaration = function.decl
    if not isinstance(declaration.name, str) or _reserved(declaration.name):
        raise _fail(declaration, f"the function's name {declaration.name} is a reserved name")
    probe = _probe(items, function, declaration.name.upper())
    function_type = declaration.type
    if not isinstance(function_type, c_ast.FuncDecl):
        raise _fail(declaration, "expected a function")
    if declaration.funcspec and declaration.funcspec != ["inline"]:
        raise _fail(declaration, f"unsupported function specifier {declaration.funcspec}")
    if set(declaration.storage) - {"static"}:
        raise _fail(declaration, f"unsupported storage class {declaration.storage}")
    _check_macros(directives, declaration.name)
    output_domain = _scalar(function_type.type, "the return type")
    parameters = function_type.args.params if function_type.args else []
    if len(parameters) != 1 or function.param_decls:
        raise _fail(declaration, f"{declaration.name} must take one parameter, const T obs[N]")
    parameter = parameters[0]
    array = getattr(parameter, "type", None)  # an identifier list (K&R) has none
    if (
        not isinstance(parameter, c_ast.Decl)
        or parameter.name != "obs"
        or not isinstance(array, c_ast.ArrayDecl)
        or not isinstance(array.type, c_ast.TypeDecl)
        or array.type.quals != ["const"]
        or array.dim_quals
        or not isinstance(array.dim, c_ast.Constant)
        or array.dim.type != "int"
    ):
        raise _fail(parameter, "the parameter must be const T obs[N] with a constant N")
    input_domain = _scalar(array.type, "obs")
    n_inputs = _integer_literal(array.dim.value, array.dim)
    if n_inputs < 1:
        raise _fail(array.dim, "obs must have at least one element")
    statements = list(function.body.block_items or [])
    bits = _bits_width(statements, input_domain, output_domain)
    reader = _FunctionReader(input_domain, output_domain, n_inputs, bits)
    if bits:
        statements = reader.prelude(statements, function.body)
    program = reader.block(statements, function.body)
    if reader.unsuffixed is not None and not probe:
        raise _fail(
            reader.unsuffixed,
            f"the double constant {reader.unsuffixed.value} needs the exporter's typedef "
            f"{declaration.name.upper()}_NEEDS_DOUBLE_CONSTANTS: gcc "
            "-fsingle-precision-constant makes it a float, and no macro says so",
        )
    features = [
        value for macro, value, _ in directives.macros if macro == _n_features(declaration.name)
    ]
    return CPolicy(
        declaration.name,
        input_domain,
        n_inputs,
        output_domain,
        program,
        directives.guards,
        bits,
        probe,
        features[0] if features else None,
    )


def _n_features(name: str) -> str:
    return f"{name.upper()}_N_FEATURES"


def _probe(items: list[Any], function: Any, prefix: str) -> bool:
    """Whether ``items`` hold the exporter's probe, and nothing else, before ``function``."""
    others = [item for item in items if item is not function]
    if not others:
        return False
    model = c_parser.CParser().parse(
        _PRELUDE + _scan("\n".join(constant_probe(prefix)))[0], filename="probe"
    )
    expected = model.ext[_PRELUDE_ITEMS]
    stray = [
        item
        for item in others
        if not (_same_tree(item, expected) and items.index(item) < items.index(function))
    ]
    if stray or len(others) > 1:
        wrong = stray[0] if stray else others[1]
        raise _fail(
            wrong,
            f"unsupported top-level {type(wrong).__name__} (the only one is the exporter's "
            f"typedef {prefix}_NEEDS_DOUBLE_CONSTANTS, once, before the function)",
        )
    return True


def _check_macros(directives: _Directives, name: str) -> None:
    """Each macro must be a ``NAME_*`` constant that the code never uses (so it changes nothing)."""
    prefix = name.upper() + "_"
    identifiers = set(re.findall(r"[A-Za-z_][A-Za-z0-9_]*", directives.bare))
    seen: set[str] = set()
    for macro, _, number in directives.macros:
        if not macro.startswith(prefix):
            raise _line_error(number, f"#define {macro}: the only macros are {prefix}* constants")
        if _reserved(macro):
            raise _line_error(number, f"#define {macro}: the name is reserved (C99 7.1.3)")
        if macro in identifiers:
            raise _line_error(number, f"#define {macro}: the code uses the macro")
        if macro in seen:
            raise _line_error(number, f"#define {macro}: defined twice")
        seen.add(macro)


def _bits_width(statements: list[Any], input_domain: Domain, output_domain: Domain) -> int:
    """64 or 32 when the body opens with the bits variant's ``union``, else 0."""
    if not statements:
        return 0
    first = statements[0]
    if not (
        isinstance(first, c_ast.Decl)
        and first.name == "cell"
        and isinstance(first.type, c_ast.TypeDecl)
        and isinstance(first.type.type, c_ast.Union)
    ):
        return 0
    if input_domain != output_domain or input_domain not in ("f64", "f32"):
        raise _fail(first, "the bits variant takes and returns double or float")
    return 64 if input_domain == "f64" else 32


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
    """An integer constant of at most ``INT32_MAX``: signed in every C implementation.

    A larger one may be ``unsigned`` (hex on 32-bit ``int``), or too large
    for any type, and would change how ``obs[i]`` is compared.
    """
    body = _integer_digits(text, node, allow_unsigned=False)
    value = _integer_value(body, text, node)
    if value > _INT32_MAX:
        raise _fail(node, f"integer constant {text} is beyond INT32_MAX")
    return value


def _integer_digits(text: str, node: Any, allow_unsigned: bool) -> str:
    body = re.sub(r"(?:[uU](?:ll|LL|l|L)?|(?:ll|LL|l|L)[uU]?)$", "", text)
    if not allow_unsigned and re.search(r"[uU]", text[len(body) :]):
        raise _fail(node, f"unsigned constant {text} is outside the exported subset")
    return body


def _integer_value(body: str, text: str, node: Any) -> int:
    if re.fullmatch(r"0[xX][0-9a-fA-F]+", body):
        return int(body, 16)
    if re.fullmatch(r"0[0-7]*", body):
        return int(body, 8)
    if re.fullmatch(r"[1-9][0-9]*", body):
        return int(body)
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
    rounded = float_of_fraction(value, "f32" if domain == "f32" else "f64")
    if rounded in (float("inf"), float("-inf")) or (rounded == 0 and value != 0):
        raise _fail(node, f"floating constant {text} is out of the range of its type")
    if Fraction(rounded) != value:
        exact = c_hex(rounded) + suffix
        raise _fail(
            node,
            f"floating constant {text} is not exactly a {'float' if suffix else 'double'}: "
            "where FLT_EVAL_METHOD is not 0 (x87, gcc -m32 -mfpmath=387) C keeps it with more "
            f"precision; write the value it rounds to, {exact}",
        )
    return rounded, domain


def _same_tree(left: Any, right: Any) -> bool:
    """Two pycparser trees equal in every node and attribute, their line numbers aside."""
    if type(left) is not type(right):
        return False
    if any(getattr(left, name) != getattr(right, name) for name in left.attr_names):
        return False
    left_children, right_children = left.children(), right.children()
    return len(left_children) == len(right_children) and all(
        left_name == right_name and _same_tree(left_child, right_child)
        for (left_name, left_child), (right_name, right_child) in zip(
            left_children, right_children, strict=True
        )
    )


def _statements(lines: list[str], input_domain: Domain) -> list[Any]:
    scalar = "double" if input_domain == "f64" else "float"
    source = f"{_PRELUDE}\nvoid f(const {scalar} obs[1])\n{{\n" + "\n".join(lines) + "\n}\n"
    unit = c_parser.CParser().parse(_scan(source)[0], filename="prelude")
    return list(unit.ext[_PRELUDE_ITEMS].body.block_items)


class _FunctionReader:
    def __init__(
        self, input_domain: Domain, output_domain: Domain, n_inputs: int, bits: int = 0
    ) -> None:
        self.input_domain = input_domain
        self.output_domain = output_domain
        self.n_inputs = n_inputs
        self.bits = bits
        self.unsuffixed: Any = None  # the first floating constant without f: a double

    def prelude(self, statements: list[Any], owner: Any) -> list[Any]:
        """Check the bits variant's key prelude against the exporter's; return what follows."""
        full = bits_prelude(self.n_inputs, self.bits)
        short = [*full[:4], "(void)obs;"]
        for expected in (
            _statements(full, self.input_domain),
            _statements(short, self.input_domain),
        ):
            found = statements[: len(expected)]
            if len(found) == len(expected) and all(
                _same_tree(item, model) for item, model in zip(found, expected, strict=True)
            ):
                return statements[len(expected) :]
        model = _statements(full, self.input_domain)
        for item, expected_item in zip(statements, model, strict=False):
            if not _same_tree(item, expected_item):
                raise _fail(item, "the bits variant's key prelude differs from the exporter's")
        raise _fail(owner, "the bits variant's key prelude differs from the exporter's")

    def block(self, items: list[Any], owner: Any) -> Program:
        if not items:
            raise _fail(owner, "a branch ends without returning a value")
        first, rest = items[0], items[1:]
        if isinstance(first, c_ast.Compound):
            return self.block(list(first.block_items or []) + rest, first)
        if self.bits and isinstance(first, c_ast.Assignment):
            if not (first.op == "=" and _member(first.lvalue, "bits")):
                raise _fail(first, "the bits variant assigns only cell.bits = UINTw_C(B)")
            if len(rest) != 1 or not (
                isinstance(rest[0], c_ast.Return) and _member(rest[0].expr, "value")
            ):
                raise _fail(first, "cell.bits = ... must be followed by return cell.value;")
            return self.value(first.rvalue)
        if isinstance(first, c_ast.Return) and self.bits:
            raise _fail(first, "the bits variant returns cell.value after setting cell.bits")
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
            if not self.bits:
                self.value_type(node)
            return Choose(
                self.condition(node.cond), self.value(node.iftrue), self.value(node.iffalse)
            )
        if self.bits:
            return Action(self.word(node))
        constant, domain = self.constant(node)
        return Action(self.convert(constant, domain, node))

    def value_type(self, node: Any) -> Domain:
        """The type of a returned ``c ? a : b``, whose branches must share one type.

        C converts both to their common type before the result is converted
        to the return type (``c ? 16777217 : 0.5f`` is a float, 16777216), so a
        mixed pair is outside the subset rather than modelled twice.
        """
        if not isinstance(node, c_ast.TernaryOp):
            return self.constant(node)[1]
        sides = (self.value_type(node.iftrue), self.value_type(node.iffalse))
        if sides[0] != sides[1]:
            spelled = {"f64": "double", "f32": "float", "i32": "int"}
            raise _fail(
                node,
                f"a ?: mixing {spelled[sides[0]]} and {spelled[sides[1]]}: C converts both to "
                "their common type first; write both branches in one type",
            )
        return sides[0]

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
        """Fold a constant expression: literals, unary +/-, integer + and -."""
        folded = self.fold(node)
        if isinstance(folded, _Integer):
            return folded.value, "i32"
        return folded

    def fold(self, node: Any) -> _Integer | tuple[float, Domain]:
        if isinstance(node, c_ast.Constant):
            if node.type in ("int", "long int", "long long int", "unsigned int", "long", "char"):
                if node.type == "char":
                    raise _fail(node, "character constants are outside the exported subset")
                return _Integer.literal(node.value, node)
            if node.type in ("double", "float", "long double"):
                if node.value[-1] not in "fF" and self.unsuffixed is None:
                    self.unsuffixed = node
                return _float_literal(node.value, node)
            raise _fail(node, f"unsupported constant {node.value}")
        if isinstance(node, c_ast.UnaryOp) and node.op in ("-", "+"):
            inner = self.fold(node.expr)
            if isinstance(inner, _Integer):
                return inner.negated(node) if node.op == "-" else inner
            value, domain = inner
            return (-value if node.op == "-" else value), domain
        if isinstance(node, c_ast.BinaryOp) and node.op in ("+", "-"):
            left, right = self.fold(node.left), self.fold(node.right)
            if not isinstance(left, _Integer) or not isinstance(right, _Integer):
                raise _fail(node, "floating-point arithmetic is outside the exported subset")
            return left.combined(node.op, right, node)
        raise _fail(node, f"unsupported expression {type(node).__name__}")

    def word(self, node: Any) -> int:
        """``UINTw_C(K)`` of the bits variant's width, ``K`` a suffix-free integer constant."""
        if (
            isinstance(node, c_ast.FuncCall)
            and isinstance(node.name, c_ast.ID)
            and node.name.name == f"UINT{self.bits}_C"
            and node.args is not None
            and len(node.args.exprs) == 1
            and isinstance(node.args.exprs[0], c_ast.Constant)
            and node.args.exprs[0].type == "int"
        ):
            constant = node.args.exprs[0]
            value = _integer_value(constant.value, constant.value, constant)
            if value < 2**self.bits:
                return value
            raise _fail(node, f"{constant.value} does not fit in uint{self.bits}_t")
        raise _fail(node, f"the bits variant's constants are UINT{self.bits}_C(K)")

    def feature(self, node: Any) -> int | None:
        if (
            isinstance(node, c_ast.ArrayRef)
            and isinstance(node.name, c_ast.ID)
            and node.name.name == ("key" if self.bits else "obs")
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
                raise _fail(
                    node,
                    f"a comparison must be {'key' if self.bits else 'obs'}[i] against a constant",
                )
            if self.bits:
                return Compare(feature, op, self.word(other), "bits")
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
        if self.input_domain == "i32" and chosen == "f32":
            raise _fail(
                node,
                "int32_t obs[i] against a float constant: C converts obs[i] to float, which "
                "rounds (in the rounding mode of the moment); compare with an integer",
            )
        if constant_domain == "i32":
            # An integer constant converted to floating point must not round.
            target: Literal["f64", "f32"] = "f64" if chosen == "f64" else "f32"
            if float_of_fraction(Fraction(int(constant)), target) != constant:
                raise _fail(node, f"integer {constant} is not exactly representable")
        return chosen


#: Where ``int`` has 16 bits (AVR) and 32; ``long`` has at least 32, ``long long`` 64.
_INT_WIDTHS = (16, 32)
_RANKS = ("int", "long", "long long")


def _bits_of(kind: str, int_width: int) -> int:
    return {"int": int_width, "long": 32, "long long": 64}[kind]


def _fits(value: int, kind: str, int_width: int) -> bool:
    bits = _bits_of(kind, int_width)
    return -(2 ** (bits - 1)) <= value < 2 ** (bits - 1)


@dataclass(frozen=True, slots=True)
class _Integer:
    """An integer constant expression's value and its C type where int has 16 and 32 bits.

    Only signed types are modelled: a constant that would be unsigned for
    some width (``0x8000`` where int has 16 bits) is refused, and so is any
    operation that overflows its type for some width (``-(-2147483647 - 1)``).
    """

    value: int
    kinds: tuple[str, ...]

    @staticmethod
    def literal(text: str, node: Any) -> _Integer:
        value = _integer_literal(text, node)
        body = _integer_digits(text, node, allow_unsigned=False)
        suffix = text[len(body) :].lower()
        first = {"": 0, "l": 1, "ll": 2}[suffix]
        kinds = []
        for width in _INT_WIDTHS:
            kind = next(kind for kind in _RANKS[first:] if _fits(value, kind, width))
            if (
                body[0] == "0"
                and kind != _RANKS[first]
                and value < 2 ** _bits_of(_RANKS[_RANKS.index(kind) - 1], width)
            ):
                raise _fail(
                    node,
                    f"integer constant {text} is an unsigned {_RANKS[_RANKS.index(kind) - 1]} "
                    f"where int has {width} bits (AVR): write it in decimal",
                )
            kinds.append(kind)
        return _Integer(value, tuple(kinds))

    def negated(self, node: Any) -> _Integer:
        return self.checked(-self.value, self.kinds, node)

    def combined(self, op: str, other: _Integer, node: Any) -> _Integer:
        kinds = tuple(
            max(mine, theirs, key=_RANKS.index)
            for mine, theirs in zip(self.kinds, other.kinds, strict=True)
        )
        result = self.value + other.value if op == "+" else self.value - other.value
        return self.checked(result, kinds, node)

    @staticmethod
    def checked(value: int, kinds: tuple[str, ...], node: Any) -> _Integer:
        for width, kind in zip(_INT_WIDTHS, kinds, strict=True):
            if not _fits(value, kind, width):
                raise _fail(
                    node,
                    f"{value} overflows its type ({kind}) where int has {width} bits",
                )
        if not -_INT32_MAX - 1 <= value <= _INT32_MAX:
            raise _fail(node, f"{value} is beyond the int32 range")
        return _Integer(value, kinds)


def _member(node: Any, field: str) -> bool:
    """``node`` is ``cell.FIELD``."""
    return (
        isinstance(node, c_ast.StructRef)
        and node.type == "."
        and isinstance(node.name, c_ast.ID)
        and node.name.name == "cell"
        and isinstance(node.field, c_ast.ID)
        and node.field.name == field
    )


def _type_names(node: Any) -> list[str]:
    inner = getattr(node, "type", None)
    inner = getattr(inner, "type", None)
    return list(getattr(inner, "names", []))
