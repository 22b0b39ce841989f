"""Retrain the shipped TD3 teachers, one per faithful environment, reproducibly.

Trains stable-baselines3 TD3 with :data:`romanesco.teacher.HYPERPARAMETERS`
(seed 0, one torch thread) on each environment, writes the weights and their
record to ``src/romanesco/teacher/models/`` and the figures (training
seconds, returns from ``gym-seeds:0-9``, file size) with a description of the
machine to ``bench/results/teachers.json``.

Run: ``python bench/train_teachers.py [--only ENV ...] [--seed S]``; with
``--only`` the other environments keep their recorded figures.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
from pathlib import Path
from typing import Any

import romanesco
from romanesco._atomic import write_text_atomic
from romanesco.teacher import SHIPPED, train_teacher
from romanesco.teacher._deps import require

MODELS = Path(__file__).parent.parent / "src" / "romanesco" / "teacher" / "models"
RESULTS = Path(__file__).parent / "results" / "teachers.json"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--only", nargs="+", choices=SHIPPED, default=list(SHIPPED))
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    # One thread: the same arithmetic on every machine, and fair on a shared one.
    require("torch").set_num_threads(1)
    figures: dict[str, Any] = {}
    for env_id in args.only:
        teacher = train_teacher(env_id, seed=args.seed)
        weights, _ = teacher.save(MODELS / (env_id.replace("/", "-") + ".pt"))
        evaluation = teacher.metadata["evaluation"]
        figures[env_id] = {
            "timesteps": teacher.metadata["timesteps"],
            "seed": args.seed,
            "training_seconds": round(teacher.metadata["training_seconds"], 1),
            "mean_return": evaluation["mean_return"],
            "min_return": evaluation["min_return"],
            "reached_goal": sum(evaluation["reached_goal"]),
            "bytes": weights.stat().st_size,
        }
        print(env_id, json.dumps(figures[env_id]), flush=True)
    # Read the record only now: another run may have finished meanwhile.
    recorded: dict[str, Any] = json.loads(RESULTS.read_text()) if RESULTS.exists() else {}
    figures = {**recorded.get("teachers", {}), **figures}
    machine = {
        "python": platform.python_version(),
        "platform": platform.platform(),
        "cpus": os.cpu_count(),
        "romanesco": romanesco.__version__,
        "note": "2 cores shared with other jobs while measured; torch set to one thread",
    }
    write_text_atomic(
        RESULTS, json.dumps({"machine": machine, "teachers": figures}, indent=2) + "\n"
    )


if __name__ == "__main__":
    main()
