"""The ``c`` target: a header-only C99 ``static inline`` function, in three variants.

- ``double``: ``double NAME(const double obs[N])``, thresholds and actions as
  hex-float literals, exactly the tree's float64 values. A preprocessor guard
  refuses to compile (``#error``) where ``double`` is not IEEE 754 binary64,
  as on AVR, where it would silently decide differently.
- ``float``: ``float NAME(const float obs[N])``. Each threshold ``t`` becomes
  the largest float ``f <= t``, so every float input goes the way the float64
  tree sends it; each action is the float nearest to it (what ``(float)``
  gives).
- ``fixed:Qm.n``: ``int32_t NAME(const int32_t obs[N])``, where ``q`` stands
  for ``q / 2**n``. Each threshold becomes ``floor(t * 2**n)`` on the exact
  rational ``t``, so every int32 input goes the way the tree sends
  ``q / 2**n``; a threshold beyond the int32 range makes its split constant.
  Each action is the nearest Qm.n value.

No libm, no allocation, no globals; it compiles warning-free with
``-std=c99 -Wall -Wextra -Wpedantic -Werror -Wconversion``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Literal

from romanesco.tree import Leaf, Split, TreeDocument

from ._names import c_quoted
from ._numbers import (
    INT32_MIN,
    c_hex,
    fixed_action,
    fixed_threshold,
    float32_action,
    float32_threshold,
    float_bits,
    float_key,
)
from ._target import ExportOptions, Target
from ._walk import (
    BlockSyntax,
    Comparison,
    Constant,
    Test,
    Value,
    walk_statements,
)

__all__ = [
    "GUARD_CONDITIONS",
    "TARGET",
    "bits_prelude",
    "c_input_count",
    "c_macro_prefix",
    "constant_probe",
    "render_c",
    "variant_label",
]

SYNTAX = BlockSyntax(
    indent="    ",
    if_line=lambda condition: f"if ({condition}) {{",
    else_line="} else {",
    end_line="}",
    return_line=lambda value: f"return {value};",
    comment=lambda note: f" /* {note} */",
)

_C_TYPES = {"double": "double", "float": "float", "fixed": "int32_t"}

# Each guard is an #if/#elif chain whose branches hold only an #error; the function sits
# in its #else branch, so a wrong target or a wrong build sees the #error and nothing else.
#: gcc defines these under -ffast-math, -ffinite-math-only and -fno-signed-zeros (clang the
#: first two): the compiler may then assume no NaN and no -0.0, and decide them differently.
FAST_MATH_CONDITION = (
    "defined(__FAST_MATH__) || defined(__NO_SIGNED_ZEROS__) || "
    "(defined(__FINITE_MATH_ONLY__) && __FINITE_MATH_ONLY__ != 0)"
)
DOUBLE_CONDITION = (
    "FLT_RADIX != 2 || DBL_MANT_DIG != 53 || DBL_MAX_EXP != 1024 || DBL_MIN_EXP != -1021"
)
FLOAT_CONDITION = (
    "FLT_RADIX != 2 || FLT_MANT_DIG != 24 || FLT_MAX_EXP != 128 || FLT_MIN_EXP != -125"
)
#: A union reads a double's bits as a uint64_t only where both share one byte order.
WORD_ORDER_CONDITION = (
    "defined(__FLOAT_WORD_ORDER__) && defined(__BYTE_ORDER__) && "
    "__FLOAT_WORD_ORDER__ != __BYTE_ORDER__"
)
#: Every condition an exported guard tests; the C reader accepts these and no other #if.
GUARD_CONDITIONS = (
    FAST_MATH_CONDITION,
    DOUBLE_CONDITION,
    FLOAT_CONDITION,
    WORD_ORDER_CONDITION,
)
_FAST_MATH_ERROR = (
    '#error "romanesco: built with -ffast-math, -ffinite-math-only or -fno-signed-zeros, '
    "under which the compiler may decide NaN and -0.0 differently from the tree. Build "
    "without them, or export the integer-compare variant, exact under any flags: "
    'romanesco export TREE --to c --c-compare bits"'
)
_DOUBLE_ERROR = (
    '#error "romanesco: double is not IEEE 754 binary64 on this target (DBL_MANT_DIG != 53), '
    "so this policy would decide differently from the tree. Export the float variant instead: "
    'romanesco export TREE --to c --c-type float"'
)
_FLOAT_ERROR = (
    '#error "romanesco: float is not IEEE 754 binary32 on this target (FLT_MANT_DIG != 24), '
    'so this policy would decide differently from the tree"'
)
_WORD_ORDER_ERROR = (
    '#error "romanesco: floating-point words are not stored in the byte order of the integers '
    'on this target, so the bits variant cannot read them. Export --c-compare fp instead"'
)


def constant_probe(prefix: str) -> list[str]:
    """The double variant's check that an unsuffixed floating constant is a double.

    ``gcc -fsingle-precision-constant`` gives such constants the type float
    (``0x1.999999999999ap-4`` becomes ``0x1.99999ap-4``) and defines no macro
    that says so, so no ``#if`` can refuse it: this typedef's array size is
    then -1 and the build stops. The C reader compares an artifact's probe
    with this text.
    """
    return [
        "/* Stops the build where floating constants are not double"
        " (gcc -fsingle-precision-constant). */",
        f"typedef char {prefix}_NEEDS_DOUBLE_CONSTANTS[sizeof(0x1p+0) == sizeof(double) ? 1 : -1];",
    ]


def _guard(*branches: tuple[str, str]) -> list[str]:
    """``#if A`` / ``#error`` / ``#elif B`` / ``#error`` ... ``#else``."""
    lines = []
    for index, (condition, error) in enumerate(branches):
        lines += [f"#{'if' if index == 0 else 'elif'} {condition}", error]
    return [*lines, "#else"]


