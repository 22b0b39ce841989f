"""The paper's depth-2 configurations (up to 3 predicates), pruned and naive.

Prints score, trees considered, rollouts, environment steps and seconds for
each configuration and writes them, with a description of the machine, to
``bench/results/thesis_suite.json``. The naive runs roll out every tree in
the same compiled kernel with pruning off (the paper's naive search).

Run: ``python bench/thesis_suite.py [--only NAME ...] [--skip-naive] [--workers N]``;
with ``--only`` the other configurations keep their recorded figures, and with
``--skip-naive`` so do the naive runs. ``--workers`` shards the searches (default 1:
this process alone, as the recorded figures; the worker processes start and compile
their kernels inside the timed run).

Peak memory per run: ``peak_rss_mib`` is the largest sum of the resident sets of
this process and its descendants (the worker processes), sampled every 50 ms
during the run; ``maxrss_self_mib`` and ``maxrss_children_mib`` are
``getrusage``'s high-water marks so far (this process; its largest reaped child).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import threading
import time
from pathlib import Path
from typing import Any

import romanesco
from romanesco._atomic import write_text_atomic
from romanesco.experiments import PAPER, Setting, machine

RESULTS = Path(__file__).parent / "results" / "thesis_suite.json"

MCC = PAPER["broccoli/mcc"]
PENC = PAPER["broccoli/penc"]
# In Search of Trees' cart-pole runs 100000 iterations (the paper's Table 1: 10000).
CPC = PAPER["broccoli/cpc"].replace(horizon=99999)

# name -> (settings, actions, run naive too, the paper's Rust seconds on a machine like this)
CONFIGURATIONS: dict[str, tuple[Setting, str, bool, float | None]] = {
    "mcc-uniform-4": (MCC, "uniform:4", True, 2.4),
    "mcc-uniform-5": (MCC, "uniform:5", True, 7.4),
    "mcc-uniform-8": (MCC, "uniform:8", False, None),
    "mcc-uniform-9": (MCC, "uniform:9", False, 86.0),
    "penc-uniform-4": (PENC, "uniform:4", False, 111.0),
    "penc-uniform-5": (PENC, "uniform:5", False, None),
    "cpc-uniform-5": (CPC, "uniform:5", False, None),
}


class TreeMemory:
    """The peak resident set of this process and its descendants, sampled in a thread."""

    def __init__(self, every: float = 0.05) -> None:
        self.every = every
        self.peak = 0
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._sample, daemon=True)

    def __enter__(self) -> TreeMemory:
        self.thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop.set()
        self.thread.join()

    def _sample(self) -> None:
        while True:
            self.peak = max(self.peak, tree_rss(os.getpid()))
            if self.stop.wait(self.every):
                return


def tree_rss(root: int) -> int:
    """Resident bytes of process ``root`` and all its descendants (Linux /proc)."""
    parents: dict[int, int] = {}
    rss: dict[int, int] = {}
    page = os.sysconf("SC_PAGE_SIZE")
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            resident = int((entry / "statm").read_text().split()[1])
        except (OSError, IndexError, ValueError):
            continue
        parents[int(entry.name)] = int(fields[1])
        rss[int(entry.name)] = resident * page
    total = 0
    for pid in rss:
        walk = pid
        while walk not in (root, 0, 1) and walk in parents:
            walk = parents[walk]
        if walk == root:
            total += rss[pid]
    return total


def run(setting: Setting, actions: str, prune: bool, workers: int) -> dict[str, Any]:
    start = time.perf_counter()
    with TreeMemory() as memory:
        result = romanesco.synthesise(
            setting.env, actions=actions, prune=prune, workers=workers,
            **setting.search_arguments(),
        )  # fmt: skip
    wall = time.perf_counter() - start
    stats = result.stats
    return {
        "score": result.score,
        "goal": result.goal,
        "tree": result.tree.to_json(),
        "trees_considered": stats.trees_considered,
        "rollouts": stats.rollouts,
        "env_steps": stats.env_steps,
        "seconds": round(stats.seconds, 3),
        "wall_seconds": round(wall, 3),
        "trees_per_second": round(stats.trees_considered / stats.seconds),
        "workers": workers,
        "peak_rss_mib": round(memory.peak / 2**20, 1),
        "maxrss_self_mib": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1),
        "maxrss_children_mib": round(
            resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024, 1
        ),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", nargs="*", choices=list(CONFIGURATIONS), default=None)
    parser.add_argument("--skip-naive", action="store_true")
    parser.add_argument("--workers", type=int, default=1, help="processes per search (1)")
    args = parser.parse_args()
    # Compile the kernels before timing anything.
    for setting in (MCC, PENC, CPC):
        romanesco.synthesise(setting.env, depth=1, actions="uniform:2", grid="count:1",
                             horizon=5, initial_states=setting.initial_states)  # fmt: skip
    previous = json.loads(RESULTS.read_text()) if RESULTS.exists() else {}
    rows = previous.get("configurations", {}) if args.only else {}
    for name, (setting, actions, naive, rust) in CONFIGURATIONS.items():
        if args.only and name not in args.only:
            continue
        row: dict[str, Any] = {
            "env": setting.env, "actions": actions, "grid": setting.grid,
            "horizon": setting.horizon, "initial_states": setting.initial_states,
            "rust_seconds": rust, "pruned": run(setting, actions, True, args.workers),
        }  # fmt: skip
        pruned = row["pruned"]
        if rust is not None:
            row["speedup_vs_rust"] = round(rust / pruned["seconds"], 2)
        line = (
            f"{name:<15} score {pruned['score']!r:<20} {pruned['trees_considered']:>11,} trees "
            f"{pruned['env_steps']:>15,} steps {pruned['seconds']:>9.2f} s "
            f"{pruned['peak_rss_mib']:>7.1f} MiB"
        )
        if rust is not None:
            line += f"  (Rust {rust} s: x{row['speedup_vs_rust']})"
        print(line, flush=True)
        if naive and args.skip_naive and "naive" in rows.get(name, {}):
            # Keep the naive run recorded before, and its speed-up against this run.
            row["naive"] = rows[name]["naive"]
            row["speedup_vs_naive"] = round(row["naive"]["seconds"] / pruned["seconds"], 2)
        elif naive and not args.skip_naive:
            row["naive"] = run(setting, actions, False, args.workers)
            assert row["naive"]["score"] == pruned["score"]
            assert row["naive"]["tree"] == pruned["tree"]
            row["speedup_vs_naive"] = round(row["naive"]["seconds"] / pruned["seconds"], 2)
            print(
                f"{'':<15} naive {row['naive']['trees_considered']:>11,} trees "
                f"{row['naive']['seconds']:>9.2f} s: pruning x{row['speedup_vs_naive']}",
                flush=True,
            )
        rows[name] = row
    document = {"machine": machine(), "configurations": rows}
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    write_text_atomic(RESULTS, json.dumps(document, indent=2) + "\n")
    print(f"wrote {RESULTS}")


if __name__ == "__main__":
    main()
