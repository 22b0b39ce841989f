# ruff: noqa: E501  (the artifacts are data: each edit is easier to read on one line)
"""Mutation benchmark of the export verifier: wrong artifacts refused, equivalent edits proved.

For each target, wrong artifacts of the kinds an audit used against the
readers (a preprocessor block only some compilers see, a macro redefining a
keyword, literals beyond their type, code in a Python annotation or
assignment target, a comparison without ``float()``, a second SMT-LIB
definition behind a string, ``define-fun-rec``, a DOT node ``n01``, ...) and
equivalent hand edits (exact decimal literals, ``!(x <= t)`` with the
branches swapped, ternaries, ``elif``, ``if 0:``, quoted DOT IDs, CRLF line
ends, ``Float64`` for ``(_ FloatingPoint 11 53)``). Issue 26's classes are
among the wrong ones: a guard without its ``#error`` lines, a compiler's or
``<float.h>``'s macro defined, the single-precision-constant probe removed,
a decimal constant that is not a double (x87), ``0x8000`` (unsigned where
``int`` has 16 bits), ``obs[N]`` or ``NAME_N_FEATURES`` beyond the tree's,
coding cookies and lone carriage returns, a doubled SMT-LIB parameter,
``?:`` mixing int and float, ``-(-2147483647 - 1)``, a fixed-point
comparison with a float, a K&R definition, ``/`` by zero and quantifiers. A wrong artifact is killed
when the proof does not say "proved" (refused by the grammar or refuted with
a counterexample); an equivalent one must be proved. Prints the kill rate
per target and writes ``bench/results/mutations.json``.

Run: ``python bench/mutations.py``
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

from romanesco._atomic import write_bytes_atomic
from romanesco.exporters import GUARD_CONDITIONS, export
from romanesco.tree import Leaf, Split, TreeDocument
from romanesco.verify import check_export

RESULTS = Path(__file__).parent / "results" / "mutations.json"
DOCUMENT = TreeDocument(
    Split(0, 0.1, Leaf(-1.0), Split(1, -0.0, Leaf(-0.0), Leaf(0.25))), ("x", "y")
)


def _c(c_type: str = "double", compare: str = "fp") -> str:
    return str(export(DOCUMENT, "c", c_type=c_type, c_compare=compare))


def c_cases() -> tuple[dict[str, tuple[str, str]], dict[str, tuple[str, str]]]:
    """(wrong, equivalent) C artifacts: name -> (c_type, text)."""
    double, fixed, bits, single = _c(), _c("fixed:Q16.16"), _c("double", "bits"), _c("float")
    guard = "#ifndef ROMANESCO_POLICY_H\n#define ROMANESCO_POLICY_H\n"
    body = double[double.index("static inline") : double.index("\n#endif")]
    wrong = {
        "ifndef __GNUC__ around the body": (
            "double",
            double.replace(guard, "#ifndef __GNUC__\n#define __GNUC__\n"),
        ),
        "#if defined(__arm__) redefining return": (
            "double",
            double.replace(
                "#include <float.h>",
                "#include <float.h>\n#if defined(__arm__)\n#define return return -\n#endif",
            ),
        ),
        "#ifdef": ("double", double.replace("#include <float.h>", "#ifdef X\n#endif")),
        "#pragma fast-math": (
            "double",
            double.replace("#include <float.h>", '#pragma GCC optimize ("fast-math")'),
        ),
        "#undef": ("double", double.replace("#include <float.h>", "#undef DBL_MANT_DIG")),
        "#define of a keyword": (
            "double",
            double.replace("#define POLICY_N", "#define else\n#define POLICY_N"),
        ),
        "function-like macro": (
            "double",
            double.replace("#define POLICY_N_FEATURES 2", "#define POLICY_F(x) x"),
        ),
        "macro used by the code": (
            "double",
            double.replace("0x1.999999999999ap-4", "POLICY_N_FEATURES"),
        ),
        "trigraph continuing a comment": ("double", "// ??/\n" + double),
        "backslash continuing a comment": ("double", "// \\\n" + double),
        "digraph directive": ("double", "%:define return return -\n" + double),
        "comment opener in an #error string": (
            "double",
            double.replace(
                '#error "romanesco: built', '#error "/*"\n#define return return -\n#error "*/ built'
            ),
        ),
        "guard condition rewritten": (
            "double",
            double.replace(GUARD_CONDITIONS[1], "0"),
        ),
        "fast-math guard removed": (
            "double",
            double.replace(f"#if {GUARD_CONDITIONS[0]}", "#if 0 && 1").replace(
                "#elif FLT", "#if FLT"
            ),
        ),
        "unsigned hex threshold": (
            "fixed:Q16.16",
            fixed.replace("6553)", "0x80000000)").replace("<= 6553", "<= 0x80000000"),
        ),
        "threshold beyond long long": (
            "fixed:Q16.16",
            fixed.replace("<= 6553", "<= 18446744073709558169"),
        ),
        "double literal beyond the range": ("double", double.replace("0x1p-2;", "1e400;")),
        "typedef of int32_t": (
            "fixed:Q16.16",
            fixed.replace("#define POLICY_N", "typedef short int32_t;\n#define POLICY_N"),
        ),
        "second function": (
            "double",
            double.replace("#endif\n\n#endif", "double g(void);\n#endif\n\n#endif"),
        ),
        "threshold one ulp up": (
            "double",
            double.replace("0x1.999999999999ap-4", "0x1.999999999999bp-4"),
        ),
        "bits: prelude key of -0.0 changed": (
            "double",
            bits.replace(
                "key[i] = UINT64_C(0x8000000000000000); /* -0.0",
                "key[i] = UINT64_C(0x7fffffffffffffff); /* -0.0",
            ),
        ),
        "bits: NaN test dropped": (
            "double",
            bits.replace("UINT64_C(0x7ff0000000000000)", "UINT64_C(0xfff0000000000000)"),
        ),
        "bits: threshold key one up": (
            "double",
            bits.replace("UINT64_C(0xbfb999999999999a)", "UINT64_C(0xbfb999999999999b)"),
        ),
        # Issue 26, class 1: builds that change the constants.
        "single-precision-constant probe removed": (
            "double",
            "\n".join(
                line for line in double.split("\n") if not line.startswith(("typedef", "/* Stops"))
            ),
        ),
        "decimal literal, not a double (x87 keeps 0.1 in long double)": (
            "double",
            double.replace("0x1.999999999999ap-4", "0.1"),
        ),
        "fixed point compared with a double constant, no probe": (
            "fixed:Q16.16",
            fixed.replace("<= 6553)", "<= 6553.0)"),
        ),
        # Class 2: guards present but toothless.
        "guard without its #error lines": (
            "double",
            "\n".join(line for line in double.split("\n") if not line.startswith("#error")),
        ),
        "__FINITE_MATH_ONLY__ defined through the constant allowance": (
            "double",
            double.replace("policy(", "__finite_math_only_(")
            .replace("#define POLICY_N_FEATURES 2", "#define __FINITE_MATH_ONLY__ 0")
            .replace("POLICY_NEEDS", "__FINITE_MATH_ONLY__NEEDS"),
        ),
        "DBL_MANT_DIG defined through the constant allowance": (
            "double",
            double.replace("policy(", "dbl(")
            .replace("#define POLICY_N_FEATURES 2", "#define DBL_MANT_DIG 53")
            .replace("POLICY_NEEDS", "DBL_NEEDS"),
        ),
        # Class 3: integer constants whose type depends on int's width.
        "0x8000 (unsigned where int has 16 bits)": (
            "fixed:Q16.16",
            fixed.replace("return -65536;", "return -0x8000 - 0x8000;"),
        ),
        # Class 4: interfaces.
        "obs[N] beyond the tree's features": ("double", double.replace("obs[2])", "obs[3])")),
        "N_FEATURES beyond the tree's": (
            "double",
            double.replace("POLICY_N_FEATURES 2", "POLICY_N_FEATURES 3"),
        ),
        # Class 7: what only the differential build's warnings caught.
        "?: mixing int and float": (
            "float",
            single.replace("return -0x1p+0f;", "return obs[0] <= 0 ? 16777217 : -0x1p+0f;"),
        ),
        "-(-2147483647 - 1)": (
            "fixed:Q16.16",
            fixed.replace("return -65536;", "return -(-2147483647 - 1);"),
        ),
        "fixed point compared with a float (rounds)": (
            "fixed:Q16.16",
            fixed.replace("<= 6553)", "<= 6553.0f)"),
        ),
        # Class 8: once a traceback.
        "K&R definition": (
            "double",
            double.replace("policy(const double obs[2])", "policy(obs) const double obs[2];"),
        ),
    }
    ternary = double.replace(
        body,
        "static inline double policy(const double obs[2])\n{\n"
        "    return obs[0] <= 0x1.999999999999ap-4 ? -1.0 : (obs[1] <= -0.0 ? -0.0 : 0.25);\n}",
    )
    equivalent = {
        "exact decimal literals": (
            "double",
            double.replace("-0x1p+0", "-1.0").replace("0x1p-2", "0.25"),
        ),
        "CRLF line ends": ("double", double.replace("\n", "\r\n")),
        "dead if (0) branch": (
            "double",
            double.replace("    if (obs[0]", "    if (0) { return 5.0; }\n    if (obs[0]"),
        ),
        "ternary return": ("double", ternary),
        "!(x <= t) with the branches swapped": (
            "double",
            double.replace(
                body,
                "static inline double policy(const double obs[2])\n{\n"
                "    if (!(obs[0] <= 0x1.999999999999ap-4)) {\n"
                "        return !(obs[1] <= 0.0) ? 0.25 : -0.0;\n"
                "    }\n"
                "    return -1.0;\n}",
            ),
        ),
        "no braces, swapped operands": (
            "double",
            double.replace(
                body,
                "static inline double policy(const double obs[2])\n{\n"
                "    if (0x1.999999999999ap-4 >= obs[0]) return -1.0;\n"
                "    else if (-0.0 >= obs[1]) return -0.0;\n"
                "    else return 0.25;\n}",
            ),
        ),
    }
    return wrong, equivalent


def python_cases() -> tuple[dict[str, str], dict[str, str]]:
    text = str(export(DOCUMENT, "python"))
    head = "def policy(obs):"
    wrong = {
        "return annotation": text.replace(head, 'def policy(obs) -> exec("float = int"):'),
        "argument annotation": text.replace(head, "def policy(obs: exec('float = int')):"),
        "decorator": text.replace(head, "@staticmethod\n" + head),
        "default argument": text.replace(head, "def policy(obs=[]):"),
        "subscript target": text.replace(
            "FEATURES = ('x', 'y')", "FEATURES = {}\nFEATURES[exec('float = int')] = ()"
        ),
        "attribute target": text.replace("FEATURES = ('x', 'y')", "FEATURES.x = 1"),
        "tuple target": text.replace("FEATURES = ('x', 'y')", "FEATURES, float = 1, 2"),
        "float rebound": text.replace("FEATURES = ('x', 'y')", "float = 1.0"),
        "__builtins__ replaced": text.replace("FEATURES = ('x', 'y')", "__builtins__ = {}"),
        "function name rebound": text + "policy = 1.0\n",
        "comparison without float()": text.replace("float(obs[0])", "obs[0]"),
        "import": "import os\n" + text,
        "global statement": text.replace('    """Return', '    global FEATURES\n    """Return'),
        "walrus in a condition": text.replace(
            "float(obs[0]) <= 0.1", "(float := int) and float(obs[0]) <= 0.1"
        ),
        "not x > t (NaN goes the other way)": text.replace(
            "float(obs[0]) <= 0.1", "not float(obs[0]) > 0.1"
        ),
        "threshold one ulp down": text.replace("<= 0.1", "<= 0.09999999999999999"),
        # Issue 26, class 5: import decodes other text than the reader sees.
        "utf-7 coding cookie": "# -*- coding: utf-7 -*-\n" + text,
        "unicode_escape coding cookie": "# coding: unicode_escape\n" + text,
        "raw_unicode_escape coding cookie": "# coding=raw_unicode_escape\n" + text,
        "lone carriage return": text.replace("  # 'x'\n", "  # 'x'\r", 1),
    }
    equivalent = {
        "elif and ternary": (
            "def policy(obs):\n"
            "    if float(obs[0]) <= 0.1:\n        return -1.0\n"
            "    elif float(obs[1]) <= -0.0:\n        return -0.0\n"
            "    return 0.25 if True else 1.0\n"
        ),
        "not x <= t with the branches swapped": (
            "def policy(obs):\n"
            "    if not float(obs[0]) <= 0.1:\n"
            "        return 0.25 if not float(obs[1]) <= 0.0 else -0.0\n"
            "    return -1.0\n"
        ),
        "dead if 0: branch": text.replace(
            "    if float(obs[0])", "    if 0:\n        return 5.0\n    if float(obs[0])"
        ),
        "CRLF line ends": text.replace("\n", "\r\n"),
        "swapped operands, integer literal": (
            "FEATURES = ('x', 'y')\n\ndef policy(obs):\n"
            "    if 0.1 >= float(obs[0]):\n        return -1.0\n"
            "    if 0 >= float(obs[1]):\n        return -0.0\n"
            "    return 0.25\n"
        ),
    }
    return wrong, equivalent


def smt_cases() -> tuple[dict[str, tuple[str, str]], dict[str, tuple[str, str]]]:
    real, fp = str(export(DOCUMENT, "smtlib")), str(export(DOCUMENT, "smtlib-fp"))
    rules = str(export(DOCUMENT, "smtlib-rules"))
    real_head = "(define-fun policy ((obs_0 Real) (obs_1 Real)) Real"
    hidden = '(set-info :source "a;") (define-fun policy ((a Real)) Real 5.0) ; "\n'
    wrong = {
        "define-fun hidden behind a string": ("smtlib", hidden + real),
        "define-fun-rec": ("smtlib", real.replace("(define-fun ", "(define-fun-rec ")),
        "extra assert": ("smtlib", real + "(assert false)\n"),
        "quoted symbol hiding a comment": ("smtlib", "(set-info :x |;|)\n" + real),
        "second define-fun": ("smtlib-fp", "(define-fun other () Bool true)\n" + fp),
        "declare-fun": ("smtlib-fp", "(declare-fun u () Bool)\n" + fp),
        "set-logic": ("smtlib", "(set-logic QF_LRA)\n" + real),
        "wrong arity": ("smtlib", real.replace(" (obs_1 Real)", "")),
        "threshold changed": (
            "smtlib",
            real.replace("3602879701896397 36028797018963968", "1 10"),
        ),
        # Issue 26, class 5: a lone CR ends a comment for a universal-newline reader only.
        "lone CR ending a comment": ("smtlib", real.replace("; 'x' <= 0.1\n", "; 'x' <= 0.1\r", 1)),
        # Class 6: SMT-LIB requires distinct parameters; solvers disagree on which binds.
        "parameter declared twice": (
            "smtlib",
            real.replace("(obs_1 Real)", "(obs_0 Real)").replace("obs_1", "obs_0"),
        ),
        # Class 8: once a traceback; unspecified in SMT-LIB.
        "division by zero": ("smtlib", real_head + " (/ obs_0 0.0))\n"),
        "quantifier": ("smtlib", real_head + " (ite (exists ((z Real)) (> z obs_0)) 1.0 0.0))\n"),
        "fp.min of zeros": (
            "smtlib-fp",
            fp.replace(
                "(fp #b1 #b00000000000 #x0000000000000)  ; -0.0",
                "(fp.min (_ -zero 11 53) (_ +zero 11 53))",
            ),
        ),
    }
    equivalent = {
        "not fp.leq with the branches swapped": (
            "smtlib-fp",
            fp[: fp.index("  (ite")]
            + "  (ite (not (fp.leq obs_0 (fp #b0 #b01111111011 #x999999999999a)))\n"
            "    (ite (not (fp.leq obs_1 (_ +zero 11 53))) (fp #b0 #b01111111101 #x0000000000000)"
            " (_ -zero 11 53))\n"
            "    (fp #b1 #b01111111111 #x0000000000000)))\n",
        ),
        "a string in a comment": ("smtlib", '; a "quoted ; thing\n' + real),
        "Float64 output sort in rules": (
            "smtlib-rules",
            rules.replace(
                "(declare-const policy (_ FloatingPoint 11 53))", "(declare-const policy Float64)"
            ),
        ),
        "CRLF line ends": ("smtlib-fp", fp.replace("\n", "\r\n")),
    }
    return wrong, equivalent


def dot_cases() -> tuple[dict[str, str], dict[str, str]]:
    text = str(export(DOCUMENT, "dot"))
    wrong = {
        "edge to n01": text.replace("n0 -> n1 ", "n0 -> n01 "),
        "node declared twice": text.replace("}", '  n1 [label="5.0"];\n}'),
        "edge chain": text.replace("}", "  n1 -> n2 -> n1;\n}"),
        "subgraph": text.replace("}", "  subgraph s { n1; }\n}"),
        "strict": "strict " + text,
        "edge default label": text.replace('node [fontname="Helvetica"];', "edge [label=yes];"),
        "node named with a trailing space": text.replace("n0 -> n1 ", '"n1 " -> n1 '),
        "label escape": text.replace('label="-1.0"', 'label="\\N"'),
        "threshold changed": text.replace("x <= 0.1", "x <= 0.2"),
        "lone carriage return": text.replace("\n", "\r", 2),
    }
    equivalent = {
        "quoted IDs and no semicolons": text.replace("n1 [", '"n1" [').replace("];", "]"),
        "statements reordered": "\n".join(
            [line for line in text.splitlines() if "->" not in line][:-1]
            + [line for line in text.splitlines() if "->" in line][::-1]
            + ["}"]
        ),
    }
    return wrong, equivalent


def main() -> None:
    start = time.perf_counter()
    results: dict[str, dict[str, object]] = {}
    c_wrong, c_equivalent = c_cases()
    py_wrong, py_equivalent = python_cases()
    smt_wrong, smt_equivalent = smt_cases()
    dot_wrong, dot_equivalent = dot_cases()
    plans = {
        "c": ({k: ("c", *v) for k, v in c_wrong.items()}, {k: ("c", *v) for k, v in c_equivalent.items()}),
        "python": ({k: ("python", "double", v) for k, v in py_wrong.items()},
                   {k: ("python", "double", v) for k, v in py_equivalent.items()}),
        "smtlib": ({k: (v[0], "double", v[1]) for k, v in smt_wrong.items()},
                   {k: (v[0], "double", v[1]) for k, v in smt_equivalent.items()}),
        "dot": ({k: ("dot", "double", v) for k, v in dot_wrong.items()},
                {k: ("dot", "double", v) for k, v in dot_equivalent.items()}),
    }  # fmt: skip
    for family, (wrong, equivalent) in plans.items():
        killed, escaped, rejected = [], [], []
        for name, (target, c_type, text) in wrong.items():
            compare = "bits" if name.startswith("bits:") else "fp"
            check = check_export(
                DOCUMENT, target, c_type=c_type, c_compare=compare, artifact=text,
                differential=False,
            )  # fmt: skip
            assert check.proof is not None
            (escaped if check.proof.ok else killed).append(name)
        for name, (target, c_type, text) in equivalent.items():
            check = check_export(DOCUMENT, target, c_type=c_type, artifact=text, differential=False)
            assert check.proof is not None
            if not check.proof.ok:
                rejected.append(f"{name}: {check.proof.detail}")
        results[family] = {
            "wrong": len(wrong),
            "killed": len(killed),
            "kill_rate": len(killed) / len(wrong),
            "escaped": escaped,
            "equivalent": len(equivalent),
            "equivalent_proved": len(equivalent) - len(rejected),
            "equivalent_rejected": rejected,
        }
    seconds = time.perf_counter() - start
    payload = {"results": results, "seconds": seconds, "load": os.getloadavg()[0]}
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    write_bytes_atomic(RESULTS, (json.dumps(payload, indent=2) + "\n").encode())
    print("| target | wrong artifacts | killed | kill rate | equivalent edits proved |")
    print("|---|---:|---:|---:|---:|")
    for family, row in results.items():
        print(
            f"| {family} | {row['wrong']} | {row['killed']} | {row['kill_rate']:.0%} | "
            f"{row['equivalent_proved']}/{row['equivalent']} |"
        )
        for name in row["escaped"]:  # type: ignore[attr-defined]
            print(f"  ESCAPED: {name}")
        for name in row["equivalent_rejected"]:  # type: ignore[attr-defined]
            print(f"  REJECTED: {name}")
    print(f"\n{seconds:.1f} s, load {payload['load']:.2f}; written to {RESULTS}")


if __name__ == "__main__":
    main()
