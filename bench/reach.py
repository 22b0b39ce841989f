"""Regenerate ``bench/results/reach/``: ``verify reach`` on ``romanesco synth``'s default tree.

The tree is the one ``romanesco synth`` finds with its defaults
(``MountainCarContinuous-v0``, depth 2, initial states ``gym-seeds:0-9``);
the initial box is gymnasium's whole start distribution, position in
[-0.6, -0.4] with velocity 0, and the property is reaching the goal within
the environment's 999 actions. Prints the proved share and the run times
and writes them to ``figures.json`` beside the report.

    python bench/reach.py [--budget SECONDS]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from romanesco import synthesise
from romanesco._atomic import write_text_atomic
from romanesco.tree import TreeDocument, write_tree
from romanesco.verify.reach import check_reach
from romanesco.verify.reach_report import write_reach

OUT = Path(__file__).parent / "results" / "reach"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--budget", type=float, default=150.0, help="seconds (150)")
    args = parser.parse_args()
    started = time.monotonic()
    result = synthesise("MountainCarContinuous-v0")
    synth_seconds = time.monotonic() - started
    document = result.tree
    assert isinstance(document, TreeDocument)
    OUT.mkdir(parents=True, exist_ok=True)
    write_tree(document, OUT / "tree.json")
    report = check_reach(
        document,
        "MountainCarContinuous-v0",
        (-0.6, 0.0),
        (-0.4, 0.0),
        goal=True,
        budget=args.budget,
    )
    write_reach(report, OUT)
    figures = {
        "synth_seconds": round(synth_seconds, 1),
        "reach_seconds": round(report.seconds, 1),
        "budget_seconds": args.budget,
        "proved_fraction": report.proved_fraction,
        "boxes": len(report.boxes),
    }
    write_text_atomic(OUT / "figures.json", json.dumps(figures, indent=1) + "\n")
    print(report.text(), end="")
    print(json.dumps(figures))


if __name__ == "__main__":
    main()
