"""Export proofs at scale: every target proved on 1,000 random trees, and the C's object size.

For each seeded random tree (depth 1 to 6, one to four features, thresholds
mixing ordinary values with subnormals, +-0, huge magnitudes, values around
the float32 range and 17-digit reprs) every verifiable target is exported,
read back and proved equal to the tree with z3; the script records per
target the total, mean and maximum seconds (export + read + proof), and
fails if any proof does not go through. It then compiles the C function of a
complete depth-3 tree at -O2 with gcc and clang and reports the bytes of its
``.text`` section (binutils ``size``), for each C variant.

Prints a table and writes ``bench/results/exports.json``.

Run: ``python bench/exports.py [--trees N] [--seed S]``
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np
import z3

from romanesco._atomic import write_bytes_atomic
from romanesco.exporters import export
from romanesco.tree import Leaf, Node, Split, TreeDocument
from romanesco.verify import VERIFIABLE_TARGETS, check_export

RESULTS = Path(__file__).parent / "results" / "exports.json"
C_TYPES = ("double", "float", "fixed:Q16.16")
STRICT = ["-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-Wconversion"]
EDGES = [
    0.0,
    -0.0,
    5e-324,
    -5e-324,
    1e-310,
    1e300,
    -1e300,
    1.7976931348623157e308,
    float.fromhex("0x1.fffffep+127"),
    math.nextafter(float.fromhex("0x1.fffffep+127"), math.inf),
    0.1,
    0.30000000000000004,
    -0.07,
    0.45,
    1 / 65536,
]


def random_tree(generator: np.random.Generator, n_features: int, depth: int) -> Node:
    def threshold() -> float:
        kind = generator.integers(3)
        if kind == 0:
            return float(EDGES[generator.integers(len(EDGES))])
        if kind == 1:
            return float(generator.uniform(-2.0, 2.0))
        bits = int(generator.integers(0, 2**64, dtype=np.uint64))
        value = float(np.array([bits], dtype=np.uint64).view(np.float64)[0])
        return value if math.isfinite(value) else 1.5

    def node(level: int) -> Node:
        if level == depth or (level > 0 and generator.random() < 0.25):
            return Leaf(float(generator.choice([-1.0, -0.5, -0.0, 0.0, 0.25, 0.1, 1.0, 2.5])))
        return Split(
            int(generator.integers(n_features)), threshold(), node(level + 1), node(level + 1)
        )

    return node(0)


def complete_tree(depth: int, feature: int = 0) -> Node:
    if depth == 0:
        return Leaf(float(feature) / 4 - 1)
    return Split(
        depth % 3,
        0.1 * depth - 0.25 * feature,
        complete_tree(depth - 1, 2 * feature),
        complete_tree(depth - 1, 2 * feature + 1),
    )


def text_size(compiler: str, header: str, c_type: str) -> int:
    scalar = {"double": "double", "float": "float"}.get(c_type, "int32_t")
    with tempfile.TemporaryDirectory() as folder:
        directory = Path(folder)
        (directory / "policy.h").write_text(header)
        # An external entry point: the static inline function is emitted through it, once.
        (directory / "unit.c").write_text(
            '#include "policy.h"\n'
            f"{scalar} entry(const {scalar} *obs);\n"
            f"{scalar} entry(const {scalar} *obs) {{ return policy(obs); }}\n"
        )
        subprocess.run(
            [compiler, *STRICT, "-O2", "-c", "unit.c", "-o", "unit.o"], cwd=directory, check=True
        )
        listing = subprocess.run(
            ["size", "-A", "unit.o"], cwd=directory, check=True, capture_output=True, text=True
        ).stdout
    for line in listing.splitlines():
        fields = line.split()
        if fields and fields[0] == ".text":
            return int(fields[1])
    raise RuntimeError(f"no .text section in:\n{listing}")


def version(command: list[str]) -> str:
    try:
        return subprocess.run(command, capture_output=True, text=True).stdout.splitlines()[0]
    except (OSError, IndexError):
        return "not found"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trees", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=20261214)
    args = parser.parse_args()
    generator = np.random.default_rng(args.seed)
    labels = [
        f"c ({c_type})" if target == "c" else target
        for target in VERIFIABLE_TARGETS
        for c_type in (C_TYPES if target == "c" else ("double",))
    ]
    seconds: dict[str, list[float]] = {label: [] for label in labels}
    sizes, depths = [], []
    start = time.perf_counter()
    for index in range(args.trees):
        n_features = int(generator.integers(1, 5))
        root = random_tree(generator, n_features, int(generator.integers(1, 7)))
        document = TreeDocument(root, tuple(f"f{feature}" for feature in range(n_features)))
        sizes.append(root.size)
        depths.append(root.depth)
        for target in VERIFIABLE_TARGETS:
            for c_type in C_TYPES if target == "c" else ("double",):
                label = f"c ({c_type})" if target == "c" else target
                tick = time.perf_counter()
                check = check_export(document, target, c_type=c_type, differential=False)
                seconds[label].append(time.perf_counter() - tick)
                if check.proof is None or not check.proof.ok:
                    detail = check.proof.detail if check.proof else "not run"
                    raise SystemExit(f"tree {index}, {label}: {detail}\n{root}")
        if (index + 1) % 100 == 0:
            print(f"  {index + 1} trees proved, {time.perf_counter() - start:.0f} s", flush=True)

    compilers = [name for name in ("gcc", "clang") if shutil.which(name)]
    depth3 = TreeDocument(complete_tree(3), ("f0", "f1", "f2"))
    object_bytes = {
        c_type: {
            compiler: text_size(compiler, str(export(depth3, "c", c_type=c_type)), c_type)
            for compiler in compilers
        }
        for c_type in C_TYPES
    }

    print(f"\n{args.trees} trees (seed {args.seed}): mean size {np.mean(sizes):.1f} splits, "
          f"max {max(sizes)}, depth up to {max(depths)}")  # fmt: skip
    print(f"{'target':18} {'proved':>7} {'total s':>9} {'mean ms':>9} {'max ms':>9}")
    targets = {}
    for label in labels:
        values = seconds[label]
        targets[label] = {
            "proved": len(values),
            "total_seconds": round(sum(values), 3),
            "mean_seconds": round(sum(values) / len(values), 6),
            "max_seconds": round(max(values), 4),
        }
        print(
            f"{label:18} {len(values):>7} {sum(values):>9.2f} "
            f"{1000 * sum(values) / len(values):>9.2f} {1000 * max(values):>9.1f}"
        )
    print("\n.text bytes of a complete depth-3 tree's C function at -O2:")
    for c_type, by_compiler in object_bytes.items():
        shown = ", ".join(f"{compiler} {size}" for compiler, size in by_compiler.items())
        print(f"  {c_type:14} {shown}")
    results = {
        "benchmark": "exports",
        "trees": args.trees,
        "seed": args.seed,
        "tree_sizes": {"mean": float(np.mean(sizes)), "max": max(sizes), "max_depth": max(depths)},
        "timing": "seconds per tree and target: export, read back and z3 proof",
        "targets": targets,
        "depth3_text_bytes_O2": object_bytes,
        "wall_seconds": round(time.perf_counter() - start, 1),
        "machine": {
            "platform": platform.platform(),
            "processor": platform.processor() or platform.machine(),
            "cpus": os.cpu_count(),
            "python": platform.python_version(),
            "z3": z3.get_version_string(),
            "gcc": version(["gcc", "--version"]),
            "clang": version(["clang", "--version"]),
        },
    }
    RESULTS.parent.mkdir(exist_ok=True)
    write_bytes_atomic(RESULTS, (json.dumps(results, indent=2) + "\n").encode("utf-8"))
    print(f"\nwrote {RESULTS}")


if __name__ == "__main__":
    main()
