"""Issue 26: artifacts a real consumer reads differently from the proof, each refused.

Each test first shows, with the real consumer (gcc, clang, avr-gcc, z3
reading the file's bytes, Graphviz, Python's import), that the hostile
artifact does decide or read differently, then that ``verify exports``
refuses it: "cannot check", one line naming the construct, never "proved"
and never a traceback, with the differential run off so the proof alone
must see it.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import z3

from romanesco.exporters import export
from romanesco.tree import Leaf, Split, TreeDocument
from romanesco.tree._json import write_tree
from romanesco.verify import check_export
from romanesco.verify._run import STRICT_FLAGS, run_python

DOCUMENT = TreeDocument(Split(0, 0.1, Leaf(-1.0), Leaf(1.0)), ("x",))
# The double 0.1 lies above 0.1; float(0.1) above both.
ABOVE = 0.1 + 2**-56  # the double after 0.1


def tool(name: str) -> str:
    path = shutil.which(name)
    if path is None:  # .ci/run installs it; a machine without it must not pass silently
        pytest.fail(f"{name} is not installed")
    return path


def refused(to: str, artifact: str | bytes, c_type: str = "double", **options: str) -> str:
    """The proof's refusal of ``artifact``; fails the test when it proves anything."""
    check = check_export(
        DOCUMENT, to, c_type=c_type, artifact=artifact, differential=False, **options
    )
    assert check.proof is not None
    assert not check.proof.ok, f"proved a wrong artifact:\n{artifact!r}"
    assert check.proof.detail.startswith("cannot check: "), check.proof.detail
    assert "\n" not in check.proof.detail
    return check.proof.detail


def run_c(tmp_path: Path, cc: str, header: str, flags: list[str], obs: float) -> str:
    """Build ``header`` with a main printing policy({obs}) in hex; its output, or the error."""
    (tmp_path / "policy.h").write_bytes(header.encode())
    (tmp_path / "main.c").write_bytes(
        b'#include <stdio.h>\n#include "policy.h"\nint main(void)\n{\n'
        + f"    const double obs[1] = {{{obs.hex()}}};\n".encode()
        + b'    printf("%a\\n", policy(obs));\n    return 0;\n}\n'
    )
    built = subprocess.run(
        [tool(cc), *flags, "main.c", "-o", "main"], cwd=tmp_path, capture_output=True, text=True
    )
    if built.returncode != 0:
        return "error: " + built.stderr
    return subprocess.run(
        [str(tmp_path / "main")], capture_output=True, text=True, check=True
    ).stdout.strip()


# -- class 1: constants whose value depends on the build ------------------------------------


def test_single_precision_constants_stop_the_double_header(tmp_path: Path) -> None:
    header = str(export(DOCUMENT, "c"))
    assert run_c(tmp_path, "gcc", header, [*STRICT_FLAGS], ABOVE) == "0x1p+0"
    stopped = run_c(tmp_path, "gcc", header, [*STRICT_FLAGS, "-fsingle-precision-constant"], 0.5)
    assert "POLICY_NEEDS_DOUBLE_CONSTANTS" in stopped and "is negative" in stopped
    # Without the probe the build goes through and 0x1.999999999999ap-4 is read as a float.
    lines = header.split("\n")
    bare = "\n".join(line for line in lines if not line.startswith(("typedef", "/* Stops")))
    wrong = run_c(tmp_path, "gcc", bare, ["-std=c99", "-fsingle-precision-constant"], ABOVE)
    assert wrong == "-0x1p+0"
    assert "NEEDS_DOUBLE_CONSTANTS" in refused("c", bare)
    # clang has no such flag: it refuses it.
    assert "not supported" in run_c(
        tmp_path, "clang", header, [*STRICT_FLAGS, "-fsingle-precision-constant"], 0.5
    )


