"""Microcontroller sizes: each C variant built for Cortex-M0 and AVR, bytes and undefined symbols.

For a small tree (5 splits, 3 features) and a 45-split tree (4 features),
both seeded and with every leaf reachable, every C variant
(``double``, ``float``, ``fixed:Q16.16``, and ``--c-compare bits`` for
``double`` and ``float``) is compiled at ``-Os`` into an object holding one
non-inline function that calls the policy:

- Cortex-M0: ``arm-none-eabi-gcc -mcpu=cortex-m0 -mthumb`` (no FPU);
- AVR: ``avr-gcc -mmcu=atmega328p`` (``double`` is 32 bits there, so the
  ``double`` variants stop at their ``#error``).

It records the ``.text`` bytes (binutils ``size``) and the undefined symbols
(``nm -u``): the soft-float routines a variant needs. Prints a Markdown
table and writes ``bench/results/mcu.json``.

Run: ``python bench/mcu.py``
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from romanesco._atomic import write_bytes_atomic
from romanesco.exporters import export
from romanesco.tree import Leaf, Node, Split, TreeDocument

RESULTS = Path(__file__).parent / "results" / "mcu.json"
VARIANTS = [
    ("double", "fp"),
    ("double", "bits"),
    ("float", "fp"),
    ("float", "bits"),
    ("fixed:Q16.16", "fp"),
]
TARGETS = {
    "cortex-m0": ("arm-none-eabi-gcc", ["-mcpu=cortex-m0", "-mthumb"], "arm-none-eabi-"),
    "avr": ("avr-gcc", ["-mmcu=atmega328p"], "avr-"),
}
FLAGS = ["-std=c99", "-Os", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-Wconversion"]


def split_tree(splits: int, n_features: int, seed: int) -> TreeDocument:
    """A seeded tree of exactly ``splits`` splits, every leaf reachable, actions in [-1, 1].

    Each threshold is drawn inside the interval the enclosing splits leave
    its feature (within [-2, 2]), so no split is decided by another and the
    compiler cannot drop any.
    """
    generator = np.random.default_rng(seed)

    def build(count: int, bounds: tuple[tuple[float, float], ...]) -> Node:
        if count == 0:
            return Leaf(float(np.round(generator.uniform(-1.0, 1.0), 3)))
        left = int(generator.integers(0, count))
        feature = int(generator.integers(n_features))
        low, high = bounds[feature]
        threshold = float(generator.uniform(low, high))
        below = (*bounds[:feature], (low, threshold), *bounds[feature + 1 :])
        above = (*bounds[:feature], (threshold, high), *bounds[feature + 1 :])
        return Split(feature, threshold, build(left, below), build(count - 1 - left, above))

    root = build(splits, ((-2.0, 2.0),) * n_features)
    return TreeDocument(root, tuple(f"x{index}" for index in range(n_features)))


def measure(document: TreeDocument, c_type: str, compare: str, target: str) -> dict[str, object]:
    compiler, machine, prefix = TARGETS[target]
    scalar = {"double": "double", "float": "float"}.get(c_type, "int32_t")
    with tempfile.TemporaryDirectory(prefix="romanesco-mcu-") as folder:
        directory = Path(folder)
        (directory / "policy.h").write_text(
            str(export(document, "c", c_type=c_type, c_compare=compare))
        )
        (directory / "call.c").write_text(
            '#include <stdint.h>\n#include "policy.h"\n'
            f"{scalar} call(const {scalar} *obs);\n"
            f"{scalar} call(const {scalar} *obs) {{ return policy(obs); }}\n"
        )
        result = subprocess.run(
            [compiler, *machine, *FLAGS, "-c", "call.c", "-o", "call.o"],
            cwd=directory,
            capture_output=True,
            text=True,
        )
        if result.returncode != 0:
            refused = [line for line in result.stderr.splitlines() if "#error" in line]
            return {"built": False, "error": (refused or result.stderr.splitlines())[0].strip()}
        size = subprocess.run(
            [f"{prefix}size", "-A", "call.o"], cwd=directory, capture_output=True, text=True
        ).stdout
        text = sum(int(line.split()[1]) for line in size.splitlines() if line.startswith(".text"))
        undefined = subprocess.run(
            [f"{prefix}nm", "-u", "call.o"], cwd=directory, capture_output=True, text=True
        ).stdout.split()
        symbols = sorted(word for word in undefined if word not in ("U", "w"))
        return {"built": True, "text_bytes": text, "undefined": symbols}


def main() -> None:
    missing = [tool for tool, _, _ in TARGETS.values() if shutil.which(tool) is None]
    if missing:
        raise SystemExit(f"bench/mcu.py needs {', '.join(missing)} (see .ci/run)")
    trees = {"5 splits": split_tree(5, 3, seed=5), "45 splits": split_tree(45, 4, seed=45)}
    rows = []
    for tree_name, document in trees.items():
        for c_type, compare in VARIANTS:
            for target in TARGETS:
                record = measure(document, c_type, compare, target)
                rows.append(
                    {"tree": tree_name, "c_type": c_type, "c_compare": compare, "target": target}
                    | record
                )
    versions = {
        tool: subprocess.run(
            [tool, "--version"], capture_output=True, text=True
        ).stdout.splitlines()[0]
        for tool, _, _ in TARGETS.values()
    }
    payload = {"flags": FLAGS, "compilers": versions, "rows": rows}
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    write_bytes_atomic(RESULTS, (json.dumps(payload, indent=2) + "\n").encode())
    print("| tree | variant | Cortex-M0 .text | Cortex-M0 undefined | AVR .text | AVR undefined |")
    print("|---|---|---:|---|---:|---|")
    for tree_name in trees:
        for c_type, compare in VARIANTS:
            cells = []
            for target in TARGETS:
                (row,) = [
                    row
                    for row in rows
                    if row["tree"] == tree_name
                    and row["c_type"] == c_type
                    and row["c_compare"] == compare
                    and row["target"] == target
                ]
                if row["built"]:
                    cells += [str(row["text_bytes"]), ", ".join(row["undefined"]) or "none"]  # type: ignore[arg-type]
                else:
                    cells += ["#error", "—"]
            label = c_type + (", bits" if compare == "bits" else "")
            print(f"| {tree_name} | {label} | " + " | ".join(cells) + " |")
    print(f"\nwritten to {RESULTS}; load {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