def c_input_count(document: TreeDocument) -> int:
    """Length of the ``obs`` array: the document's features (at least 1, as C requires)."""
    return max(1, len(document.features))


def c_macro_prefix(options: ExportOptions) -> str:
    """The upper-case prefix of the header's macros: ``POLICY`` for ``policy``."""
    return options.name.upper()


def render_c(document: TreeDocument, options: ExportOptions) -> str:
    """Return the header's text.

    Examples
    --------
    >>> from romanesco.tree import TreeDocument
    >>> text = render_c(TreeDocument(Split(0, 0.1, Leaf(-1.0), Leaf(1.0)), ("x",)),
    ...                 ExportOptions())
    >>> print(text[text.index("static"):text.index("\\n#endif")])
    static inline double policy(const double obs[1])
    {
        if (obs[0] <= 0x1.999999999999ap-4) { /* "x" <= 0.1 */
            return -0x1p+0; /* -1.0 */
        } else {
            return 0x1p+0; /* 1.0 */
        }
    }
    """
    c_type = options.c_type
    names = document.features
    n = c_input_count(document)
    scalar = _C_TYPES[c_type.kind]

    def feature(split: Split) -> str:
        return c_quoted(names[split.feature])

    if c_type.kind == "double":

        def test(split: Split) -> Test:
            return Comparison(
                f"obs[{split.feature}] <= {c_hex(split.threshold)}",
                f"{feature(split)} <= {split.threshold!r}",
            )

        def value(leaf: Leaf) -> Value:
            return Value(c_hex(leaf.action), repr(leaf.action))

        includes = ["#include <float.h>"]
        guard = _guard((FAST_MATH_CONDITION, _FAST_MATH_ERROR), (DOUBLE_CONDITION, _DOUBLE_ERROR))
        about = [
            " * Thresholds and actions are hex-float literals, exactly the tree's",
            " * float64 values; each comment shows the shortest decimal that reads back",
            " * to the same double.",
        ]
    elif c_type.kind == "float":

        def test(split: Split) -> Test:
            rounded = float32_threshold(split.threshold)
            literal = f"{c_hex(rounded.value)}f"
            if rounded.op == "<":
                note = f"{feature(split)} <= {split.threshold!r}: only -inf is, among floats"
            elif rounded.value == split.threshold:
                note = f"{feature(split)} <= {split.threshold!r}, a float"
            else:
                note = (
                    f"{feature(split)} <= {split.threshold!r}: the largest float "
                    f"<= it is {rounded.value!r}"
                )
            return Comparison(f"obs[{split.feature}] {rounded.op} {literal}", note)

        def value(leaf: Leaf) -> Value:
            action = float32_action(leaf.action)
            if action == leaf.action:
                note = repr(leaf.action)
            else:
                note = f"{leaf.action!r} rounded to the nearest float, {action!r}"
            return Value(f"{c_hex(action)}f", note)

        includes = ["#include <float.h>"]
        guard = _guard((FAST_MATH_CONDITION, _FAST_MATH_ERROR), (FLOAT_CONDITION, _FLOAT_ERROR))
        about = [
            " * Each threshold t is the largest float f <= t, so for every float x,",
            " * x <= f exactly when x <= t: the float tree decides as the float64 tree",
            " * does on every float input. Each action is the float nearest to the",
            " * tree's (what (float) gives).",
        ]
    else:
        q = f"Q{c_type.integer_bits}.{c_type.fraction_bits}"

        def test(split: Split) -> Test:
            fixed = fixed_threshold(split.threshold, c_type)
            where = f"{feature(split)} <= {split.threshold!r}"
            if fixed.always is True:
                return Constant(True, f"{where} holds for every {q} input")
            if fixed.always is False:
                return Constant(False, f"{where} fails for every {q} input")
            scaled = f"floor({split.threshold!r} * 2^{c_type.fraction_bits})"
            if fixed.value == INT32_MIN:
                # INT32_MIN has no literal of type int32_t; q <= INT32_MIN is q < INT32_MIN + 1.
                return Comparison(
                    f"obs[{split.feature}] < {INT32_MIN + 1}", f"{where}: q <= {scaled} = INT32_MIN"
                )
            return Comparison(f"obs[{split.feature}] <= {fixed.value}", f"{where}: q <= {scaled}")

        def value(leaf: Leaf) -> Value:
            action = fixed_action(leaf.action, c_type)
            text = f"{action.value}" if action.value != INT32_MIN else f"{INT32_MIN + 1} - 1"
            exactness = "" if action.exact else f", the nearest {q} value"
            return Value(text, f"{leaf.action!r}{exactness}")

        includes = ["#include <stdint.h>"]
        guard = []
        about = [
            f" * Fixed point {q}: the int32 q stands for q / 2^{c_type.fraction_bits}.",
            " * Each threshold is floor(t * 2^n) of the exact t, so for every int32 q,",
            " * q <= floor(t * 2^n) exactly when q / 2^n <= t. A threshold beyond the",
            " * int32 range leaves its split constant. Each action is the nearest",
            f" * {q} value.",
        ]

    probe = constant_probe(c_macro_prefix(options)) if c_type.kind == "double" else []
    if options.c_compare == "bits":
        probe = []
        width = 64 if c_type.kind == "double" else 32
        includes = ["#include <float.h>", "#include <stdint.h>"]
        guard = _guard(
            (DOUBLE_CONDITION if width == 64 else FLOAT_CONDITION,
             _DOUBLE_ERROR if width == 64 else _FLOAT_ERROR),
            (WORD_ORDER_CONDITION, _WORD_ORDER_ERROR),
        )  # fmt: skip
        about = [
            " * Integer compare: each input's IEEE 754 bit pattern becomes a key whose",
            " * unsigned order is the floating-point order (-0.0 and 0.0 share one key,",
            " * NaN gets the largest, above every threshold), and the tree compares keys",
            " * with the keys of its thresholds; actions are returned by bit pattern. No",
            " * floating-point operation is done, so the decision is the same under",
            " * -ffast-math, flush-to-zero and denormals-are-zero, and a core without an",
            " * FPU needs no soft-float comparison.",
            " * Each threshold's key is that of the tree's float64 value"
            + (
                "."
                if width == 64
                else ", rounded as in\n * the float variant (the largest float <= t); each action"
                " is"
                " the float\n"
                " * nearest to the tree's."
            ),
        ]
        body = _bits_body(document, n, width, test, value)
    else:
        body = walk_statements(document.root, SYNTAX, test, value)
        if not any("obs[" in line.split("/*")[0] for line in body):
            body.insert(0, "    (void)obs;")
    prefix = c_macro_prefix(options)
    include_guard = f"ROMANESCO_{prefix}_H"
    feature_lines = [f" *   obs[{index}]  {c_quoted(name)}" for index, name in enumerate(names)]
    if not names:
        feature_lines = [" *   (none: obs[0] is not read)"]
    lines = [
        f"/* {options.name}: a decision-tree policy generated by romanesco "
        f"({variant_label(options)}).",
        " *",
        f" * {options.name}(obs) returns the action for one observation of {n} "
        f"{scalar} value{'s' if n != 1 else ''}:",
        *feature_lines,
        " * obs[i] <= t takes the first branch; anything else"
        + (" the second." if c_type.kind == "fixed" else ", NaN included, the second."),
        *about,
        " * Header-only C99: no libm, no allocation, no globals.",
        " */",
        f"#ifndef {include_guard}",
        f"#define {include_guard}",
        "",
        *includes,
        "",
        f"#define {prefix}_N_FEATURES {n}",
        "",
        *guard,
        *probe,
        f"static inline {scalar} {options.name}(const {scalar} obs[{n}])",
        "{",
        *body,
        "}",
        *(["#endif"] if guard else []),
        "",
        f"#endif /* {include_guard} */",
        "",
    ]
    return "\n".join(lines)


