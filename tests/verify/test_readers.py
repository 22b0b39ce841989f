"""The readers: exact literals, the exported subset, and a clear error for anything else."""

from __future__ import annotations

import math
import re

import pytest

from romanesco.errors import ExportError
from romanesco.exporters import constant_probe, export
from romanesco.tree import Leaf, Split, TreeDocument
from romanesco.verify import check_export
from romanesco.verify._c_reader import read_c
from romanesco.verify._domain import float_of_fraction
from romanesco.verify._program import Action, Choose, Compare
from romanesco.verify._python_reader import read_python
from romanesco.verify._smt_reader import read_smt_function
from romanesco.verify._text_reader import read_dot, read_rules

from ..exporters.strategies import golden_document

DOCUMENT = TreeDocument(Split(0, 0.1, Leaf(-1.0), Leaf(1.0)), ("x",))


def c_with_body(body: str, head: str = "static inline double policy(const double obs[1])") -> str:
    return f"{head}\n{{\n{body}\n}}\n"


PROBE = "\n".join(constant_probe("POLICY")) + "\n"


def test_c_literals_are_read_exactly_in_their_own_type() -> None:
    policy = read_c(
        PROBE
        + c_with_body(
            "if (obs[0] <= 0x1.999999999999ap-4) return 0x1.99999ap-4f;\n"
            "if (obs[0] <= 0e-400) return -0x0p+0;\n"
            "return 0.3000000000000000444089209850062616169452667236328125;"
        )
    )
    program = policy.program
    assert policy.probe
    assert isinstance(program, Choose) and isinstance(program.condition, Compare)
    assert program.condition.constant == 0.1 and program.condition.arithmetic == "f64"
    assert isinstance(program.then, Action)
    assert program.then.value == float.fromhex("0x1.99999ap-4")  # a float, widened exactly
    inner = program.otherwise
    assert isinstance(inner, Choose) and isinstance(inner.condition, Compare)
    assert inner.condition.constant == 0.0
    assert isinstance(inner.then, Action) and math.copysign(1.0, inner.then.value) == -1.0
    # The exact decimal of the double 0.30000000000000004 is that double.
    assert isinstance(inner.otherwise, Action) and inner.otherwise.value == 0.30000000000000004


@pytest.mark.parametrize(
    ("literal", "exact"),
    [("0.1", "0x1.999999999999ap-4"), ("0.1f", "0x1.99999ap-4f"), ("0x1.0000001p+0f", "0x1p+0f")],
)
def test_c_literals_not_exactly_of_their_type_are_refused(literal: str, exact: str) -> None:
    # Where FLT_EVAL_METHOD is 2 (gcc -m32 -mfpmath=387 -std=c99) C keeps 0.1 in long double.
    with pytest.raises(
        ExportError, match=rf"line 5: floating constant .* FLT_EVAL_METHOD.*{re.escape(exact)}"
    ):
        read_c(PROBE + c_with_body(f"return {literal};"))


def test_c_double_constants_need_the_probe() -> None:
    with pytest.raises(ExportError, match=r"POLICY_NEEDS_DOUBLE_CONSTANTS.*single-precision"):
        read_c(c_with_body("return 0x1p+0;"))
    assert not read_c(c_with_body("return 0x1p+0f;")).probe


def test_rounding_of_long_literals_happens_once() -> None:
    from fractions import Fraction

    # 1 + 2^-24 + 2^-80 is just above the midpoint between two floats: rounding once gives
    # the upper float; rounding to double first lands on the midpoint and ties to even.
    value = 1 + Fraction(1, 2**24) + Fraction(1, 2**80)
    assert float_of_fraction(value, "f32") == 1 + 2.0**-23
    assert float(float_of_fraction(float(value), "f32")) == 1.0


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (c_with_body("while (1) { return 1.0; }"), "line 3: unsupported statement While"),
        (
            c_with_body("if (obs[0] <= obs[0]) return 1.0; return 2.0;"),
            "unsupported expression ArrayRef",
        ),
        (c_with_body("if (obs[3] <= 1.0) return 1.0; return 2.0;"), "obs[3] is out of bounds"),
        (c_with_body("if (obs[0] <= 1u) return 1.0; return 2.0;"), "unsigned constant 1u"),
        (c_with_body("if (obs[0] <= 1.0L) return 1.0; return 2.0;"), "long double constant"),
        (c_with_body("if (obs[0] <= 1.0) return 1.0;"), "ends without returning"),
        (
            "#if 0\nstatic inline double policy(const double obs[1]) { return 1.0; }\n#endif\n",
            "line 1: #if 0 is not one of the exporter's guard conditions",
        ),
        (
            "#ifdef X\n#endif\n" + c_with_body("return 1.0;"),
            "line 1: the directive '#ifdef X' is outside the exported grammar",
        ),
        (c_with_body("return 1e-400;"), "line 3: floating constant 1e-400 is out of the range"),
        (c_with_body("return 0x1p-150f;"), "line 3: floating constant 0x1p-150f is out of the"),
        (c_with_body("return 3.5e38f;"), "floating constant 3.5e38f is out of the range"),
        (c_with_body("return 1.0;", "static inline double policy(double *obs)"), "const T obs[N]"),
        (
            c_with_body("return 1.0;", "static inline long policy(const double obs[1])"),
            "return type",
        ),
        (c_with_body("return 1.0 +;"), "cannot parse"),
    ],
)
def test_c_outside_the_subset_is_a_clear_error(text: str, message: str) -> None:
    with pytest.raises(ExportError, match=r"^c artifact") as info:
        read_c(text)
    assert message in str(info.value)


