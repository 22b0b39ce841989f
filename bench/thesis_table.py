"""Print the README's speed table from ``bench/results/thesis_suite.json``.

Run: ``python bench/thesis_table.py`` after ``python bench/thesis_suite.py``;
paste its output into the README's Speed section. Estimated naive times
(the whole space at the naive rate measured on its first trees) are marked
with a tilde.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

RESULTS = Path(__file__).parent / "results" / "thesis_suite.json"


def row(name: str, data: dict[str, Any]) -> str:
    pruned = data["pruned"]
    seconds = f"{pruned['seconds']:.2f} s" + ("" if pruned["finished"] else " (stopped)")
    rust = data.get("rust_seconds")
    versus_rust = "-" if rust is None else f"{rust:g} s (x{data['speedup_vs_rust']:g})"
    if "speedup_vs_naive" not in data:
        naive = "-"
    elif "naive_seconds" in data:
        naive = f"{data['naive_seconds']:,.0f} s (x{data['speedup_vs_naive']:,.0f})"
    elif "naive_seconds_estimated" in data:
        naive = f"~{data['naive_seconds_estimated']:,.0f} s (x{data['speedup_vs_naive']:,.0f})"
    else:
        naive = "-"
    return (
        f"| {name} | {pruned['score']!r} | {pruned['trees_considered']:,} of "
        f"{data['space_trees']:,} | {seconds} | {pruned['trees_per_second']:,} | "
        f"{pruned['peak_rss_mib']:.0f} MiB | {versus_rust} | {naive} |"
    )


def main() -> None:
    document = json.loads(RESULTS.read_text())
    print(
        "| configuration | score | trees rolled out (of the space) | pruned | trees/s "
        "| peak memory | Rust | naive |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for name, data in document["configurations"].items():
        print(row(name, data))


if __name__ == "__main__":
    main()
