"""One configuration of the thesis suite, ours and the Rust binary's, interleaved run by run.

A single pair of runs on a shared host says little when both take half a
second: the host's noise is as large as the difference. So this runs
``romanesco synth --no-verify`` (a fresh process, the kernel cache warm) and
the paper's Rust binary alternately, ``--runs`` times each, and prints the
minimum, median and maximum wall time of each with the load around them.
Every run of ours must find the in-process search's score; every Rust run
must exit 0. Writes ``bench/results/head_to_head.json`` (one entry per
configuration, replaced by the next run of it).

The script imports ``bench/thesis_suite.py`` (its configurations and
commands), which Python finds beside it when the script is run.

Run: ``python bench/head_to_head.py --rust PATH [--config NAME] [--runs N]``
(default: cart-pole with 5 actions from rest, 25 runs each).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import tempfile
from pathlib import Path
from typing import Any

import romanesco
from romanesco._atomic import write_text_atomic
from romanesco.experiments import machine
from thesis_suite import CONFIGURATIONS, rust_arguments, synth_command, timed

RESULTS = Path(__file__).parent / "results" / "head_to_head.json"


def summary(seconds: list[float]) -> dict[str, float]:
    return {
        "min": min(seconds),
        "median": statistics.median(seconds),
        "max": max(seconds),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    with_rust = [name for name, row in CONFIGURATIONS.items() if row[3] is not None]
    parser.add_argument("--config", choices=with_rust, default="cpc-uniform-5-rest")
    parser.add_argument("--runs", type=int, default=25, help="runs of each (25)")
    parser.add_argument("--rust", default=os.environ.get("BROCCOLI_RUST"))
    args = parser.parse_args()
    if args.rust is None or not os.access(args.rust, os.X_OK):
        parser.error(f"--rust must name an executable file, got {args.rust!r}")
    if args.runs < 1:
        parser.error(f"--runs must be >= 1, got {args.runs}")
    setting, actions, _, rust = CONFIGURATIONS[args.config]
    assert rust is not None
    search = romanesco.synthesise(setting.env, actions=actions, **setting.search_arguments())
    expected = search.score
    with tempfile.TemporaryDirectory() as scratch:
        out = Path(scratch) / "out"
        ours_command = synth_command(setting, actions, out, "--no-verify")
        rust_command = [args.rust, *rust_arguments(rust, setting, actions)]
        # The Rust binary writes the best tree's rollouts into ./actions/.
        (Path(scratch) / "actions").mkdir()
        # One run of each first, not counted: the files are in the page cache for all.
        for command in (ours_command, rust_command):
            timed(command, cwd=Path(scratch))
        times: dict[str, list[float]] = {"romanesco": [], "rust": []}
        loads: list[float] = []
        for _ in range(args.runs):
            for name, command in (("romanesco", ours_command), ("rust", rust_command)):
                # A run that fails stops the benchmark (thesis_suite.timed).
                figures = timed(command, cwd=Path(scratch))
                times[name].append(figures["seconds"])
                loads += figures["load_average"]
            score = json.loads((out / "result.json").read_text())["score"]
            assert score == expected, (score, expected)
    row: dict[str, Any] = {
        "runs": args.runs,
        "load_average": [min(loads), max(loads)],
        "romanesco_command": ours_command[1:],
        "rust_command": rust_command[1:],
        "score": expected,
    }
    for name, seconds in times.items():
        row[name] = summary(seconds)
        row[f"{name}_seconds"] = seconds
    row["median_ratio"] = row["rust"]["median"] / row["romanesco"]["median"]
    row["faster_runs"] = sum(
        1 for a, b in zip(times["romanesco"], times["rust"], strict=True) if a < b
    )
    for name in times:
        figures = row[name]
        print(
            f"{args.config} {name:9s} min {figures['min']:.3f} s  median {figures['median']:.3f} s"
            f"  max {figures['max']:.3f} s"
        )
    print(
        f"median ratio {row['median_ratio']:.2f}; ours faster in {row['faster_runs']} of "
        f"{args.runs} pairs; 1-minute load {row['load_average'][0]:.2f} to "
        f"{row['load_average'][1]:.2f}"
    )
    recorded: dict[str, Any] = {}
    if RESULTS.exists():
        recorded = json.loads(RESULTS.read_text()).get("configurations", {})
    recorded[args.config] = row
    document = {
        "machine": machine(),
        "romanesco": romanesco.__version__,
        "configurations": recorded,
    }
    write_text_atomic(RESULTS, json.dumps(document, indent=1) + "\n")
    print(f"wrote {RESULTS}")


if __name__ == "__main__":
    main()