@pytest.mark.parametrize("cc", ["gcc", "clang"])
def test_decimal_constants_that_are_not_doubles_are_refused(cc: str, tmp_path: Path) -> None:
    header = str(export(DOCUMENT, "c"))
    decimal = header.replace("0x1.999999999999ap-4", "0.1")
    x87 = [*STRICT_FLAGS, "-m32", "-mfpmath=387" if cc == "gcc" else "-mno-sse"]
    # FLT_EVAL_METHOD 2: 0.1 is held in long double, below the double 0.1.
    assert run_c(tmp_path, cc, header, x87, 0.1) == "-0x1p+0"
    if cc == "gcc":
        assert run_c(tmp_path, cc, decimal, x87, 0.1) == "0x1p+0"
    assert "floating constant 0.1 is not exactly a double" in refused("c", decimal)
    # The exact decimal of the double is that double, under every FLT_EVAL_METHOD.
    exact = header.replace(
        "0x1.999999999999ap-4", "0.1000000000000000055511151231257827021181583404541015625"
    )
    assert run_c(tmp_path, cc, exact, x87, 0.1) == "-0x1p+0"
    check = check_export(DOCUMENT, "c", artifact=exact, differential=False)
    assert check.proof is not None and check.proof.ok


def test_fixed_point_with_a_double_constant_needs_the_probe() -> None:
    fixed = str(export(DOCUMENT, "c", c_type="fixed:Q16.16"))
    assert "<= 6553)" in fixed
    assert "NEEDS_DOUBLE_CONSTANTS" in refused(
        "c", fixed.replace("<= 6553)", "<= 6553.0)"), "fixed:Q16.16"
    )


# -- class 2: guards present but toothless --------------------------------------------------


@pytest.mark.parametrize("cc", ["gcc", "clang"])
def test_a_guard_without_its_errors_is_refused(cc: str, tmp_path: Path) -> None:
    header = str(export(DOCUMENT, "c"))
    # The exporter's conditions, no #error, and the function after the #endif.
    kept = [line for line in header.split("\n") if not line.startswith(("#error", "#else"))]
    opening = next(index for index, line in enumerate(kept) if line.startswith("#if "))
    closing = len(kept) - 1 - kept[::-1].index("#endif", 3)
    function = kept[opening + 2 : closing]
    toothless = "\n".join(
        [*kept[:opening], *kept[opening : opening + 2], "#endif", *function, *kept[closing + 1 :]]
    )
    assert "romanesco:" in run_c(tmp_path, cc, header, [*STRICT_FLAGS, "-ffast-math"], 0.5)
    built = run_c(tmp_path, cc, toothless, [*STRICT_FLAGS, "-ffast-math"], 0.5)
    assert not built.startswith("error"), built  # the build the guard was for goes through
    assert "must hold exactly one #error" in refused("c", toothless)


def test_a_compiler_macro_defined_by_the_artifact_is_refused(tmp_path: Path) -> None:
    header = str(export(DOCUMENT, "c"))
    silenced = (
        header.replace("policy(", "__finite_math_only_(")
        .replace("POLICY_NEEDS", "__FINITE_MATH_ONLY__NEEDS")
        .replace("#define POLICY_N_FEATURES 1", "#define __FINITE_MATH_ONLY__ 0")
    )
    flags = ["-std=c99", "-ffinite-math-only", "-c", "-o", "use.o"]
    (tmp_path / "use.c").write_text('#include "policy.h"\n')
    (tmp_path / "policy.h").write_text(silenced)
    built = subprocess.run([tool("gcc"), *flags, "use.c"], cwd=tmp_path, capture_output=True)
    assert built.returncode == 0  # the guard is silenced: gcc only warns of the redefinition
    assert "reserved name" in refused("c", silenced)
    float_h = header.replace("policy(", "dbl(").replace("POLICY_NEEDS", "DBL_NEEDS")
    float_h = float_h.replace("#define POLICY_N_FEATURES 1", "#define DBL_MANT_DIG 53")
    assert "#define DBL_MANT_DIG: the name is reserved" in refused("c", float_h)


# -- class 3: integer constants whose type depends on int's width ---------------------------


