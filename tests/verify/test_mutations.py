"""Every mutation of every text artifact is caught, by the proof and by the differential run.

The mutations are textual, as a slip of an editor or a peer tool's printer
would make them: each threshold literal moved by one unit of the target's
domain (one ulp, one float ulp, one fixed-point step) up and down, each
``<=`` turned into ``<`` one at a time, and each pair of sibling leaves
swapped.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from dataclasses import dataclass
from fractions import Fraction

import numpy as np
import pytest

from romanesco.exporters import export
from romanesco.exporters._numbers import c_hex, float_bits, float_key, smt_fp64, smt_rational
from romanesco.tree import Leaf, Split, TreeDocument
from romanesco.verify import check_export

from ..exporters.strategies import mutation_document


def _float32_below(value: float) -> float:
    """The largest float32 <= value (the float export's threshold)."""
    nearest = np.float32(value)
    if float(nearest) > value:
        nearest = np.nextafter(nearest, np.float32(-np.inf))
    return float(nearest)


def _float32_step(value: float, direction: float) -> float:
    return float(np.nextafter(np.float32(value), np.float32(direction)))


@dataclass(frozen=True)
class Spelling:
    """How one target writes thresholds (with their one-step neighbours), actions and <=."""

    threshold: Callable[[float], tuple[str, str, str]]  # (spelled, one up, one down)
    action: Callable[[float], str]
    le: str
    lt: str
    comment: str  # regex of a comment, where nothing is mutated


def _neighbours(spell: Callable[[float], str]) -> Callable[[float], tuple[str, str, str]]:
    return lambda t: (
        spell(t),
        spell(math.nextafter(t, math.inf)),
        spell(math.nextafter(t, -math.inf)),
    )


def _float_threshold(t: float) -> tuple[str, str, str]:
    f = _float32_below(t)
    return tuple(  # type: ignore[return-value]
        f"{c_hex(value)}f" for value in (f, _float32_step(f, math.inf), _float32_step(f, -math.inf))
    )


def _fixed_threshold(t: float) -> tuple[str, str, str]:
    value = math.floor(Fraction(t) * 2**16)
    return str(value), str(value + 1), str(value - 1)


def _key_threshold(kind: str) -> Callable[[float], tuple[str, str, str]]:
    """The bits variant's threshold: its key, and the keys one float up and one down."""
    width = 64 if kind == "f64" else 32

    def spell(t: float) -> tuple[str, str, str]:
        value = t if kind == "f64" else _float32_below(t)
        key = float_key(value, kind)  # type: ignore[arg-type]
        return tuple(f"UINT{width}_C({k:#x})" for k in (key, key + 1, key - 1))  # type: ignore[return-value]

    return spell


def _bits_action(kind: str) -> Callable[[float], str]:
    width = 64 if kind == "f64" else 32

    def spell(a: float) -> str:
        value = a if kind == "f64" else float(np.float32(a))
        return f"UINT{width}_C({float_bits(value, kind):#x})"  # type: ignore[arg-type]

    return spell


C_COMMENT = r"/\*.*?\*/"
SPELLINGS: dict[str, tuple[str, str, Spelling]] = {
    "python": (
        "python",
        "double",
        Spelling(_neighbours(repr), repr, " <= ", " < ", r"#[^\n]*|\"\"\".*?\"\"\""),
    ),
    "c double": ("c", "double", Spelling(_neighbours(c_hex), c_hex, " <= ", " < ", C_COMMENT)),
    "c float": (
        "c",
        "float",
        Spelling(
            _float_threshold, lambda a: f"{c_hex(float(np.float32(a)))}f", " <= ", " < ", C_COMMENT
        ),
    ),
    "c fixed": (
        "c",
        "fixed:Q16.16",
        Spelling(
            _fixed_threshold, lambda a: str(round(Fraction(a) * 2**16)), " <= ", " < ", C_COMMENT
        ),
    ),
    "c double bits": (
        "c",
        "double,bits",
        Spelling(_key_threshold("f64"), _bits_action("f64"), " <= ", " < ", C_COMMENT),
    ),
    "c float bits": (
        "c",
        "float,bits",
        Spelling(_key_threshold("f32"), _bits_action("f32"), " <= ", " < ", C_COMMENT),
    ),
    "smtlib": (
        "smtlib",
        "double",
        Spelling(_neighbours(smt_rational), smt_rational, "(<= ", "(< ", r";[^\n]*"),
    ),
    "smtlib-fp": (
        "smtlib-fp",
        "double",
        Spelling(_neighbours(smt_fp64), smt_fp64, "(fp.leq ", "(fp.lt ", r";[^\n]*"),
    ),
    "smtlib-rules": (
        "smtlib-rules",
        "double",
        Spelling(_neighbours(smt_fp64), smt_fp64, "(fp.leq ", "(fp.lt ", r";[^\n]*"),
    ),
    "rules": ("rules", "double", Spelling(_neighbours(repr), repr, " <= ", " < ", r"#[^\n]*")),
    "dot": ("dot", "double", Spelling(_neighbours(repr), repr, " <= ", " < ", r"//[^\n]*")),
}


def _code_spans(text: str, comment: str) -> list[tuple[int, int]]:
    """Where ``text`` is code: the gaps between comments."""
    spans, start = [], 0
    for match in re.finditer(comment, text, flags=re.S):
        spans.append((start, match.start()))
        start = match.end()
    spans.append((start, len(text)))
    return spans


def _occurrences(text: str, literal: str, comment: str) -> list[int]:
    """Start offsets of ``literal`` in code, as a whole token."""
    found = []
    pattern = re.compile(r"(?<![\w.+-])" + re.escape(literal) + r"(?![\w.])")
    for start, end in _code_spans(text, comment):
        found += [match.start() for match in pattern.finditer(text, start, end)]
    return found


def _replace(text: str, at: int, old: str, new: str) -> str:
    assert text[at : at + len(old)] == old
    return text[:at] + new + text[at + len(old) :]


def mutants(text: str, document: TreeDocument, spelling: Spelling) -> list[tuple[str, str]]:
    """Every (description, mutated text) of ``text``."""
    found: list[tuple[str, str]] = []
    for node in document.root.nodes():
        if isinstance(node, Split):
            spelled, up, down = spelling.threshold(node.threshold)
            places = _occurrences(text, spelled, spelling.comment)
            assert places, f"threshold {node.threshold!r} spelled {spelled} not found"
            for at in places:
                found.append((f"{spelled} -> {up}", _replace(text, at, spelled, up)))
                found.append((f"{spelled} -> {down}", _replace(text, at, spelled, down)))
    for start, end in _code_spans(text, spelling.comment):
        at = text.find(spelling.le, start, end)
        while at != -1:
            found.append((f"<= at offset {at} -> <", _replace(text, at, spelling.le, spelling.lt)))
            at = text.find(spelling.le, at + 1, end)
    for node in document.root.nodes():
        if isinstance(node, Split) and isinstance(node.le, Leaf) and isinstance(node.gt, Leaf):
            first, second = spelling.action(node.le.action), spelling.action(node.gt.action)
            (at_first,) = _occurrences(text, first, spelling.comment)
            (at_second,) = _occurrences(text, second, spelling.comment)
            low, high = sorted([(at_first, first, second), (at_second, second, first)])
            swapped = _replace(text, high[0], high[1], high[2])
            swapped = _replace(swapped, low[0], low[1], low[2])
            found.append((f"swap {first} and {second}", swapped))
    return found


@pytest.mark.parametrize("case", list(SPELLINGS))
def test_every_mutation_is_caught_by_the_proof_and_the_differential_run(case: str) -> None:
    target, variant, spelling = SPELLINGS[case]
    c_type, _, compare = variant.partition(",")
    options = {"c_type": c_type, "c_compare": compare or "fp"}
    document = mutation_document()
    text = export(document, target, **options)
    assert isinstance(text, str)
    assert check_export(document, target, artifact=text, **options).ok  # the original passes
    escaped = []
    found = mutants(text, document, spelling)
    assert len(found) >= 3 * 2 + 3 + 2  # three thresholds up and down, three <=, two swaps
    for description, mutant in found:
        assert mutant != text
        check = check_export(document, target, artifact=mutant, **options)
        assert check.proof is not None and check.differential is not None
        if check.proof.ok or check.differential.ok:
            escaped.append(
                f"{description}: proof {check.proof.detail}, run {check.differential.detail}"
            )
        else:
            # Both checks refute with an input, not with a reader's complaint.
            assert check.proof.counterexample is not None, (description, check.proof.detail)
            assert check.differential.counterexample is not None, description
    assert not escaped, "\n".join(escaped)


def test_a_strict_comparison_is_refuted_exactly_at_the_threshold() -> None:
    # Peer failure mode: < versus <= at exactly the threshold.
    document = TreeDocument(Split(0, 0.1, Leaf(-1.0), Leaf(1.0)), ("x",))
    text = str(export(document, "c")).replace("obs[0] <= ", "obs[0] < ")
    check = check_export(document, "c", artifact=text)
    assert check.proof is not None and check.proof.counterexample is not None
    assert check.proof.counterexample.inputs == ("0.1",)
    assert (
        check.proof.counterexample.artifact == "1.0" and check.proof.counterexample.tree == "-1.0"
    )
    assert check.differential is not None and check.differential.counterexample is not None
    assert check.differential.counterexample.inputs == ("0.1",)
