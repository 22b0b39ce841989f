# ruff: noqa: E501  (the build table is data: one build a line)
"""Every C variant under every build a user can choose: exact like the tree, or no build.

For one tree whose thresholds and actions are the hard cases (0.1, -0.5,
+-1e300, the smallest subnormal, -0.0), each C variant (``double``,
``float``, ``fixed:Q16.16``, and ``--c-compare bits`` for ``double`` and
``float``) is compiled with a small driver into an executable, with the
strict warning flags and each build below, then run on the tree's boundary
points (:func:`romanesco.verify._points.boundary_points`); its outputs are
compared bit for bit with the tree's. A cell is

- ``exact``: it built and every output was the tree's;
- ``#error``: the header refused the build (the message is recorded);
- ``DIFFERS``: it built and some output was not the tree's (the first is
  recorded);
- ``flag refused``: the compiler rejects the flag itself (clang and
  ``-fsingle-precision-constant``);
- ``builds``: a cross compiler (no simulator here), which only shows the
  header compiles warning-free or stops at its ``#error``.

Builds: ``-O0`` to ``-O3``, ``-ffast-math``, ``-Ofast``,
``-ffinite-math-only``, ``-fno-signed-zeros``, ``-funsafe-math-optimizations``,
``-fsingle-precision-constant``,
``-m32 -mfpmath=387`` (x87, ``FLT_EVAL_METHOD`` 2; ``-m32 -mno-sse`` for
clang), ``-O2`` with flush-to-zero and denormals-are-zero set at run time
(MXCSR), ``avr-gcc -mmcu=atmega328p`` (16-bit ``int``, 32-bit ``double``;
the installed avr-gcc has no ``-mdouble=64``), and ``arm-none-eabi-gcc
-mcpu=cortex-m0``.

Prints the table and writes ``bench/results/hostile_builds.json``.

Run: ``python bench/hostile_builds.py``
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from romanesco._atomic import write_bytes_atomic
from romanesco.exporters import export
from romanesco.tree import Leaf, Split, TreeDocument
from romanesco.verify._points import boundary_points
from romanesco.verify._run import STRICT_FLAGS
from romanesco.verify._semantics import Semantics

RESULTS = Path(__file__).parent / "results" / "hostile_builds.json"
DOCUMENT = TreeDocument(
    Split(
        1,
        0.1,
        Split(0, -0.5, Leaf(-1.0), Leaf(0.30000000000000004)),
        Split(
            1,
            1e300,
            Split(0, -1e300, Leaf(5e-324), Leaf(-0.0)),
            Split(2, 5e-324, Leaf(0.25), Split(0, 0.0, Leaf(1.0), Leaf(-0.0))),
        ),
    ),
    ("position", "velocity", "angle"),
)
VARIANTS = [
    ("double", "fp"),
    ("double", "bits"),
    ("float", "fp"),
    ("float", "bits"),
    ("fixed:Q16.16", "fp"),
]
# (label, compiler, flags, FTZ/DAZ at run time, runs here)
BUILDS: list[tuple[str, str, tuple[str, ...], bool, bool]] = [
    *[(f"{cc} {o}", cc, (o,), False, True) for cc in ("gcc", "clang") for o in ("-O0", "-O1", "-O2", "-O3")],
    *[
        (f"{cc} {flag}", cc, ("-O2", flag), False, True)
        for cc in ("gcc", "clang")
        for flag in ("-ffast-math", "-Ofast", "-ffinite-math-only", "-fno-signed-zeros", "-funsafe-math-optimizations", "-fsingle-precision-constant")
    ],
    ("gcc -m32 -mfpmath=387", "gcc", ("-O2", "-m32", "-mfpmath=387"), False, True),
    ("clang -m32 -mno-sse", "clang", ("-O2", "-m32", "-mno-sse"), False, True),
    ("gcc -O2, FTZ/DAZ at run time", "gcc", ("-O2",), True, True),
    ("clang -O2, FTZ/DAZ at run time", "clang", ("-O2",), True, True),
    ("avr-gcc (16-bit int)", "avr-gcc", ("-Os", "-mmcu=atmega328p"), False, False),
    ("arm-none-eabi-gcc cortex-m0", "arm-none-eabi-gcc", ("-Os", "-mcpu=cortex-m0", "-mthumb"), False, False),
]  # fmt: skip
_C = {"f64": "double", "f32": "float", "i32": "int32_t"}
_NUMPY = {"f64": np.float64, "f32": np.float32, "i32": np.int32}
_BITS = {"f64": np.uint64, "f32": np.uint32, "i32": np.uint32}


def _driver(domain: str, ftz_daz: bool) -> str:
    """A main() that reads rows of observations on stdin and writes policy's results."""
    scalar = _C[domain]
    setup = "    _mm_setcsr(_mm_getcsr() | 0x8040u); /* FTZ and DAZ */\n" if ftz_daz else ""
    return (
        "#include <stdio.h>\n#include <stdlib.h>\n#include <stdint.h>\n"
        + ("#include <xmmintrin.h>\n" if ftz_daz else "")
        + '#include "policy.h"\n'
        "int main(void)\n{\n"
        f"    {scalar} row[POLICY_N_FEATURES];\n"
        f"{setup}"
        "    while (fread(row, sizeof row, 1, stdin) == 1) {\n"
        f"        {scalar} out = policy(row);\n"
        "        if (fwrite(&out, sizeof out, 1, stdout) != 1) {\n            return 1;\n        }\n"
        "    }\n    return 0;\n}\n"
    )


