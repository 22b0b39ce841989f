"""Wrong artifacts that an earlier reader proved: each is now refused with its line named.

Every artifact here decides differently from the tree for some compiler,
interpreter, solver or drawing tool, or lies outside the documented grammar
in a way that could; the proof must say "cannot check" (the CLI's exit 1),
never "proved".
"""

from __future__ import annotations

import pytest

from romanesco.exporters import GUARD_CONDITIONS, export
from romanesco.tree import Leaf, Split, TreeDocument
from romanesco.verify import check_export

DOCUMENT = TreeDocument(Split(0, 0.1, Leaf(-1.0), Leaf(1.0)), ("x",))
BODY = (
    "static inline double policy(const double obs[1])\n"
    "{\n"
    "    if (obs[0] <= 0x1.999999999999ap-4) {\n"
    "        return -0x1p+0;\n"
    "    } else {\n"
    "        return 0x1p+0;\n"
    "    }\n"
    "}\n"
)


def refused(to: str, artifact: str, c_type: str = "double") -> str:
    """The proof's refusal of ``artifact``; fails the test when it proves anything."""
    check = check_export(DOCUMENT, to, c_type=c_type, artifact=artifact, differential=False)
    assert check.proof is not None
    assert not check.proof.ok, f"proved a wrong artifact:\n{artifact}"
    assert check.proof.detail.startswith("cannot check: "), check.proof.detail
    assert check.proof.counterexample is None
    return check.proof.detail


C_WRONG = {
    # The reader took any #ifndef for an include guard: gcc and clang skip this body.
    "ifndef __GNUC__": (
        "#ifndef __GNUC__\n#define __GNUC__\n" + BODY + "#endif\n",
        "line 1",
    ),
    # Only ARM builds see the #define that negates every return.
    "if defined(__arm__)": (
        "#if defined(__arm__)\n#define return return -\n#endif\n" + BODY,
        "line 1",
    ),
    "ifndef __arm__": (
        "#ifndef __arm__\n#define __arm__ 1\n#define return return -\n#endif\n" + BODY,
        "line 1",
    ),
    # An integer constant beyond long long: the reader wrapped it to 6553.
    "literal beyond its type": (
        BODY.replace("double", "int32_t")
        .replace("0x1.999999999999ap-4", "18446744073709558169")
        .replace("-0x1p+0", "-65536")
        .replace("0x1p+0", "65536"),
        "line 3: integer constant 18446744073709558169 is beyond INT32_MAX",
    ),
    "hex constant that is unsigned in C": (
        BODY.replace("double", "int32_t")
        .replace("0x1.999999999999ap-4", "0x80000000")
        .replace("-0x1p+0", "-65536")
        .replace("0x1p+0", "65536"),
        "line 3: integer constant 0x80000000 is beyond INT32_MAX",
    ),
    "double literal beyond the range": (
        BODY.replace("0x1p+0;", "1e400;"),
        "line 4: floating constant 1e400 is out of the range",
    ),
    # A string holding /* hid the #define from the comment stripper.
    "comment opener inside a string": (
        f"#if {GUARD_CONDITIONS[0]}\n"
        '#error "/*"\n#define return return -\n#error "*/"\n#else\n' + BODY + "#endif\n",
        "line 3",
    ),
    "trigraph continuing a comment": ("// ??/\n#define return return -\n" + BODY, "line 1"),
    "backslash-space-newline": ("// \\ \n#define return return -\n" + BODY, "line 1"),
    "pragma": ('#pragma GCC optimize ("fast-math")\n' + BODY, "line 1"),
    "undef": ("#undef FLT_RADIX\n" + BODY, "line 1"),
    "a typedef of int32_t": (
        "typedef short int32_t;\n"
        + BODY.replace("double", "int32_t")
        .replace("0x1.999999999999ap-4", "6553")
        .replace("-0x1p+0", "-65536")
        .replace("0x1p+0", "65536"),
        "line 1",
    ),
    "function-like macro": ("#define POLICY_F(x) x\n" + BODY, "line 1"),
    "macro that is not a POLICY_ constant": ("#define obs obs\n" + BODY, "line 1"),
}


@pytest.mark.parametrize("case", list(C_WRONG))
def test_wrong_c_is_refused(case: str) -> None:
    artifact, where = C_WRONG[case]
    c_type = "fixed:Q16.16" if "int32_t" in artifact else "double"
    detail = refused("c", artifact, c_type)
    assert where in detail, detail


