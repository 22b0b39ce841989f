"""The test suite's wall time with the kernel cache empty, then warm.

Runs ``python -m pytest`` on the given test paths (default: the
environments' tests, the known optima and the lazy rules, which compile
every built-in environment's kernels) twice, one after the other, with
one fresh ``ROMANESCO_CACHE_DIR``: first empty (every process compiles, or
waits for the one that does), then as the first run left it. Prints and
writes to ``bench/results/test_cache.json`` both wall times, the pytest
summary lines and the 1-minute load average before and after each.

Run: ``python bench/test_cache.py [PATH ...] [--workers N]`` (N: pytest's
``-n``, default 2, the CI's).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from romanesco._atomic import write_text_atomic
from romanesco.experiments import machine

RESULTS = Path(__file__).parent / "results" / "test_cache.json"
ROOT = Path(__file__).parent.parent
DEFAULT_PATHS = [
    "tests/envs", "tests/search/test_known_optima.py", "tests/search/test_lazy_rules.py",
]  # fmt: skip


def run(paths: list[str], cache: Path, workers: int) -> dict[str, Any]:
    environment = {**os.environ, "ROMANESCO_CACHE_DIR": str(cache)}
    load_before = os.getloadavg()[0]
    start = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-n", str(workers), "-p", "no:cacheprovider",
         *paths],
        cwd=ROOT, env=environment, capture_output=True, text=True, check=False,
    )  # fmt: skip
    wall = time.perf_counter() - start
    lines = [line for line in done.stdout.splitlines() if line.strip()]
    return {
        "wall_seconds": round(wall, 2),
        "returncode": done.returncode,
        "summary": lines[-1] if lines else "",
        "load_average": [round(load_before, 2), round(os.getloadavg()[0], 2)],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("paths", nargs="*", default=DEFAULT_PATHS)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="romanesco-test-cache-") as scratch:
        cache = Path(scratch) / "cache"
        empty = run(args.paths, cache, args.workers)
        print("empty cache", json.dumps(empty), flush=True)
        warm = run(args.paths, cache, args.workers)
        print("warm cache ", json.dumps(warm), flush=True)
    record = {
        "machine": machine(),
        "paths": args.paths,
        "workers": args.workers,
        "empty_cache": empty,
        "warm_cache": warm,
    }
    write_text_atomic(RESULTS, json.dumps(record, indent=2) + "\n")
    if empty["returncode"] or warm["returncode"]:
        raise SystemExit("a test run failed: " + (empty["summary"] or warm["summary"]))


if __name__ == "__main__":
    main()