def variant_label(options: ExportOptions) -> str:
    """``double``, ``float, bits`` or ``fixed:Q16.16``: the C variant as the header names it."""
    return f"{options.c_type}, bits" if options.c_compare == "bits" else str(options.c_type)


_BITS_SYNTAX = BlockSyntax(
    indent="    ",
    if_line=lambda condition: f"if ({condition}) {{",
    else_line="} else {",
    end_line="}",
    return_line=lambda value: f"cell.bits = {value};",
    comment=lambda note: f" /* {note} */",
)


def bits_prelude(n: int, width: int) -> list[str]:
    """The declarations and the loop that turn ``obs`` into ``key`` (the bits variant).

    The C reader compares an artifact's prelude with this text's syntax tree,
    so the key the proof models is the key the compiler computes.
    """
    scalar = "double" if width == 64 else "float"
    word = f"uint{width}_t"

    def constant(value: int) -> str:
        return f"UINT{width}_C({value:#x})"

    sign = 1 << (width - 1)
    infinity = 0x7FF0000000000000 if width == 64 else 0x7F800000
    # volatile: the double read back from the bits is opaque to the optimiser, which under
    # -fno-signed-zeros would otherwise merge a 0.0 leaf with a -0.0 leaf.
    return [
        "    volatile union {",
        f"        {scalar} value;",
        f"        {word} bits;",
        "    } cell;",
        f"    {word} key[{n}];",
        "    uint32_t i;",
        "",
        f"    for (i = 0U; i < {n}U; i++) {{",
        "        cell.value = obs[i];",
        f"        if ((cell.bits & {constant(sign - 1)}) > {constant(infinity)}) {{",
        f"            key[i] = {constant(2 * sign - 1)}; /* NaN: above every threshold */",
        f"        }} else if (cell.bits == {constant(sign)}) {{",
        f"            key[i] = {constant(sign)}; /* -0.0 has the key of 0.0 */",
        f"        }} else if ((cell.bits >> {width - 1}) != 0U) {{",
        "            key[i] = ~cell.bits; /* negative: a larger magnitude, a smaller key */",
        "        } else {",
        f"            key[i] = cell.bits | {constant(sign)}; /* positive: above the negatives */",
        "        }",
        "    }",
    ]