def test_c_reader_keeps_the_code_of_an_error_guard() -> None:
    header = str(export(golden_document(), "c"))
    assert "#error" in header
    assert read_c(header).n_inputs == 3


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            "import os\ndef policy(obs):\n    return 1.0\n",
            "line 1: unsupported module statement Import",
        ),
        (
            "def policy(obs):\n    while True:\n        return 1.0\n",
            "line 2: unsupported statement While",
        ),
        ("def policy(obs):\n    return 1\n", "must be a float literal, got 1"),
        (
            "def policy(obs):\n    if float(obs[0]) <= len(obs):\n"
            "        return 1.0\n    return 2.0\n",
            "obs[i] against a number",
        ),
        (
            "def policy(obs):\n    if 0.0 < float(obs[0]) < 1.0:\n"
            "        return 1.0\n    return 2.0\n",
            "chained",
        ),
        ("def policy(obs, extra):\n    return 1.0\n", "exactly one argument, obs"),
        (
            "def a(obs):\n    return 1.0\ndef b(obs):\n    return 1.0\n",
            "exactly one function, got 2",
        ),
        (
            "def policy(obs):\n    if float(obs[0]) <= 1.0:\n        return 1.0\n",
            "ends without returning",
        ),
        ("def policy(obs):\n    return 1.0 +\n", "line 2: invalid syntax"),
    ],
)
def test_python_outside_the_subset_is_a_clear_error(text: str, message: str) -> None:
    with pytest.raises(ExportError, match=r"python artifact") as info:
        read_python(text)
    assert message in str(info.value)


def test_python_reader_accepts_natural_edits() -> None:
    edited = (
        "def policy(obs):\n"
        "    if float(obs[0]) <= 0.1 and not float(obs[0]) > 0.1:\n"
        "        return -1.0\n"
        "    elif 0.1 >= float(obs[0]):\n"
        "        return -1.0\n"
        "    return 1.0 if True else 2.0\n"
    )
    assert check_export(DOCUMENT, "python", artifact=edited).ok


def test_smt_reader_refuses_extra_commands_and_bad_sorts() -> None:
    text = str(export(DOCUMENT, "smtlib-fp"))
    with pytest.raises(ExportError, match="line 10: the command assert is outside the grammar"):
        read_smt_function(text + "(assert false)", 1, real=False)
    with pytest.raises(ExportError, match=r"a parameter must be \(NAME Real\)"):
        read_smt_function(text, 1, real=True)
    with pytest.raises(ExportError, match="z3 cannot parse it"):
        read_smt_function(text.replace("fp.leq", "fp.less"), 1, real=False)
    with pytest.raises(ExportError, match="exactly one define-fun, got 0"):
        read_smt_function("; nothing\n", 1, real=False)


def test_rules_and_dot_readers_name_the_line() -> None:
    with pytest.raises(ExportError, match=r"^rules artifact, line 1: unknown feature 'y'$"):
        read_rules("if y <= 1.0 then action = 1.0\n", ("x",))
    with pytest.raises(ExportError, match=r"^rules artifact, line 2: expected 'if"):
        read_rules("# ok\nwhen x <= 1.0 then 1.0\n", ("x",))
    dot = str(export(DOCUMENT, "dot"))
    with pytest.raises(ExportError, match=r"line 11: n0 has two 'yes' edges"):
        read_dot(dot.replace('[label="no"]', '[label="yes"]'), ("x",))
    with pytest.raises(ExportError, match=r"exactly one root node"):
        read_dot(dot.replace("}", '  n9 [shape=ellipse, label="1.0"];\n}'), ("x",))


def test_an_unreadable_artifact_is_a_failed_check_not_a_crash() -> None:
    check = check_export(DOCUMENT, "c", artifact="int x;\n")
    assert not check.ok
    assert check.proof is not None and check.proof.detail.startswith("cannot check: c artifact")
