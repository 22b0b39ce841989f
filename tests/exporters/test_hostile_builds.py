"""Builds that break IEEE 754: the double and float exports refuse them, the bits variant is exact.

``-ffast-math`` lets gcc and clang assume no NaN and no signed zero, and a
``-ffast-math`` shared object loaded into a process sets flush-to-zero and
denormals-are-zero for it. The floating-point exports must refuse to
compile under the first; the integer-compare (``--c-compare bits``) variant
must decide exactly like the tree under both, at every boundary point.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings

from romanesco.exporters import export
from romanesco.tree import Leaf, Split, TreeDocument
from romanesco.verify import check_export
from romanesco.verify._points import boundary_points
from romanesco.verify._run import STRICT_FLAGS, ftz_daz_available, run_c
from romanesco.verify._semantics import Semantics

from .strategies import documents, golden_document

COMPILERS = ["gcc", "clang"]
NON_IEEE = {
    "gcc": [["-ffast-math"], ["-Ofast"], ["-ffinite-math-only"], ["-fno-signed-zeros"]],
    "clang": [["-ffast-math"], ["-Ofast"], ["-ffinite-math-only"]],
}


def compiler(name: str) -> str:
    path = shutil.which(name)
    if path is None:  # .ci/run installs clang; a machine without it must not pass silently
        pytest.fail(f"{name} is not installed")
    return path


@pytest.mark.parametrize("cc", COMPILERS)
@pytest.mark.parametrize("c_type", ["double", "float"])
def test_floating_point_exports_refuse_non_ieee_builds(
    cc: str, c_type: str, tmp_path: Path
) -> None:
    (tmp_path / "policy.h").write_text(str(export(golden_document(), "c", c_type=c_type)))
    (tmp_path / "use.c").write_text('#include "policy.h"\n')
    for flags in NON_IEEE[cc]:
        result = subprocess.run(
            [compiler(cc), *STRICT_FLAGS, *flags, "-c", "use.c", "-o", "use.o"],
            cwd=tmp_path,
            capture_output=True,
            text=True,
        )
        errors = [line for line in result.stderr.splitlines() if "error" in line]
        assert result.returncode != 0, (flags, result.stderr)
        assert "-ffast-math" in errors[0] and "--c-compare bits" in errors[0], result.stderr


def _tree_values(document: TreeDocument, points: np.ndarray, semantics: Semantics) -> np.ndarray:
    return semantics.tree_values(document.root, points)


BUILDS = [(("-O3", "-ffast-math"), False), (("-O2",), True), (("-O3", "-ffast-math"), True)]


@pytest.mark.parametrize("cc", COMPILERS)
@pytest.mark.parametrize("c_type", ["double", "float"])
def test_bits_variant_is_exact_under_fast_math_and_ftz_daz(cc: str, c_type: str) -> None:
    assert ftz_daz_available(), "the FTZ/DAZ runs need x86 (MXCSR)"
    document = golden_document()
    text = str(export(document, "c", c_type=c_type, c_compare="bits"))
    semantics = Semantics("f64" if c_type == "double" else "f32")
    points = boundary_points(document.root, len(document.features), semantics, limit=4096)
    expected = _tree_values(document, points, semantics)
    domain = semantics.domain
    for flags, ftz_daz in BUILDS:
        got = run_c(text, "policy", domain, domain, points, compiler(cc), flags=flags,
                    ftz_daz=ftz_daz)  # fmt: skip
        assert got.tobytes() == expected.tobytes(), (flags, ftz_daz)


@pytest.mark.parametrize("cc", COMPILERS)
def test_ftz_daz_changes_what_a_floating_point_export_decides(cc: str) -> None:
    # The harness can fail: with DAZ the subnormal input reads as 0.0 <= 0.0, against the tree.
    document = TreeDocument(Split(0, 0.0, Leaf(-1.0), Leaf(1.0)), ("x",))
    points = np.array([[5e-324], [-0.0], [0.0]])
    text = str(export(document, "c"))
    assert run_c(text, "policy", "f64", "f64", points, compiler(cc)).tolist() == [1.0, -1.0, -1.0]
    flushed = run_c(text, "policy", "f64", "f64", points, compiler(cc), ftz_daz=True)
    assert flushed.tolist() == [-1.0, -1.0, -1.0]
    bits = str(export(document, "c", c_compare="bits"))
    exact = run_c(bits, "policy", "f64", "f64", points, compiler(cc), ftz_daz=True)
    assert exact.tolist() == [1.0, -1.0, -1.0]


@settings(
    max_examples=4, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(document=documents())
# gcc -O3 -ffast-math merged a 0.0 leaf with a -0.0 leaf until the union was volatile.
@example(document=TreeDocument(Split(0, 0.0, Leaf(0.0), Leaf(-0.0)), ("a", "b")))
@example(document=TreeDocument(Split(0, 5e-324, Leaf(1e-45), Leaf(-5e-324)), ("a",)))
def test_bits_variant_is_proved_and_runs_exactly_on_random_trees(document: TreeDocument) -> None:
    for c_type in ("double", "float"):
        check = check_export(document, "c", c_type=c_type, c_compare="bits", points=512)
        assert check.ok, (check.proof, check.differential)
        assert check.differential is not None and "-O3 -ffast-math" in check.differential.detail
        assert "FTZ/DAZ" in check.differential.detail


@pytest.mark.parametrize("cc", COMPILERS)
def test_a_feature_named_like_a_comment_compiles_without_a_warning(cc: str, tmp_path: Path) -> None:
    document = TreeDocument(Split(0, 0.5, Leaf(-1.0), Leaf(1.0)), ("a/*b", "c*/d", "e//f??/"))
    for c_type, compare in [("double", "fp"), ("float", "bits"), ("fixed:Q16.16", "fp")]:
        (tmp_path / "policy.h").write_text(
            str(export(document, "c", c_type=c_type, c_compare=compare))
        )
        (tmp_path / "use.c").write_text('#include "policy.h"\nint unit;\n')
        result = subprocess.run(
            [compiler(cc), *STRICT_FLAGS, "-Wno-unused-function", "-c", "use.c", "-o", "use.o"],
            cwd=tmp_path,
            capture_output=True,
            text=True,
        )
        assert (result.returncode, result.stderr) == (0, ""), (c_type, compare)
        assert check_export(document, "c", c_type=c_type, c_compare=compare).ok
