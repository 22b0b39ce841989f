"""Function names and feature names in generated text: validation and escaping."""

from __future__ import annotations

import json
import keyword
import re

from romanesco.errors import SpecError

__all__ = ["c_quoted", "check_name", "display_name", "python_quoted"]

_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")

# C99 keywords, plus those of later standards a C99 header may meet in a C++ or C23 build.
_C_KEYWORDS = frozenset(
    {
        "auto",
        "break",
        "case",
        "char",
        "const",
        "continue",
        "default",
        "do",
        "double",
        "else",
        "enum",
        "extern",
        "float",
        "for",
        "goto",
        "if",
        "inline",
        "int",
        "long",
        "register",
        "restrict",
        "return",
        "short",
        "signed",
        "sizeof",
        "static",
        "struct",
        "switch",
        "typedef",
        "union",
        "unsigned",
        "void",
        "volatile",
        "while",
        "_Bool",
        "_Complex",
        "_Imaginary",
        "_Alignas",
        "_Alignof",
        "_Atomic",
        "_Generic",
        "_Noreturn",
        "_Static_assert",
        "_Thread_local",
        "alignas",
        "alignof",
        "bool",
        "constexpr",
        "false",
        "nullptr",
        "static_assert",
        "thread_local",
        "true",
        "typeof",
        "typeof_unqual",
    }
)
# Names the generated C includes or uses (float.h, stdint.h, the example main's headers).
_C_TAKEN = frozenset(
    {
        "main",
        "obs",
        "argc",
        "argv",
        "printf",
        "fprintf",
        "strtod",
        "strtof",
        "strtol",
        "stderr",
        "stdout",
        "exit",
        "errno",
        "NULL",
        "EOF",
        "size_t",
        "int32_t",
        "DECIMAL_DIG",
        "FLT_RADIX",
        "FLT_EVAL_METHOD",
    }
)
_C_MACRO_PREFIXES = ("FLT_", "DBL_", "LDBL_", "INT", "UINT", "PTRDIFF_", "SIZE_", "WCHAR_", "SIG")
# SMT-LIB reserved words and the core, Real and FloatingPoint names the exports use.
_SMT_TAKEN = frozenset(
    {
        "as",
        "let",
        "forall",
        "exists",
        "match",
        "par",
        "NUMERAL",
        "DECIMAL",
        "STRING",
        "ite",
        "and",
        "or",
        "not",
        "xor",
        "distinct",
        "true",
        "false",
        "fp",
        "roundNearestTiesToEven",
        "RNE",
        "Real",
        "Int",
        "Bool",
        "FloatingPoint",
        "Float64",
        "Float32",
        "to_real",
    }
)


def check_name(name: object) -> str:
    """Return ``name`` if it can name the exported function in every target.

    It must be an ASCII identifier, not a keyword of Python or C, not a name
    reserved by C (``__x``, ``_X``) or used by the generated code (``obs``,
    ``main``, the ``float.h``/``stdint.h`` macros), and not an SMT-LIB word.

    Raises
    ------
    SpecError
        Naming ``name`` and the value.

    Examples
    --------
    >>> check_name("policy")
    'policy'
    >>> check_name("2fast")
    Traceback (most recent call last):
    ...
    romanesco.errors.SpecError: name must be a C and Python identifier ...got '2fast'
    """
    if not isinstance(name, str) or _IDENTIFIER.fullmatch(name) is None:
        raise SpecError(
            f"name must be a C and Python identifier ([A-Za-z_][A-Za-z0-9_]*), got {name!r}"
        )
    if keyword.iskeyword(name) or name in _C_KEYWORDS:
        raise SpecError(f"name must not be a Python or C keyword, got {name!r}")
    if name.startswith("__") or re.match(r"_[A-Z]", name):
        raise SpecError(f"name must not be reserved in C (__x or _X), got {name!r}")
    if name in _C_TAKEN or name.startswith(_C_MACRO_PREFIXES) or name.endswith("_t"):
        raise SpecError(f"name must not be a name the generated C uses, got {name!r}")
    if name in _SMT_TAKEN or re.fullmatch(r"obs_[0-9]+", name) or name.startswith("fp."):
        raise SpecError(f"name must not be an SMT-LIB word or an input name, got {name!r}")
    return name


def c_quoted(text: str) -> str:
    """``text`` as a double-quoted ASCII string safe inside a C ``/* */`` comment.

    Slashes and question marks become ``\\u002f`` and ``\\u003f``, so neither
    ``*/``, ``/*``, ``//`` nor a trigraph can appear; no newline survives.

    >>> c_quoted('a */ b/*c??/')
    '"a *\\\\u002f b\\\\u002f*c\\\\u003f\\\\u003f\\\\u002f"'
    """
    return json.dumps(text, ensure_ascii=True).replace("/", "\\u002f").replace("?", "\\u003f")


def python_quoted(text: str) -> str:
    """``text`` as an ASCII Python string literal, safe in a ``#`` comment."""
    return ascii(text)


_PLAIN = re.compile(r"[A-Za-z_][A-Za-z0-9_.]*")
# Words of the rules text, and the spelling of a feature by index.
_DISPLAY_TAKEN = frozenset({"if", "then", "and", "action", "true", "obs", "yes", "no"})


def display_name(names: tuple[str, ...], feature: int) -> str:
    """How the rules, DOT and PNG targets name ``obs[feature]``.

    A plain name (letters, digits, ``_`` and ``.``, not a word of the rules
    text) is written as it is; any other is written ``obs[i]``, so the text
    stays unambiguous to read back.

    >>> display_name(("velocity", "angle (rad)"), 0), display_name(("velocity", "angle (rad)"), 1)
    ('velocity', 'obs[1]')
    """
    name = names[feature] if feature < len(names) else ""
    if _PLAIN.fullmatch(name) and name not in _DISPLAY_TAKEN:
        return name
    return f"obs[{feature}]"
