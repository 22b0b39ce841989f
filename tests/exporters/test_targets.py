"""Target-level behaviour: the registry, options, names, the Python module, the texts."""

from __future__ import annotations

import ast
import doctest
import importlib
import math
import re
from types import ModuleType

import numpy as np
import pytest
import z3

from romanesco.errors import ExportError, SpecError
from romanesco.exporters import EXPORTERS, check_name, export
from romanesco.tree import Leaf, Split, TreeDocument

from .strategies import golden_document


def test_the_registry_holds_every_target_with_its_module() -> None:
    assert list(EXPORTERS) == [
        "python",
        "c",
        "c-main",
        "smtlib",
        "smtlib-fp",
        "smtlib-rules",
        "rules",
        "dot",
        "png",
    ]
    for name, target in EXPORTERS.items():
        assert target.name == name and target.description and target.suffix.startswith(".")
    assert [name for name, target in EXPORTERS.items() if target.binary] == ["png"]


def test_unknown_target_and_c_type_on_other_targets_are_refused() -> None:
    with pytest.raises(SpecError, match=r"^to must be one of python, c, .* got 'java'$"):
        export(golden_document(), "java")
    with pytest.raises(SpecError, match=r"^c_type applies only to the C targets .*got 'float'$"):
        export(golden_document(), "smtlib", c_type="float")


@pytest.mark.parametrize(
    ("name", "reason"),
    [
        ("2fast", "identifier"),
        ("pol-icy", "identifier"),
        ("poliçy", "identifier"),
        ("", "identifier"),
        ("while", "keyword"),
        ("lambda", "keyword"),
        ("double", "keyword"),
        ("__policy", "reserved"),
        ("_Policy", "reserved"),
        ("main", "generated C uses"),
        ("obs", "generated C uses"),
        ("FLT_MAX", "generated C uses"),
        ("size_t", "generated C uses"),
        ("ite", "SMT-LIB"),
        ("obs_3", "SMT-LIB"),
    ],
)
def test_bad_function_names_are_refused_with_the_value(name: str, reason: str) -> None:
    with pytest.raises(SpecError, match=r"^name must ") as info:
        check_name(name)
    assert reason in str(info.value) and repr(name) in str(info.value)


def test_a_good_name_is_used_everywhere() -> None:
    document = golden_document()
    assert "def steer(obs):" in str(export(document, "python", name="steer"))
    header = str(export(document, "c", name="steer"))
    assert "static inline double steer(const double obs[3])" in header
    assert "#ifndef ROMANESCO_STEER_H" in header and "#define STEER_N_FEATURES 3" in header
    assert "(define-fun steer " in str(export(document, "smtlib", name="steer"))
    assert '#include "steer.h"' in str(export(document, "c-main", name="steer"))


def load(text: str) -> ModuleType:
    module = ModuleType("exported")
    exec(compile(text, "exported.py", "exec"), module.__dict__)
    return module


def test_python_module_imports_nothing_and_matches_the_tree() -> None:
    document = golden_document()
    text = str(export(document, "python"))
    tree = ast.parse(text)
    assert not [node for node in ast.walk(tree) if isinstance(node, ast.Import | ast.ImportFrom)]
    module = load(text)
    assert document.features == module.FEATURES
    for obs in ([-0.5, 0.1, 0.0], [math.nan, math.nan, math.nan], [0.0, 1e301, 5e-324]):
        got = module.policy(obs)
        assert type(got) is float
        assert got.hex() == document.root.act(obs).hex()


def test_python_module_compares_float32_inputs_in_float64() -> None:
    # Peer failure mode: inputs cast to float32 crossing a threshold. Under NumPy's rules a
    # float32 compared with a Python float compares in float32, and 0.1 rounds up to
    # float32(0.1), so a bare "obs[1] <= 0.1" sends float32(0.1) to the wrong side.
    document = TreeDocument(Split(0, 0.1, Leaf(-1.0), Leaf(1.0)), ("velocity",))
    observation = np.array([0.1], dtype=np.float32)
    assert document.root.act(observation) == 1.0  # float32(0.1) > 0.1 as float64
    naive = load("def policy(obs):\n    return -1.0 if obs[0] <= 0.1 else 1.0\n")
    assert naive.policy(observation) == -1.0  # the failure the export must avoid
    exported = load(str(export(document, "python")))
    assert exported.policy(observation) == 1.0
    assert exported.policy(np.array([np.float32(0.1)]).astype(np.float64)) == 1.0


