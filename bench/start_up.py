"""Start-up as a user meets it: fresh processes, wall-time medians.

Times ``python -c "import romanesco"``, ``romanesco --help``, ``romanesco
envs`` and ``romanesco synth --no-verify`` for mcc with 4 actions (kernel
cache warm: one untimed run first), each ``--repeat`` times (default 5), and
prints and writes to ``bench/results/start_up.json`` every wall time, the
median and the 1-minute load average before and after.

With ``--paper`` it also times, for each of the paper's configurations,
the warm ``romanesco synth --no-verify --workers 1`` process beside the same
search in this process (``romanesco.synthesise``, kernel loaded, median of
3), and records the difference: what a fresh process adds.

Run: ``python bench/start_up.py [--repeat N] [--paper]``
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import romanesco
from romanesco._atomic import write_text_atomic
from romanesco.experiments import Setting, machine

sys.path.insert(0, str(Path(__file__).parent))
from thesis_suite import CONFIGURATIONS, synth_command  # a sibling script

# The configurations of the paper's table that the Rust code runs too.
PAPER_CONFIGURATIONS = (
    "mcc-uniform-4", "mcc-uniform-5", "mcc-uniform-9", "penc-uniform-4", "cpc-uniform-5",
    "cpc-uniform-5-rest",
)  # fmt: skip

RESULTS = Path(__file__).parent / "results" / "start_up.json"
ROMANESCO = [sys.executable, "-m", "romanesco"]


def commands(out: Path) -> dict[str, list[str]]:
    return {
        "import romanesco": [sys.executable, "-c", "import romanesco"],
        "romanesco --help": [*ROMANESCO, "--help"],
        "romanesco envs": [*ROMANESCO, "envs"],
        "romanesco synth --no-verify (mcc, 4 actions)": [
            *ROMANESCO, "synth", "--env", "broccoli/mcc", "--actions", "uniform:4",
            "--no-verify", "--quiet", "--workers", "1", "--out", str(out),
        ],
    }  # fmt: skip


def paper_commands(out: Path) -> dict[str, tuple[Setting, str, list[str]]]:
    """The paper's configurations: (setting, actions, the synth command)."""
    found = {}
    for name in PAPER_CONFIGURATIONS:
        setting, actions, _, _ = CONFIGURATIONS[name]
        command = synth_command(setting, actions, out, "--no-verify", "--workers", "1")
        found[name] = (setting, actions, command)
    return found


def in_process(setting: Setting, actions: str, repeat: int = 3) -> float:
    """The median search seconds of the configuration in this process (its kernel loaded)."""
    seconds = []
    for _ in range(repeat + 1):
        result = romanesco.synthesise(
            setting.env, actions=actions, workers=1, **setting.search_arguments()
        )
        seconds.append(result.stats.seconds)
    return statistics.median(seconds[1:])


def wall(command: list[str]) -> float:
    start = time.perf_counter()
    subprocess.run(command, check=True, capture_output=True)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--paper", action="store_true")
    args = parser.parse_args()
    rows: dict[str, dict[str, object]] = {}
    with tempfile.TemporaryDirectory() as scratch:
        out = Path(scratch) / "out"
        if args.paper:
            for name, (setting, actions, command) in paper_commands(out).items():
                search = in_process(setting, actions)
                wall(command)
                load_before = os.getloadavg()[0]
                times = [wall(command) for _ in range(args.repeat)]
                median = statistics.median(times)
                rows[f"synth --no-verify {name}"] = {
                    "median_seconds": round(median, 3),
                    "seconds": [round(t, 3) for t in times],
                    "in_process_search_seconds": round(search, 3),
                    "fresh_process_adds_seconds": round(median - search, 3),
                    "load_average": [round(load_before, 2), round(os.getloadavg()[0], 2)],
                }
                print(f"{name:<22} synth median {median:.3f} s, search {search:.3f} s in "
                      f"process: +{median - search:.3f} s (load {load_before:.2f})",
                      flush=True)  # fmt: skip
        for name, command in commands(out).items():
            wall(command)  # the kernel cache and the OS's file cache warm
            load_before = os.getloadavg()[0]
            times = [wall(command) for _ in range(args.repeat)]
            rows[name] = {
                "median_seconds": round(statistics.median(times), 3),
                "seconds": [round(t, 3) for t in times],
                "load_average": [round(load_before, 2), round(os.getloadavg()[0], 2)],
            }
            print(f"{name:<46} median {rows[name]['median_seconds']:.3f} s "
                  f"(load {load_before:.2f})", flush=True)  # fmt: skip
    write_text_atomic(RESULTS, json.dumps({"machine": machine(), "runs": rows}, indent=2) + "\n")
    print(f"wrote {RESULTS}")


if __name__ == "__main__":
    main()
