"""The action sets the td3 and critic discretisers build from the shipped teachers.

For each faithful environment: the paper's td3 sets (``td3``, defaults) and
the critic's ``critic:k=K`` choice, with the seconds each took to build
(teacher loading and rollouts included, no search). Writes
``bench/results/teacher_action_sets.json``.

Run: ``python bench/teacher_action_sets.py [--k K]``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

from romanesco._atomic import write_text_atomic
from romanesco.discretise import CriticActions, TD3Sets, resolve_discretiser
from romanesco.envs import make
from romanesco.teacher import SHIPPED

RESULTS = Path(__file__).parent / "results" / "teacher_action_sets.json"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--k", type=int, default=5)
    args = parser.parse_args()
    figures: dict[str, Any] = {}
    for env_id in SHIPPED:
        env = make(env_id)
        td3 = resolve_discretiser("td3")
        critic = resolve_discretiser(f"critic:k={args.k}")
        assert isinstance(td3, TD3Sets) and isinstance(critic, CriticActions)
        started = time.perf_counter()
        sets = td3.action_sets(env)
        td3_seconds = time.perf_counter() - started
        started = time.perf_counter()
        chosen = critic.choose(env)
        critic_seconds = time.perf_counter() - started
        figures[env_id] = {
            "td3": {
                "spec": td3.spec,
                "pool": sets["pool"],
                "sets": [entry["actions"] for entry in sets["sets"]],
                "tries": [entry["tries"] for entry in sets["sets"]],
                "seconds": round(td3_seconds, 2),
            },
            "critic": {
                "spec": critic.spec,
                "chosen": chosen["chosen"],
                "objective": chosen["objective"],
                "states_used": chosen["states_used"],
                "solver": chosen["solver"],
                "seconds": round(critic_seconds, 2),
            },
        }
        print(env_id, json.dumps(figures[env_id]), flush=True)
    note = "2 cores shared with other jobs while measured"
    write_text_atomic(RESULTS, json.dumps({"note": note, "envs": figures}, indent=2) + "\n")


if __name__ == "__main__":
    main()