def test_hex_constants_unsigned_on_avr_are_refused(tmp_path: Path) -> None:
    # Where int has 16 bits, -0x8000 is the unsigned int 32768.
    (tmp_path / "probe.c").write_text("typedef char positive[(-0x8000 > 0) ? 1 : -1];\n")
    avr = subprocess.run(
        [tool("avr-gcc"), "-mmcu=atmega328p", "-c", "probe.c", "-o", "probe.o"], cwd=tmp_path
    )
    host = subprocess.run(
        [tool("gcc"), "-c", "probe.c", "-o", "probe.o"], cwd=tmp_path, capture_output=True
    )
    assert avr.returncode == 0 and host.returncode != 0
    fixed = str(export(DOCUMENT, "c", c_type="fixed:Q16.16"))
    assert "return -65536;" in fixed
    detail = refused(
        "c", fixed.replace("return -65536;", "return -0x8000 - 0x8000;"), "fixed:Q16.16"
    )
    assert "0x8000 is an unsigned int where int has 16 bits" in detail
    # The same value in decimal is a long there and an int here: the same everywhere.
    same = fixed.replace("return -65536;", "return -32768 - 32768;")
    check = check_export(DOCUMENT, "c", c_type="fixed:Q16.16", artifact=same, differential=False)
    assert check.proof is not None and check.proof.ok


# -- class 4: interfaces --------------------------------------------------------------------


def test_obs_and_n_features_must_be_the_trees() -> None:
    header = str(export(DOCUMENT, "c"))
    assert "obs has 4 elements, but the tree has 1" in refused(
        "c", header.replace("obs[1])", "obs[4])")
    )
    assert "POLICY_N_FEATURES is 4" in refused(
        "c", header.replace("POLICY_N_FEATURES 1", "POLICY_N_FEATURES 4")
    )


# -- class 5: bytes as the consumer reads them ----------------------------------------------


def test_python_coding_cookies_are_refused(tmp_path: Path) -> None:
    text = str(export(DOCUMENT, "python"))
    # UTF-7 hides a line from the reader: "+AAo-" is a line feed once imported.
    hidden = "# -*- coding: utf-7 -*-\n" + text.replace(
        "    if float(obs[0])", "    return 5.0 # +AAo-    if float(obs[0])"
    )
    import numpy as np

    assert run_python(text, "policy", np.array([[0.0]])) == [-1.0]
    path = tmp_path / "hidden.py"
    path.write_bytes(hidden.encode())
    imported = subprocess.run(
        [
            sys.executable,
            "-c",
            f"import runpy; print(runpy.run_path({str(path)!r})['policy']([0.0]))",
        ],
        capture_output=True,
        text=True,
        check=True,
    )
    assert imported.stdout.strip() == "5.0"
    for cookie in ("utf-7", "unicode_escape", "raw_unicode_escape"):
        detail = refused("python", f"# coding: {cookie}\n" + text)
        assert f"coding cookie says {cookie}" in detail


def test_lone_carriage_returns_are_refused(tmp_path: Path) -> None:
    text = str(export(DOCUMENT, "smtlib"))
    # z3 reads the file on past a lone CR: the comment swallows the rest of its line.
    hostile = text.replace("; 'x' <= 0.1\n", "; 'x' <= 0.1\r", 1).encode()
    path = tmp_path / "policy.smt2"
    path.write_bytes(hostile)
    with pytest.raises(z3.Z3Exception):
        z3.parse_smt2_file(str(path))
    z3.parse_smt2_string(hostile.decode().replace("\r", "\n"))  # a universal-newline reader
    assert "the character '\\r'" in refused("smtlib", hostile)
    # DOT: Graphviz reads a // comment on past a lone CR, and draws another graph.
    dot = str(export(DOCUMENT, "dot"))
    graph = dot.replace(
        '  n1 [shape=ellipse, label="-1.0"];\n', '  // \r  n1 [shape=ellipse, label="-1.0"];\n'
    )
    drawn = subprocess.run(
        [tool("dot"), "-Tcanon"], input=graph.encode(), capture_output=True, check=True
    )
    universal = subprocess.run(
        [tool("dot"), "-Tcanon"], input=graph.replace("\r", "\n").encode(), capture_output=True
    )
    assert drawn.stdout != universal.stdout
    assert "the character '\\r'" in refused("dot", graph.encode())
    # CRLF is a line end for every consumer: accepted.
    check = check_export(DOCUMENT, "smtlib", artifact=text.replace("\n", "\r\n").encode())
    assert check.ok


