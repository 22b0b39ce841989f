"""The optimal trees over the td3 sets and the critic's actions, beside uniform sets.

For each faithful environment, ``romanesco.synthesise`` with ``td3``,
``critic:k=K`` and ``uniform:K`` at one depth (default 1, all splits), the
grid ``count:9`` and the environment's default initial states and horizon
(``romanesco synth``'s defaults otherwise). Prints and writes each score and
search time to ``bench/results/teacher_trees.json``.

Run: ``python bench/teacher_trees.py [--depth D] [--k K]``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import romanesco
from romanesco._atomic import write_text_atomic
from romanesco.teacher import SHIPPED

RESULTS = Path(__file__).parent / "results" / "teacher_trees.json"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--depth", type=int, default=1)
    parser.add_argument("--k", type=int, default=5)
    args = parser.parse_args()
    figures: dict[str, Any] = {}
    for env_id in SHIPPED:
        row: dict[str, Any] = {}
        for spec in ("td3", f"critic:k={args.k}", f"uniform:{args.k}"):
            started = time.perf_counter()
            result = romanesco.synthesise(env_id, depth=args.depth, actions=spec, grid="count:9")
            seconds = time.perf_counter() - started
            entry: dict[str, Any] = {
                "score": result.score,
                "goal": result.goal,
                "actions": list(result.config.actions.values),
                "seconds": round(seconds, 1),
            }
            if spec == "td3" and result.discretiser is not None:
                entry["set_scores"] = [s["score"] for s in result.discretiser["sets"]]
            row[spec] = entry
            print(env_id, spec, json.dumps(entry), flush=True)
        figures[env_id] = row
    note = (
        f"depth {args.depth}, grid count:9, default initial states and horizon; "
        "seconds include teacher loading and rollouts; 2 cores shared with other jobs"
    )
    write_text_atomic(RESULTS, json.dumps({"note": note, "envs": figures}, indent=2) + "\n")


if __name__ == "__main__":
    main()