def _bits_body(
    document: TreeDocument,
    n: int,
    width: int,
    test: Callable[[Split], Test],
    value: Callable[[Leaf], Value],
) -> list[str]:
    """The bits variant's body: the float variants' decisions, spelled on keys and bits."""
    kind: Literal["f64", "f32"] = "f64" if width == 64 else "f32"

    def key_test(split: Split) -> Test:
        if width == 64:
            op, threshold = "<=", split.threshold
        else:
            rounded = float32_threshold(split.threshold)
            op, threshold = rounded.op, rounded.value
        key = float_key(threshold, kind)
        note = test(split).note
        return Comparison(f"key[{split.feature}] {op} UINT{width}_C({key:#x})", note)

    def bits_value(leaf: Leaf) -> Value:
        action = leaf.action if width == 64 else float32_action(leaf.action)
        return Value(f"UINT{width}_C({float_bits(action, kind):#x})", value(leaf).note)

    decisions = walk_statements(document.root, _BITS_SYNTAX, key_test, bits_value)
    reads = any("key[" in line.split("/*")[0] for line in decisions)
    prelude = bits_prelude(n, width) if reads else [*bits_prelude(n, width)[:4], "    (void)obs;"]
    return [*prelude, *decisions, "    return cell.value;"]


TARGET = Target(
    name="c",
    description="header-only C99 static inline function (double, float or fixed:Qm.n)",
    suffix=".h",
    render=render_c,
    c_types=("double", "float", "fixed"),
    c_compares=("fp", "bits"),
)
