"""What the Python, C and DOT readers turn an artifact into, and its meaning in z3.

A :data:`Program` is a nest of :class:`Choose` (if/else) over conditions
built from :class:`Compare` (one feature against one constant), ``not``,
``and``, ``or`` and constants, ending in :class:`Action` values. Each
comparison carries the domain it is evaluated in, after C's usual arithmetic
conversions: a float input compared with a double constant is compared as a
double.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from typing import Any, Literal

import z3

from romanesco.errors import ExportError

from ._domain import Domain, z3_value

__all__ = [
    "Action",
    "All",
    "Any_",
    "Choose",
    "Compare",
    "Condition",
    "Not",
    "Program",
    "Truth",
    "condition_term",
    "evaluate",
    "features_read",
    "holds",
    "program_term",
]

Operator = Literal["<=", "<", ">=", ">", "==", "!="]
Arithmetic = Literal["f64", "f32", "int", "bits"]


@dataclass(frozen=True, slots=True)
class Compare:
    """``obs[feature] op constant``, evaluated in ``arithmetic``.

    ``int``: exact integers; ``bits``: the C bits variant's ``key[feature]``,
    an unsigned integer, against an unsigned constant.
    """

    feature: int
    op: Operator
    constant: float | int
    arithmetic: Arithmetic


@dataclass(frozen=True, slots=True)
class Not:
    """Logical negation."""

    operand: Condition


@dataclass(frozen=True, slots=True)
class All:
    """Logical conjunction (``and``/``&&``)."""

    operands: tuple[Condition, ...]


@dataclass(frozen=True, slots=True)
class Any_:
    """Logical disjunction (``or``/``||``)."""

    operands: tuple[Condition, ...]


@dataclass(frozen=True, slots=True)
class Truth:
    """A constant condition."""

    value: bool


Condition = Compare | Not | All | Any_ | Truth


@dataclass(frozen=True, slots=True)
class Action:
    """A returned value, already in the function's output domain."""

    value: float | int


@dataclass(frozen=True, slots=True)
class Choose:
    """``then`` when ``condition`` holds, else ``otherwise``."""

    condition: Condition
    then: Program
    otherwise: Program


Program = Action | Choose


def _feature_as(value: Any, source: Domain, arithmetic: Arithmetic) -> Any:
    """Convert one input of ``source`` to ``arithmetic`` as C (or Python) would."""
    rne = z3.RNE()
    if arithmetic == "int":
        if source != "i32":
            raise ExportError(f"an integer comparison needs integer inputs, got {source} inputs")
        return z3.SignExt(32, value)  # 64-bit arithmetic holds every int32 and int64 constant
    target = z3.Float64() if arithmetic == "f64" else z3.Float32()
    if source == "i32":
        return z3.fpSignedToFP(rne, value, target)
    if source == "f64" and arithmetic == "f32":
        raise ExportError("a double input cannot be compared in float arithmetic")
    if source == "f32" and arithmetic == "f64":
        return z3.fpFPToFP(rne, value, target)  # exact widening
    if source == "real":
        raise ExportError("a Real input cannot appear in a floating-point program")
    return value


def _constant(constant: float | int, arithmetic: Arithmetic) -> Any:
    if arithmetic == "int":
        return z3.BitVecVal(int(constant), 64)
    return z3_value(float(constant), "f64" if arithmetic == "f64" else "f32")


def condition_term(condition: Condition, inputs: list[Any], source: Domain) -> Any:
    """The z3 Bool of ``condition`` over ``inputs`` (one per feature, of ``source``)."""
    if isinstance(condition, Truth):
        return z3.BoolVal(condition.value)
    if isinstance(condition, Not):
        return z3.Not(condition_term(condition.operand, inputs, source))
    if isinstance(condition, All):
        return z3.And(*[condition_term(item, inputs, source) for item in condition.operands])
    if isinstance(condition, Any_):
        return z3.Or(*[condition_term(item, inputs, source) for item in condition.operands])
    if condition.arithmetic == "bits":
        key = inputs[condition.feature]
        unsigned = {
            "<=": z3.ULE,
            "<": z3.ULT,
            ">=": z3.UGE,
            ">": z3.UGT,
            "==": lambda a, b: a == b,
            "!=": lambda a, b: a != b,
        }
        return unsigned[condition.op](key, z3.BitVecVal(int(condition.constant), key.size()))
    left = _feature_as(inputs[condition.feature], source, condition.arithmetic)
    right = _constant(condition.constant, condition.arithmetic)
    if condition.arithmetic == "int":
        integer = {
            "<=": lambda a, b: a <= b,  # z3's <= on bit-vectors is signed
            "<": lambda a, b: a < b,
            ">=": lambda a, b: a >= b,
            ">": lambda a, b: a > b,
            "==": lambda a, b: a == b,
            "!=": lambda a, b: a != b,
        }
        return integer[condition.op](left, right)
    floating = {
        "<=": z3.fpLEQ,
        "<": z3.fpLT,
        ">=": z3.fpGEQ,
        ">": z3.fpGT,
        "==": z3.fpEQ,
        "!=": lambda a, b: z3.Not(z3.fpEQ(a, b)),
    }
    return floating[condition.op](left, right)


def program_term(program: Program, inputs: list[Any], source: Domain, output: Domain) -> Any:
    """The z3 term of ``program``: its output for ``inputs``."""
    if isinstance(program, Action):
        value: float | int | Fraction = program.value
        return z3_value(value, output)
    return z3.If(
        condition_term(program.condition, inputs, source),
        program_term(program.then, inputs, source, output),
        program_term(program.otherwise, inputs, source, output),
    )


_PYTHON_OPERATORS = {
    "<=": lambda a, b: a <= b,
    "<": lambda a, b: a < b,
    ">=": lambda a, b: a >= b,
    ">": lambda a, b: a > b,
    "==": lambda a, b: a == b,
    "!=": lambda a, b: a != b,
}


def holds(condition: Condition, row: list[float]) -> bool:
    """Evaluate a float64 condition on one observation with Python floats (IEEE semantics)."""
    if isinstance(condition, Truth):
        return condition.value
    if isinstance(condition, Not):
        return not holds(condition.operand, row)
    if isinstance(condition, All):
        return all(holds(item, row) for item in condition.operands)
    if isinstance(condition, Any_):
        return any(holds(item, row) for item in condition.operands)
    if condition.arithmetic != "f64":
        raise ExportError("only float64 conditions evaluate in Python")
    result: bool = _PYTHON_OPERATORS[condition.op](
        row[condition.feature], float(condition.constant)
    )
    return result


def evaluate(program: Program, row: list[float]) -> float | int:
    """The output of a float64 program on one observation."""
    while isinstance(program, Choose):
        program = program.then if holds(program.condition, row) else program.otherwise
    return program.value


def features_read(program: Program | Condition) -> set[int]:
    """Every feature index a program or condition compares."""
    if isinstance(program, Compare):
        return {program.feature}
    if isinstance(program, Not):
        return features_read(program.operand)
    if isinstance(program, All | Any_):
        return set().union(*(features_read(item) for item in program.operands))
    if isinstance(program, Choose):
        return (
            features_read(program.condition)
            | features_read(program.then)
            | features_read(program.otherwise)
        )
    return set()
