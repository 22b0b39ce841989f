"""Experiment 2 on broccoli/cpc: trees rolled out per action set against the paper's Table 1.

Runs ``romanesco experiment exp2 --env broccoli/cpc`` in this process (the
paper's setting: 9 actions per set, horizon 9999, start (-0.05, 0.05, 0.05,
0.05)) and prints, per set, the trees rolled out, environment steps and
seconds beside the trees the paper reports considering, with the 1-minute
load average before and after each set. Writes
``bench/results/exp2_cpc.json``.

Run: ``python bench/exp2_cpc.py``.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from romanesco._atomic import write_text_atomic
from romanesco.experiments import machine, run_experiment
from romanesco.experiments._report import Hooks

RESULTS = Path(__file__).parent / "results" / "exp2_cpc.json"
# The paper's Table 1, Cart Pole Continuous: trees considered per discretisation.
PAPER_TREES = {"uniform": 3.07e6, "geo-progression": 10.08e6, "geo-recession": 3.79e6}


def main() -> None:
    loads: list[float] = []  # as each set's search begins
    hooks = Hooks(stage=lambda _: loads.append(round(os.getloadavg()[0], 2)))
    report = run_experiment("exp2", envs=("broccoli/cpc",), hooks=hooks)
    rows: list[dict[str, Any]] = []
    for n, row in enumerate(report.rows):
        name = row["discretisation"]
        figures = {
            "discretisation": name,
            "actions": row["actions"],
            "score": row["score"],
            "trees_considered": row["trees_considered"],
            "paper_trees": PAPER_TREES[name],
            "share_of_paper": round(row["trees_considered"] / PAPER_TREES[name], 6),
            "rollouts": row["rollouts"],
            "env_steps": row["env_steps"],
            "seconds": row["seconds"],
            "load_average_before": loads[n],
        }
        rows.append(figures)
        print(
            f"{name:<16} score {row['score']!r:<10} {row['trees_considered']:>10,} trees "
            f"(paper {PAPER_TREES[name]:,.0f}) {row['env_steps']:>12,} steps "
            f"{row['seconds']:>8.2f} s  load {loads[n]}",
            flush=True,
        )
    document = {
        "machine": machine(),
        "load_average_after": round(os.getloadavg()[0], 2),
        "sets": rows,
    }
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    write_text_atomic(RESULTS, json.dumps(document, indent=2) + "\n")
    print(f"wrote {RESULTS}")


if __name__ == "__main__":
    main()
