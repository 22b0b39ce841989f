"""The C exports compile warning-free under gcc and clang, refuse the wrong target, and the
example main builds and runs."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings

from romanesco.exporters import export
from romanesco.tree import Leaf, Node, Split, TreeDocument

from .strategies import documents, golden_document

STRICT = [
    "-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-Wconversion",
    "-Wdouble-promotion", "-Wcast-qual",
]  # fmt: skip
COMPILERS = ["gcc", "clang"]
VARIANTS = [
    "double", "float", "fixed:Q16.16", "fixed:Q1.31", "fixed:Q32.0", "double,bits", "float,bits",
]  # fmt: skip


def compiler(name: str) -> str:
    path = shutil.which(name)
    if path is None:  # .ci/run installs clang; a machine without it must not pass silently
        pytest.fail(f"{name} is not installed")
    return path


def build(cc: str, folder: Path, source: str, *extra: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [compiler(cc), *STRICT, *extra, source],
        cwd=folder,
        capture_output=True,
        text=True,
    )


def write_pair(folder: Path, document: TreeDocument, variant: str) -> None:
    """The header and the example main of ``variant``: a C type, ``,bits`` for that mode."""
    c_type, _, compare = variant.partition(",")
    options = {"c_type": c_type, "c_compare": compare or "fp"}
    (folder / "policy.h").write_text(str(export(document, "c", **options)))
    (folder / "policy_main.c").write_text(str(export(document, "c-main", **options)))


@pytest.mark.parametrize("cc", COMPILERS)
@pytest.mark.parametrize("c_type", VARIANTS)
@pytest.mark.parametrize("optimise", ["-O0", "-O2"])
def test_header_and_main_compile_without_a_warning(
    cc: str, c_type: str, optimise: str, tmp_path: Path
) -> None:
    document = golden_document()
    if c_type == "fixed:Q1.31":
        # Q1.31 holds [-1, 1): the golden tree's action 1.0 does not fit, so scale the tree.
        document = TreeDocument(_halved(document.root), document.features)
    write_pair(tmp_path, document, c_type)
    result = build(cc, tmp_path, "policy_main.c", optimise, "-o", "policy")
    assert result.returncode == 0, result.stderr
    assert result.stderr == ""


def _halved(node: Node) -> Node:
    if isinstance(node, Leaf):
        return Leaf(node.action / 2)
    return Split(node.feature, node.threshold, _halved(node.le), _halved(node.gt))


@pytest.mark.parametrize("cc", COMPILERS)
def test_a_header_included_twice_and_a_leaf_only_tree_compile(cc: str, tmp_path: Path) -> None:
    (tmp_path / "policy.h").write_text(str(export(TreeDocument(Leaf(2.0), ()), "c")))
    (tmp_path / "twice.c").write_text(
        '#include "policy.h"\n#include "policy.h"\n'
        "double call(void);\ndouble call(void) { double obs[1] = {0.0}; return policy(obs); }\n"
    )
    result = build(cc, tmp_path, "twice.c", "-c", "-o", "twice.o")
    assert result.returncode == 0, result.stderr


@settings(
    max_examples=15, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(document=documents())
def test_random_trees_with_arbitrary_feature_names_compile_with_both(
    document: TreeDocument, tmp_path_factory: pytest.TempPathFactory
) -> None:
    folder = tmp_path_factory.mktemp("c")
    for c_type, compare in [
        ("double", "fp"), ("float", "fp"), ("fixed:Q16.16", "fp"), ("double", "bits"),
        ("float", "bits"),
    ]:  # fmt: skip
        (folder / "policy.h").write_text(
            str(export(document, "c", c_type=c_type, c_compare=compare))
        )
        (folder / "use.c").write_text('#include "policy.h"\n')
        for cc in COMPILERS:
            result = build(cc, folder, "use.c", "-c", "-o", "use.o")
            assert result.returncode == 0, (c_type, compare, cc, result.stderr)


def avr_clang(folder: Path, source: str) -> subprocess.CompletedProcess[str]:
    # A real target where double is 32 bits: clang's AVR backend (__DBL_MANT_DIG__ 24).
    # -ffreestanding uses clang's own float.h and stdint.h; nothing is linked.
    return build(
        "clang",
        folder,
        source,
        "--target=avr",
        "-mmcu=atmega328p",
        "-ffreestanding",
        "-Wno-avr-rtlib-linking-quirks",
        "-c",
        "-o",
        "avr.o",
    )


def test_double_export_refuses_to_compile_where_double_is_32_bits(tmp_path: Path) -> None:
    (tmp_path / "policy.h").write_text(str(export(golden_document(), "c")))
    (tmp_path / "avr.c").write_text('#include "policy.h"\nint avr_unit;\n')
    result = avr_clang(tmp_path, "avr.c")
    assert result.returncode != 0
    errors = [line for line in result.stderr.splitlines() if "error:" in line]
    # The #error is the only complaint, and it names the way out.
    assert len(errors) == 1, result.stderr
    assert "double is not IEEE 754 binary64" in errors[0]
    assert "--c-type float" in errors[0]


@pytest.mark.parametrize("c_type", ["float", "fixed:Q16.16"])
def test_float_and_fixed_exports_compile_for_avr(c_type: str, tmp_path: Path) -> None:
    (tmp_path / "policy.h").write_text(str(export(golden_document(), "c", c_type=c_type)))
    (tmp_path / "avr.c").write_text(
        '#include "policy.h"\n'
        + (
            "float call(const float *obs);\nfloat call(const float *obs) { return policy(obs); }\n"
            if c_type == "float"
            else "int32_t call(const int32_t *obs);\n"
            "int32_t call(const int32_t *obs) { return policy(obs); }\n"
        )
    )
    result = avr_clang(tmp_path, "avr.c")
    assert result.returncode == 0, result.stderr
    assert (tmp_path / "avr.o").stat().st_size > 0


@pytest.mark.parametrize("cc", COMPILERS)
def test_example_main_runs_and_prints_the_tree_action(cc: str, tmp_path: Path) -> None:
    document = golden_document()
    cases = {
        "double": [
            (["-0.5", "0.1", "0"], "-0x1p+0 -1"),
            (["nan", "0x1.999999999999bp-4", "0"], "-0x0p+0 -0"),
            (["-1e308", "0.2", "0"], "0x0.0000000000001p-1022 4.9406564584124654e-324"),
            (["0", "inf", "nan"], "0x1p+0 1"),
        ],
        "float": [
            # The float 0.1 lies above the double 0.1: the tree sends it to the gt side.
            (["-0.5", "0.1", "0"], "-0x0p+0 -0"),
            (["-0.5", "0.099999994", "0"], "-0x1p+0 -1"),
            (["0", "inf", "0"], "0x1p-2 0.25"),
        ],
        "fixed:Q16.16": [(["-32768", "6553", "0"], "-65536 -1"), (["0", "6554", "5"], "0 0")],
    }
    cases["double,bits"] = cases["double"]
    cases["float,bits"] = cases["float"]
    for c_type, runs in cases.items():
        write_pair(tmp_path, document, c_type)
        result = build(cc, tmp_path, "policy_main.c", "-O2", "-o", "policy")
        assert result.returncode == 0, result.stderr
        for arguments, printed in runs:
            run = subprocess.run(
                [str(tmp_path / "policy"), *arguments], capture_output=True, text=True
            )
            assert (run.returncode, run.stdout.strip()) == (0, printed), (c_type, arguments)
        bad = subprocess.run(
            [str(tmp_path / "policy"), "x", "1", "2"], capture_output=True, text=True
        )
        assert bad.returncode == 2 and "not a" in bad.stderr
        usage = subprocess.run([str(tmp_path / "policy")], capture_output=True, text=True)
        assert usage.returncode == 2 and "usage" in usage.stderr
