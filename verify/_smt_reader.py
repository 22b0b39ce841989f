"""Read the SMT-LIB exports back with z3's own parser (:func:`z3.parse_smt2_string`).

``smtlib`` and ``smtlib-fp`` must hold one ``define-fun`` and no assertion;
the reader applies it to fresh inputs and lets z3 expand it. ``smtlib-rules``
must declare ``obs_i`` inputs and one output constant; its assertions are
the rules.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any

import z3

from romanesco.errors import ExportError

__all__ = ["SmtFunction", "SmtRules", "read_smt_function", "read_smt_rules"]

_FP64 = "(_ FloatingPoint 11 53)"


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


def _code(text: str) -> str:
    """The text without ``;`` comments (the exports write no string literals)."""
    return re.sub(r";[^\n]*", "", text)


def _parse(text: str, what: str) -> list[Any]:
    try:
        return list(z3.parse_smt2_string(text))
    except z3.Z3Exception as error:
        message = error.value.decode() if isinstance(error.value, bytes) else str(error.value)
        raise ExportError(f"{what} artifact: z3 cannot parse it: {message.strip()}") from error


def read_smt_function(text: str, n_inputs: int, real: bool) -> SmtFunction:
    """Read an ``smtlib`` (``real``) or ``smtlib-fp`` export for ``n_inputs`` features."""
    what = "smtlib" if real else "smtlib-fp"
    code = _code(text)
    names = re.findall(r"\(\s*define-fun\s+([^\s()]+)", code)
    if len(names) != 1:
        raise ExportError(f"{what} artifact must hold exactly one define-fun, got {len(names)}")
    if re.search(r"\(\s*(assert|declare-fun|declare-const|push|pop|check-sat)\b", code):
        raise ExportError(f"{what} artifact must hold only the define-fun, got other commands")
    (name,) = names
    sort_text = "Real" if real else _FP64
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
    return SmtFunction(name, inputs, equation.arg(1))


def read_smt_rules(text: str, n_inputs: int) -> SmtRules:
    """Read an ``smtlib-rules`` export: inputs ``obs_0 .. obs_{n-1}`` and one output constant."""
    code = _code(text)
    declared = re.findall(r"\(\s*declare-const\s+([^\s()]+)\s+(\([^()]*\)|[^\s()]+)\s*\)", code)
    outputs = [name for name, _ in declared if not re.fullmatch(r"obs_[0-9]+", name)]
    if len(outputs) != 1:
        raise ExportError(
            f"smtlib-rules artifact must declare exactly one output besides obs_i, got {outputs}"
        )
    for name, sort in declared:
        if " ".join(sort.split()) != _FP64:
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
    return SmtRules(inputs, z3.FP(outputs[0], z3.Float64()), tuple(assertions))