def test_thresholds_are_never_printed_rounded() -> None:
    # Peer failure mode: thresholds printed with 6 decimals ("%f" or round()).
    threshold = 0.12345678901234566
    document = TreeDocument(Split(0, threshold, Leaf(-1.0), Leaf(1.0)), ("x",))
    for target in ("python", "rules", "dot"):
        assert repr(threshold) in str(export(document, target))
    header = str(export(document, "c"))
    assert threshold.hex().rstrip("0").replace("0000p", "p")[:12] in header
    assert float.fromhex(re.search(r"<= (\S+)\)", header).group(1)) == threshold  # type: ignore[union-attr]
    for target in EXPORTERS:
        if target not in ("png", "c-main"):
            assert f"{threshold:.6f}" not in str(export(document, target))


def test_smtlib_code_has_no_decimal_literal() -> None:
    # Peer failure mode: "0.1" in SMT-LIB is exactly 1/10, not the double 0.1.
    for target in ("smtlib", "smtlib-fp", "smtlib-rules"):
        code = re.sub(r";[^\n]*", "", str(export(golden_document(), target)))
        assert re.search(r"[0-9]\.[0-9]", code) is None, target
    real = str(export(golden_document(), "smtlib"))
    assert "(/ 3602879701896397 36028797018963968)" in real


def test_real_smtlib_evaluates_to_the_exact_rational_of_the_tree() -> None:
    text = str(export(golden_document(), "smtlib"))
    (equation,) = z3.parse_smt2_string(
        text + "(declare-const out Real)(assert (= out (policy (- 1) (/ 1 10) 0)))"
    )
    # velocity = 1/10 exactly is below the double 0.1, so it takes the le branch.
    assert z3.simplify(equation.arg(1)) == z3.RealVal(-1)


def test_feature_names_that_would_break_comments_are_escaped() -> None:
    names = ("a */ b", "c\nd", "e??/")
    document = TreeDocument(
        Split(0, 1.0, Split(1, 2.0, Leaf(1.0), Leaf(2.0)), Split(2, 3.0, Leaf(3.0), Leaf(4.0))),
        names,
    )
    header = str(export(document, "c"))
    code = re.sub(r"/\*.*?\*/", "", header, flags=re.S)
    assert "*/" not in code and "??" not in header
    python = str(export(document, "python"))
    assert names == load(python).FEATURES
    for target in ("rules", "dot"):
        text = str(export(document, target))
        assert "obs[0] <= 1.0" in text and "a */ b <=" not in text
    for target in ("smtlib", "smtlib-fp", "smtlib-rules"):
        z3.parse_smt2_string(str(export(document, target)))  # comments stay comments


@pytest.mark.parametrize(
    "module",
    [
        "romanesco.exporters",
        "romanesco.exporters._numbers",
        "romanesco.exporters._names",
        "romanesco.exporters.c",
        "romanesco.exporters.python",
        "romanesco.exporters.rules",
        "romanesco.verify.exports",
    ],
)
def test_docstring_examples_run(module: str) -> None:
    failed, attempted = doctest.testmod(
        importlib.import_module(module), optionflags=doctest.ELLIPSIS
    )
    assert attempted > 0 and failed == 0


def test_fixed_point_export_refuses_an_action_out_of_range() -> None:
    document = TreeDocument(Leaf(40000.0), ("x",))
    with pytest.raises(ExportError, match=r"range \[-32768.0, 32767.99998474121\], got 40000.0$"):
        export(document, "c", c_type="fixed:Q16.16")
