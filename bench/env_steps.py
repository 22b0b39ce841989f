"""Environment step throughput: compiled kernels against the plain source.

Prints steps per second for each built-in environment and writes them to
``bench/results/env_steps.json`` with a description of the machine.

Run: ``python bench/env_steps.py [--batch N] [--steps K]``
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import numpy as np

from romanesco.envs import ENVIRONMENTS, make

RESULTS = Path(__file__).parent / "results" / "env_steps.json"


def machine() -> dict[str, object]:
    return {
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "cpus": os.cpu_count(),
        "python": platform.python_version(),
        "numpy": np.__version__,
    }


def steps_per_second(env_id: str, *, compiled: bool, batch: int, steps: int) -> float:
    env = make(env_id, compiled=compiled)
    states = np.array([env.reset_state(seed) for seed in range(batch)])
    rng = np.random.default_rng(0)
    actions = rng.uniform(env.spec.action_low, env.spec.action_high, size=(steps, batch))
    env.step(states, actions[0])  # compile outside the timing
    start = time.perf_counter()
    for row in actions:
        states = env.step(states, row).states
    return batch * steps / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batch", type=int, default=1000)
    parser.add_argument("--steps", type=int, default=200)
    args = parser.parse_args()
    rows = []
    for env_id in ENVIRONMENTS:
        fast = steps_per_second(env_id, compiled=True, batch=args.batch, steps=args.steps)
        slow = steps_per_second(
            env_id, compiled=False, batch=args.batch, steps=max(1, args.steps // 50)
        )
        rows.append(
            {
                "env": env_id,
                "compiled_steps_per_second": round(fast),
                "plain_steps_per_second": round(slow),
                "speedup": round(fast / slow, 1),
            }
        )
        print(
            f"{env_id:<26} compiled {fast:>14,.0f}/s  plain {slow:>10,.0f}/s  x{fast / slow:,.0f}"
        )
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    document = {"machine": machine(), "batch": args.batch, "steps": args.steps, "results": rows}
    RESULTS.write_text(json.dumps(document, indent=2) + "\n")
    print(f"wrote {RESULTS}")


if __name__ == "__main__":
    main()
