"""The speed table of ``bench/results/thesis_suite.json``.

Run: ``python bench/thesis_table.py`` after ``python bench/thesis_suite.py``
to print it; the manual's Speed page renders the same cells
(:func:`cells`) at build time (``docs/hooks/figures.py``). "search" is the
in-process search time, "synth" the wall time of a fresh ``romanesco synth
--no-verify`` process with the kernel cache warm and "empty cache" the same
command's first run on a machine (compiling its kernels); "Rust" is the
paper's Rust binary's wall time measured in the same run, and the ratio
compares the two end-to-end times. Estimated naive times (the whole space
at the naive rate measured on its first trees) are marked with a tilde.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

RESULTS = Path(__file__).parent / "results" / "thesis_suite.json"


def _seconds(value: float | None) -> str:
    return "-" if value is None else f"{value:.2f} s"


#: The table's columns.
HEADER = (
    "configuration", "score", "trees rolled out (of the space)", "search",
    "synth (end to end)", "empty cache", "Rust (end to end)", "peak memory", "naive",
)  # fmt: skip


def cells(name: str, data: dict[str, Any]) -> list[str]:
    """One configuration's row of the table, a cell per column of :data:`HEADER`."""
    pruned = data["pruned"]
    search = f"{pruned['seconds']:.2f} s" + ("" if pruned["finished"] else " (stopped)")
    synth = _seconds(data.get("synth_no_verify_seconds"))
    if "synth_workers_2_seconds" in data:
        synth += f" ({data['synth_workers_2_seconds']:.2f} s on 2 workers)"
    rust = data.get("rust_seconds")
    versus_rust = "-" if rust is None else f"{rust:.2f} s"
    if "rust_stopped_after_seconds" in data:
        versus_rust = f"> {data['rust_stopped_after_seconds']:.0f} s (stopped)"
    if "speedup_vs_rust" in data:
        versus_rust += f" (x{data['speedup_vs_rust']:g})"
    if "speedup_vs_naive" not in data:
        naive = "-"
    elif "naive_seconds" in data:
        naive = f"{data['naive_seconds']:,.0f} s (x{data['speedup_vs_naive']:,.0f})"
    elif "naive_seconds_estimated" in data:
        naive = f"~{data['naive_seconds_estimated']:,.0f} s (x{data['speedup_vs_naive']:,.0f})"
    else:
        naive = "-"
    return [
        name, repr(pruned["score"]), f"{pruned['trees_considered']:,} of {data['space_trees']:,}",
        search, synth, _seconds(data.get("cold_seconds")), versus_rust,
        f"{pruned['peak_rss_mib']:.0f} MiB", naive,
    ]  # fmt: skip


def main() -> None:
    document = json.loads(RESULTS.read_text())
    print("| " + " | ".join(HEADER) + " |")
    print("|" + "---|" * len(HEADER))
    for name, data in document["configurations"].items():
        print("| " + " | ".join(cells(name, data)) + " |")
    totals = [
        (data["synth_no_verify_seconds"], data["rust_seconds"])
        for data in document["configurations"].values()
        if "rust_seconds" in data and "synth_no_verify_seconds" in data
    ]
    if totals:
        ours, theirs = (sum(column) for column in zip(*totals, strict=True))
        print(
            f"\nEnd to end over the {len(totals)} configurations run by both: "
            f"romanesco {ours:.1f} s, Rust {theirs:.1f} s (x{theirs / ours:.1f})."
        )


if __name__ == "__main__":
    main()
