"""Start-up as a user meets it: fresh processes, wall-time medians.

Times ``python -c "import romanesco"``, ``romanesco --help``, ``romanesco
envs`` and ``romanesco synth --no-verify`` for mcc with 4 actions (kernel
cache warm: one untimed run first), each ``--repeat`` times (default 5), and
prints and writes to ``bench/results/start_up.json`` every wall time, the
median and the 1-minute load average before and after.

Run: ``python bench/start_up.py [--repeat N]``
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

from romanesco._atomic import write_text_atomic
from romanesco.experiments import machine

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


def wall(command: list[str]) -> float:
    start = time.perf_counter()
    subprocess.run(command, check=True, capture_output=True)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    rows = {}
    with tempfile.TemporaryDirectory() as scratch:
        for name, command in commands(Path(scratch) / "out").items():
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