def _cell(
    c_type: str, compare: str, build: tuple[str, str, tuple[str, ...], bool, bool]
) -> dict[str, Any]:
    label, compiler, flags, ftz_daz, runs = build
    if shutil.which(compiler) is None:
        return {"result": "not installed"}
    domain = {"double": "f64", "float": "f32"}.get(c_type, "i32")
    semantics = Semantics(domain, 16 if domain == "i32" else 0)  # type: ignore[arg-type]
    points = boundary_points(DOCUMENT.root, len(DOCUMENT.features), semantics, limit=4096)
    expected = semantics.tree_values(DOCUMENT.root, points)
    with tempfile.TemporaryDirectory(prefix="romanesco-hostile-") as folder:
        directory = Path(folder)
        header = str(export(DOCUMENT, "c", c_type=c_type, c_compare=compare))
        (directory / "policy.h").write_bytes(header.encode())
        (directory / "main.c").write_bytes(_driver(domain, ftz_daz).encode())
        output = ["-o", "main"] if runs else ["-c", "-o", "main.o"]
        command = [compiler, *STRICT_FLAGS, *flags, "main.c", *output]
        built = subprocess.run(command, cwd=directory, capture_output=True, text=True)
        if built.returncode != 0:
            errors = [line for line in built.stderr.splitlines() if "error" in line]
            first = errors[0] if errors else built.stderr.strip()[:200]
            if "romanesco:" in first or "NEEDS_DOUBLE_CONSTANTS" in first:
                return {"result": "#error", "message": first}
            if "not supported" in first or "unrecognized" in first or "unknown" in first:
                return {"result": "flag refused", "message": first}
            raise SystemExit(f"{label}, {c_type} {compare}: the build failed:\n{built.stderr}")
        if not runs:
            return {"result": "builds"}
        rows = np.ascontiguousarray(points, dtype=_NUMPY[domain])
        ran = subprocess.run(
            [str(directory / "main")], input=rows.tobytes(), capture_output=True, check=True
        )
    got = np.frombuffer(ran.stdout, dtype=_NUMPY[domain])
    if len(got) != len(points):
        raise SystemExit(f"{label}, {c_type} {compare}: {len(got)} outputs for {len(points)} rows")
    differs = np.flatnonzero(got.view(_BITS[domain]) != expected.view(_BITS[domain]))
    if differs.size:
        index = int(differs[0])
        return {
            "result": "DIFFERS",
            "points": len(points),
            "wrong": int(differs.size),
            "first": {
                "obs": [repr(value) for value in points[index].tolist()],
                "got": repr(got[index].item()),
                "tree": repr(expected[index].item()),
            },
        }
    return {"result": "exact", "points": len(points)}


def main() -> None:
    start = time.perf_counter()
    load_before = os.getloadavg()
    table: dict[str, dict[str, Any]] = {}
    for build in BUILDS:
        row = {}
        for c_type, compare in VARIANTS:
            row[f"{c_type}{', bits' if compare == 'bits' else ''}"] = _cell(c_type, compare, build)
        table[build[0]] = row
    seconds = time.perf_counter() - start
    payload = {
        "variants": [f"{c}{', bits' if m == 'bits' else ''}" for c, m in VARIANTS],
        "table": table,
        "seconds": seconds,
        "load": {"before": load_before, "after": os.getloadavg()},
    }
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    write_bytes_atomic(RESULTS, (json.dumps(payload, indent=2) + "\n").encode())
    variants = payload["variants"]
    print("| build | " + " | ".join(variants) + " |")
    print("|---|" + "---|" * len(variants))
    for label, row in table.items():
        print(f"| {label} | " + " | ".join(row[name]["result"] for name in variants) + " |")
    print(f"\n{seconds:.1f} s, load {load_before[0]:.2f}; written to {RESULTS}")


if __name__ == "__main__":
    main()