PY_OK = str(export(DOCUMENT, "python"))
PY_WRONG = {
    "return annotation": (
        PY_OK.replace("def policy(obs):", 'def policy(obs) -> exec("float = int"):'),
        "annotation",
    ),
    "argument annotation": (PY_OK.replace("def policy(obs):", "def policy(obs: int):"), "annot"),
    "decorator": (PY_OK.replace("def policy(obs):", "@staticmethod\ndef policy(obs):"), "decor"),
    "default argument": (PY_OK.replace("def policy(obs):", "def policy(obs=()):"), "default"),
    "subscript target at module level": (
        PY_OK.replace("FEATURES = ('x',)", "FEATURES = {}\nFEATURES[exec('float = int')] = ()"),
        "target",
    ),
    "float rebound by a literal": (PY_OK.replace("FEATURES = ('x',)", "float = 1.0"), "float"),
    "builtins replaced": (PY_OK.replace("FEATURES = ('x',)", "__builtins__ = {}"), "target"),
    "function name rebound": (PY_OK + "policy = 1.0\n", "policy"),
    # np.float32(0.1) <= 0.1 holds (NumPy compares in float32); the tree says 0.1f > 0.1.
    "comparison without float()": (PY_OK.replace("float(obs[0])", "obs[0]"), "float()"),
    "global statement": (
        PY_OK.replace('    """Return', '    global FEATURES\n    """Return'),
        "Global",
    ),
}


@pytest.mark.parametrize("case", list(PY_WRONG))
def test_wrong_python_is_refused(case: str) -> None:
    artifact, what = PY_WRONG[case]
    detail = refused("python", artifact)
    assert "line " in detail and what in detail, detail


SMT_OK = str(export(DOCUMENT, "smtlib"))
SMT_WRONG = {
    # The reader stripped from the ';' in the string to the line's end, hiding a definition.
    "define-fun hidden behind a string": (
        '(set-info :source "a;") (define-fun policy ((obs_0 Real) (obs_1 Real)) Real 5.0) ; "\n'
        + SMT_OK,
        "line 1",
    ),
    "define-fun-rec": (SMT_OK.replace("(define-fun ", "(define-fun-rec "), "define-fun-rec"),
    "a second command": (SMT_OK + "(assert true)\n", "assert"),
    "a quoted symbol hiding a comment": ("(set-info :x |;|)\n" + SMT_OK, "set-info"),
}


@pytest.mark.parametrize("case", list(SMT_WRONG))
def test_wrong_smtlib_is_refused(case: str) -> None:
    artifact, what = SMT_WRONG[case]
    assert what in refused("smtlib", artifact)


DOT_OK = str(export(DOCUMENT, "dot"))
DOT_WRONG = {
    # Graphviz reads n01 as a node of its own (drawn as the leaf "n01"), not as n1.
    "n01 is not n1": (DOT_OK.replace("n0 -> n1 ", "n0 -> n01 "), "n01"),
    "a node declared twice": (DOT_OK.replace("}", '  n1 [label="5.0"];\n}'), "twice"),
    "edge chain": (DOT_OK.replace("}", "  n1 -> n2 -> n1;\n}"), "line"),
    "subgraph": (DOT_OK.replace("}", "  subgraph s { n1; }\n}"), "subgraph"),
    "strict graph": ("strict " + DOT_OK, "strict"),
}


@pytest.mark.parametrize("case", list(DOT_WRONG))
def test_wrong_dot_is_refused(case: str) -> None:
    artifact, what = DOT_WRONG[case]
    assert what in refused("dot", artifact)


def _mutation_benchmark():  # type: ignore[no-untyped-def]
    import importlib.util
    from pathlib import Path

    path = Path(__file__).parents[2] / "bench" / "mutations.py"
    spec = importlib.util.spec_from_file_location("bench_mutations", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("family", ["c", "python", "smt", "dot"])
def test_mutation_benchmark_kills_every_wrong_artifact_and_proves_every_equivalent(
    family: str,
) -> None:
    bench = _mutation_benchmark()
    wrong, equivalent = getattr(bench, f"{family}_cases")()
    assert len(wrong) >= 9 and len(equivalent) >= 2
    document = bench.DOCUMENT
    for cases, must_prove in ((wrong, False), (equivalent, True)):
        for name, case in cases.items():
            if family == "c":
                target, c_type, text = "c", *case
            elif family == "smt":
                target, c_type, text = case[0], "double", case[1]
            else:
                target, c_type, text = family, "double", case
            compare = "bits" if name.startswith("bits:") else "fp"
            check = check_export(
                document, target, c_type=c_type, c_compare=compare, artifact=text,
                differential=False,
            )  # fmt: skip
            assert check.proof is not None
            assert check.proof.ok is must_prove, (name, check.proof.detail)


@pytest.mark.parametrize(
    ("to", "artifact"),
    [
        ("c", BODY.replace("return -0x1p+0;", "return " + "(" * 3000 + "1.0" + ")" * 3000 + ";")),
        ("python", "def policy(obs):\n    return " + "(" * 3000 + "1.0" + ")" * 3000 + "\n"),
    ],
)
def test_an_absurdly_nested_artifact_is_a_failed_check_not_a_crash(to: str, artifact: str) -> None:
    detail = refused(to, artifact)
    assert "nest" in detail, detail
