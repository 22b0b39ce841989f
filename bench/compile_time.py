"""Where a first run's compile goes: the kernels of one search, with an empty cache.

In a fresh process with an empty ``ROMANESCO_CACHE_DIR`` this compiles the
environment's module and then the search module (:mod:`romanesco._compiled`)
of one configuration, and records the CPU and wall seconds of each, with the
compile time of every function numba compiled for the search module (the
kernel's helpers and numba's own, nested as they are compiled: a caller's
time includes its callees'), then the seconds of the warm search itself in
the same process. Figures go to ``bench/results/compile_time.json`` with the
load average; a loaded host inflates CPU seconds less than wall seconds.

Run: ``python bench/compile_time.py [--env broccoli/mcc] [--actions uniform:9]
[--no-search]``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from romanesco._atomic import write_text_atomic

RESULTS = Path(__file__).parent / "results" / "compile_time.json"

# Runs in the fresh process: argv is env, actions, whether to search.
_MEASURE = """
import json, os, sys, time
from numba.core import event

class Compiles(event.Listener):
    def __init__(self):
        self.stack, self.rows = [], []
    def on_start(self, ev):
        self.stack.append(time.perf_counter())
    def on_end(self, ev):
        started = self.stack.pop()
        function = getattr(ev.data["dispatcher"], "py_func", None)
        name = getattr(function, "__qualname__", str(ev.data["dispatcher"]))
        self.rows.append({"depth": len(self.stack), "function": name,
                          "seconds": round(time.perf_counter() - started, 3)})

def clock():
    return time.perf_counter(), time.process_time()

def since(mark):
    wall, cpu = clock()
    return {"wall_seconds": round(wall - mark[0], 3), "cpu_seconds": round(cpu - mark[1], 3)}

from romanesco.experiments import PAPER
from romanesco.search import resolve_config, search_pruned
from romanesco.search._problem import Problem

setting = PAPER[sys.argv[1]]
env, config = resolve_config(setting.env, actions=sys.argv[2], **setting.search_arguments())
figures = {}
mark = clock()
env.kernels()
figures["env_module"] = since(mark)
compiles = Compiles()
event.register("numba:compile", compiles)
mark = clock()
Problem(env, config).compile()
figures["search_module"] = since(mark)
event.unregister("numba:compile", compiles)
figures["search_module"]["functions"] = compiles.rows[::-1]
if sys.argv[3] == "1":
    mark = clock()
    result = search_pruned(env, config, workers=1)
    figures["warm_search"] = since(mark)
    figures["warm_search"]["score"] = result.score
print(json.dumps(figures))
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="broccoli/mcc")
    parser.add_argument("--actions", default="uniform:9")
    parser.add_argument("--no-search", action="store_true")
    args = parser.parse_args()
    load_before = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as cache:
        environment = {**os.environ, "ROMANESCO_CACHE_DIR": cache}
        command = [sys.executable, "-c", _MEASURE, args.env, args.actions]
        done = subprocess.run(
            [*command, "0" if args.no_search else "1"],
            env=environment, capture_output=True, text=True, check=True,
        )  # fmt: skip
    figures = json.loads(done.stdout)
    document = {
        "env": args.env,
        "actions": args.actions,
        **figures,
        "load_average": [round(load_before, 2), round(os.getloadavg()[0], 2)],
    }
    for part in ("env_module", "search_module", "warm_search"):
        if part in figures:
            cpu, wall = figures[part]["cpu_seconds"], figures[part]["wall_seconds"]
            print(f"{part:14} {cpu:7.2f} s CPU {wall:7.2f} s wall")
    print(f"load average {document['load_average']}")
    write_text_atomic(RESULTS, json.dumps(document, indent=2) + "\n")


if __name__ == "__main__":
    main()
