"""The five ways peer tools export trees wrongly: each is refuted here, with an input.

For each, the artifact a peer tool would write is built from ours by the one
change that tool makes, and both checks must refute it, while our own export
of the same tree passes.
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np

from romanesco.exporters import export
from romanesco.exporters._numbers import c_hex, smt_rational
from romanesco.tree import Leaf, Split, TreeDocument
from romanesco.verify import ExportCheck, check_export


def refuted(check: ExportCheck) -> bool:
    return all(
        outcome is not None and not outcome.ok and outcome.counterexample is not None
        for outcome in (check.proof, check.differential)
    )


def test_thresholds_printed_with_six_decimals() -> None:
    threshold = 0.12345678901234566
    document = TreeDocument(Split(0, threshold, Leaf(-1.0), Leaf(1.0)), ("x",))
    for target in ("python", "rules", "dot"):
        ours = str(export(document, target))
        assert check_export(document, target, artifact=ours).ok
        peer = ours.replace(repr(threshold), f"{threshold:.6f}")
        assert peer != ours
        assert refuted(check_export(document, target, artifact=peer)), target
    ours = str(export(document, "c"))
    # In C, 0.123457 is not a double: its value depends on FLT_EVAL_METHOD, so it is refused;
    # its double, written exactly, is refuted.
    peer = ours.replace(c_hex(threshold), f"{threshold:.6f}")
    check = check_export(document, "c", artifact=peer)
    assert check.proof is not None and "0.123457 is not exactly a double" in check.proof.detail
    peer = ours.replace(c_hex(threshold), c_hex(0.123457))
    check = check_export(document, "c", artifact=peer)
    assert refuted(check)
    assert check.proof is not None and check.proof.counterexample is not None
    # 0.123457 > t: the counterexample lies between the two.
    (shown,) = check.proof.counterexample.inputs
    assert threshold < float(shown) <= 0.123457


def test_inputs_cast_to_float32_crossing_a_threshold() -> None:
    # A peer "float" export that rounds each threshold to the nearest float: the float
    # 0.1f lies above the double 0.1, so x = 0.1f goes the wrong way.
    document = TreeDocument(Split(0, 0.1, Leaf(-1.0), Leaf(1.0)), ("x",))
    ours = str(export(document, "c", c_type="float"))
    assert check_export(document, "c", c_type="float", artifact=ours).ok
    nearest = f"{c_hex(float(np.float32(0.1)))}f"
    peer = ours.replace(f"{c_hex(float.fromhex('0x1.999998p-4'))}f", nearest)
    assert peer != ours
    check = check_export(document, "c", c_type="float", artifact=peer)
    assert refuted(check)
    assert check.proof is not None and check.proof.counterexample is not None
    assert check.proof.counterexample.inputs == (repr(float(np.float32(0.1))),)
    # And our double export read with float inputs is refused outright, never compared.
    double = str(export(document, "c"))
    wrong_variant = check_export(document, "c", c_type="float", artifact=double)
    assert wrong_variant.proof is not None and not wrong_variant.proof.ok
    assert "inputs are double, but c_type float needs float" in wrong_variant.proof.detail


def test_strict_less_than_at_exactly_the_threshold() -> None:
    document = TreeDocument(Split(0, -2.5, Leaf(-1.0), Leaf(1.0)), ("x",))
    for target, old, new in (
        ("python", "float(obs[0]) <= ", "float(obs[0]) < "),
        ("c", "obs[0] <= ", "obs[0] < "),
        ("smtlib-fp", "(fp.leq ", "(fp.lt "),
        ("rules", "if x <= ", "if x < "),
    ):
        ours = str(export(document, target))
        assert ours.count(old) == 1, target
        peer = ours.replace(old, new)
        check = check_export(document, target, artifact=peer)
        assert refuted(check), target
        assert check.proof is not None and check.proof.counterexample is not None
        assert check.proof.counterexample.inputs == ("-2.5",), target


def test_fractional_thresholds_truncated_to_integers_in_fixed_point() -> None:
    # A peer tool's int(t * 2**n) truncates toward zero; for a negative fraction that is one
    # step too high: q = -6553 stands for -0.0999..., above -0.1, yet q <= -6553 holds.
    document = TreeDocument(Split(0, -0.1, Leaf(-1.0), Leaf(1.0)), ("x",))
    ours = str(export(document, "c", c_type="fixed:Q16.16"))
    assert "obs[0] <= -6554" in ours
    assert check_export(document, "c", c_type="fixed:Q16.16", artifact=ours).ok
    truncated = int(-0.1 * 2**16)
    assert truncated == -6553
    peer = ours.replace("obs[0] <= -6554", f"obs[0] <= {truncated}")
    check = check_export(document, "c", c_type="fixed:Q16.16", artifact=peer)
    assert refuted(check)
    assert check.proof is not None and check.proof.counterexample is not None
    assert check.proof.counterexample.inputs[0].startswith("-6553 ")
    # Integer inputs (Q32.0) with a fractional threshold: floor, not truncation, again.
    document = TreeDocument(Split(0, -0.5, Leaf(-1.0), Leaf(1.0)), ("x",))
    ours = str(export(document, "c", c_type="fixed:Q32.0"))
    assert "obs[0] <= -1" in ours
    peer = ours.replace("obs[0] <= -1", "obs[0] <= 0")
    assert refuted(check_export(document, "c", c_type="fixed:Q32.0", artifact=peer))


def test_decimal_literals_in_smtlib() -> None:
    # SMT-LIB reads 0.1 as exactly 1/10, below the double 0.1: the reals in between (and
    # no double) differ, so the Real proof refutes it with an exact rational input.
    document = TreeDocument(Split(0, 0.1, Leaf(-1.0), Leaf(1.0)), ("x",))
    ours = str(export(document, "smtlib"))
    assert check_export(document, "smtlib", artifact=ours).ok
    peer = ours.replace(smt_rational(0.1), "0.1")
    assert peer != ours
    check = check_export(document, "smtlib", artifact=peer)
    assert check.proof is not None and not check.proof.ok
    assert check.proof.counterexample is not None
    (shown,) = check.proof.counterexample.inputs
    assert Fraction(1, 10) < Fraction(shown) <= Fraction(0.1)
    # A threshold whose decimal lies on the other side of a double is caught by the run too.
    threshold = 0.30000000000000004
    document = TreeDocument(Split(0, threshold, Leaf(-1.0), Leaf(1.0)), ("x",))
    peer = str(export(document, "smtlib")).replace(smt_rational(threshold), "0.3")
    check = check_export(document, "smtlib", artifact=peer)
    assert refuted(check)
    assert check.differential is not None and check.differential.counterexample is not None
    (shown,) = check.differential.counterexample.inputs
    assert math.nextafter(0.3, 1.0) <= float(Fraction(shown)) <= threshold