def test_the_cli_reads_the_artifacts_bytes(tmp_path: Path) -> None:
    write_tree(DOCUMENT, tmp_path / "tree.json")
    text = str(export(DOCUMENT, "smtlib"))
    (tmp_path / "policy.smt2").write_bytes(
        text.replace("; 'x' <= 0.1\n", "; 'x' <= 0.1\r", 1).encode()
    )
    result = subprocess.run(
        [sys.executable, "-m", "romanesco", "verify", "exports", "tree.json", "--to", "smtlib",
         "--artifact", "policy.smt2", "--no-differential"],
        cwd=tmp_path, capture_output=True, text=True,
    )  # fmt: skip
    assert result.returncode == 1, result.stderr
    assert "Traceback" not in result.stderr
    assert (
        "cannot check: smtlib artifact, line 6: the character '\\r'"
        in result.stdout + result.stderr
    )


# -- class 6: ill-formed SMT-LIB ------------------------------------------------------------


def test_duplicate_smt_parameters_are_refused() -> None:
    two = TreeDocument(Split(0, 0.1, Leaf(-1.0), Leaf(1.0)), ("x", "y"))
    text = str(export(two, "smtlib")).replace("(obs_1 Real)", "(obs_0 Real)")
    check = check_export(two, "smtlib", artifact=text, differential=False)
    assert check.proof is not None and "the parameter obs_0 is declared twice" in check.proof.detail
    # z3 lets a function be named true (by arity); SMT-LIB and other solvers do not.
    named = str(export(DOCUMENT, "smtlib")).replace("(define-fun policy", "(define-fun true")
    z3.parse_smt2_string(named + "(declare-const y Real)(assert (= y (true 0.0)))")
    assert "the function's name must be a plain symbol, got true" in refused("smtlib", named)


# -- class 7: the proof alone, without the differential build -------------------------------


def test_the_proof_alone_refuses_what_only_the_strict_build_caught() -> None:
    single = str(export(DOCUMENT, "c", c_type="float"))
    fixed = str(export(DOCUMENT, "c", c_type="fixed:Q16.16"))
    assert "return -0x1p+0f;" in single and "return -65536;" in fixed
    mixed = single.replace("return -0x1p+0f;", "return obs[0] <= 0 ? 16777217 : -0x1p+0f;")
    assert "?: mixing int and float" in refused("c", mixed, "float")
    wrapped = fixed.replace("return -65536;", "return -(-2147483647 - 1);")
    assert "2147483648 overflows its type" in refused("c", wrapped, "fixed:Q16.16")
    rounded = fixed.replace("<= 6553)", "<= 6553.0f)")
    assert "converts obs[i] to float, which rounds" in refused("c", rounded, "fixed:Q16.16")


# -- class 8: once tracebacks ---------------------------------------------------------------


def test_what_once_raised_attribute_error_cannot_be_checked() -> None:
    header = str(export(DOCUMENT, "c"))
    knr = header.replace("policy(const double obs[1])", "policy(obs) const double obs[1];")
    assert "must take one parameter" in refused("c", knr)
    head = "(define-fun policy ((obs_0 Real)) Real"
    assert "/ by 0" in refused("smtlib", f"{head} (/ obs_0 0.0))")
    assert "/ by" in refused("smtlib", f"{head} (/ 1.0 obs_0))")
    assert "quantifier" in refused(
        "smtlib", f"{head} (ite (exists ((z Real)) (> z obs_0)) 1.0 0.0))"
    )
