"""The paper's configurations, pruned and naive, plus penc with 9 actions and depth 3.

Prints score, trees considered, rollouts, environment steps, seconds and
peak memory for each configuration and writes them, with a description of
the machine, to ``bench/results/thesis_suite.json``. The naive runs roll out
every tree in the same compiled kernel with pruning off (the paper's naive
search): to the end for mcc with 4 and 5 actions, elsewhere for
``--naive-sample`` seconds, which measures the naive rate on that very
configuration; its time for the whole space (``space_trees``) is then
estimated at that rate and marked ``naive_seconds_estimated``. A search
still running after ``--cap`` seconds is stopped and recorded with
``finished`` false.

End to end, as a user runs it: for each configuration ``synth_seconds`` is
the wall time of a fresh ``romanesco synth`` process with the kernel cache
warm (``synth_no_verify_seconds`` with ``--no-verify``, the search alone as
the Rust code does it; with its self-check otherwise), beside the
in-process search time ``pruned.seconds``; ``cold_seconds`` is the same
``--no-verify`` command's with an empty cache (a temporary
``ROMANESCO_CACHE_DIR``), compile included. Where that search takes over
10 s, ``synth_workers_2_seconds`` is the command's with ``--workers 2``.
With ``--rust PATH`` (or ``$BROCCOLI_RUST``: the paper's Rust binary, built
elsewhere) the paper configurations are also run by it, in the same run,
and ``rust_seconds`` is its wall time, end to end too; ``speedup_vs_rust``
compares the two end-to-end times.

Run: ``python bench/thesis_suite.py [--only NAME ...] [--skip-naive] [--workers N] [--repeat N]
[--rust PATH] [--cold NAME ...]``; with ``--only`` the other configurations keep
their recorded figures, and with ``--skip-naive`` so do the naive runs.
``--workers`` shards the in-process searches (default 1: this process alone).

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
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import romanesco
from romanesco._atomic import write_text_atomic
from romanesco.experiments import PAPER, Setting, machine
from romanesco.search import Progress, SearchInterrupted, resolve_config
from romanesco.search._space import SearchSpace

RESULTS = Path(__file__).parent / "results" / "thesis_suite.json"

MCC = PAPER["broccoli/mcc"]
PENC = PAPER["broccoli/penc"]
# In Search of Trees' cart-pole runs 100000 iterations (the paper's Table 1: 10000).
CPC = PAPER["broccoli/cpc"].replace(horizon=99999)

# name -> (settings, actions, run naive too, the Rust binary's arguments or None)
# (the comments of the script that builds it; --actions alone takes the configuration's).
_MCC_RUST = "--env mcc -d 2 -n 3 -i 1000 -x -0.5 0.0 -p 0.1 0.014 --actions"
CONFIGURATIONS: dict[str, tuple[Setting, str, bool, str | None]] = {
    "mcc-uniform-4": (MCC, "uniform:4", True, _MCC_RUST),
    "mcc-uniform-5": (MCC, "uniform:5", True, _MCC_RUST),
    "mcc-uniform-8": (MCC, "uniform:8", False, None),
    "mcc-uniform-9": (MCC, "uniform:9", False, _MCC_RUST),
    "penc-uniform-4": (
        PENC, "uniform:4", False,
        "--env penc -d 2 -n 3 -i 100 -x 0.5 0.0 -p 0.1 0.1 --actions -1 -0.5 0.5 1",
    ),
    "penc-uniform-5": (PENC, "uniform:5", False, None),
    "cpc-uniform-5": (
        CPC, "uniform:5", False,
        "--env cpc -d 2 -n 3 -i 100000 -x -0.05 0.05 0.05 0.05 -p 0.1 0.1 0.05 0.1 "
        "--actions -1 -0.5 0 0.5 1",
    ),
    # From rest the single leaf "0" survives every step: the best possible result.
    "cpc-uniform-5-rest": (
        CPC.replace(initial_states="list:0,0,0,0"), "uniform:5", False,
        "--env cpc -d 2 -n 3 -i 100000 -x 0 0 0 0 -p 0.1 0.1 0.05 0.1 "
        "--actions -1 -0.5 0 0.5 1",
    ),
    # Issue 7's targets beyond the paper's table: penc with 9 actions (the paper's run
    # took 1.1e9 trees and 82 minutes) and depth 3 on mcc, which the paper never tried.
    "penc-uniform-9": (PENC, "uniform:9", False, None),
    "mcc-uniform-5-depth3": (MCC.replace(depth=3, max_nodes=7), "uniform:5", False, None),
}  # fmt: skip
# Searches taking longer than this (s) in process are also run with --workers 2.
WORKERS_OVER = 10.0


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


def space_trees(setting: Setting, actions: str) -> int:
    """The trees in the space: what the naive search rolls out."""
    _, config = resolve_config(setting.env, actions=actions, **setting.search_arguments())
    return SearchSpace(config.grid, config.actions, config.depth, config.max_nodes).count()


def run(setting: Setting, actions: str, prune: bool, workers: int, cap: float) -> dict[str, Any]:
    """One search; stopped (``finished`` false, best tree so far) after ``cap`` seconds."""

    def stop_at_cap(progress: Progress) -> None:
        if progress.seconds > cap:
            raise KeyboardInterrupt

    load_before = os.getloadavg()[0]
    start = time.perf_counter()
    with TreeMemory() as memory:
        try:
            result = romanesco.synthesise(
                setting.env, actions=actions, prune=prune, workers=workers,
                progress=stop_at_cap, **setting.search_arguments(),
            )  # fmt: skip
        except SearchInterrupted as interrupted:
            assert interrupted.result is not None, "no tree scored within the cap"
            result = interrupted.result
    wall = time.perf_counter() - start
    stats = result.stats
    return {
        "finished": result.proven_optimal,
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
        # The 1-minute load average before and after: other work on the machine.
        "load_average": [round(load_before, 2), round(os.getloadavg()[0], 2)],
        "peak_rss_mib": round(memory.peak / 2**20, 1),
        "maxrss_self_mib": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1),
        "maxrss_children_mib": round(
            resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024, 1
        ),
    }


def synth_command(setting: Setting, actions: str, out: Path, *extra: str) -> list[str]:
    """``romanesco synth`` for the configuration, writing into ``out``."""
    flags = {"--env": setting.env, "--actions": actions}
    flags.update({f"--{key.replace('_', '-')}": str(value)
                  for key, value in setting.search_arguments().items()})  # fmt: skip
    command = [sys.executable, "-m", "romanesco", "synth", "--quiet", "--out", str(out)]
    for flag, value in flags.items():
        command += [flag, value]
    return [*command, *extra]


def timed(
    command: list[str],
    env: dict[str, str] | None = None,
    cwd: Path | None = None,
    cap: float | None = None,
) -> dict[str, Any]:
    """Wall seconds of one process run to its end, with the load before and after.

    A process still running after ``cap`` seconds is killed (``finished`` false).
    """
    load_before = os.getloadavg()[0]
    start = time.perf_counter()
    try:
        done = subprocess.run(
            command, env=env, cwd=cwd, capture_output=True, text=True, check=False, timeout=cap
        )
    except subprocess.TimeoutExpired:
        return {
            "finished": False,
            "seconds": round(time.perf_counter() - start, 3),
            "load_average": [round(load_before, 2), round(os.getloadavg()[0], 2)],
            "stdout": "",
        }
    seconds = time.perf_counter() - start
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(command)} failed ({done.returncode}):\n{done.stderr}")
    return {
        "finished": True,
        "seconds": round(seconds, 3),
        "load_average": [round(load_before, 2), round(os.getloadavg()[0], 2)],
        "stdout": done.stdout,
    }


def end_to_end(
    setting: Setting, actions: str, pruned: dict[str, Any], cold: bool, repeat: int = 1
) -> dict[str, Any]:
    """Fresh ``romanesco synth`` processes: warm cache (with and without self-check), cold.

    The warm ``--no-verify`` command runs ``repeat`` times; its figure is the
    median (every wall time is kept, under ``synth_no_verify_all_seconds``).
    """
    row: dict[str, Any] = {}
    with tempfile.TemporaryDirectory() as scratch:
        out = Path(scratch) / "out"
        alone = ("--workers", "1")
        runs = {
            "synth_no_verify": synth_command(setting, actions, out, "--no-verify", *alone),
            "synth": synth_command(setting, actions, out, *alone),
        }
        if pruned["seconds"] > WORKERS_OVER:
            runs["synth_workers_2"] = synth_command(
                setting, actions, out, "--no-verify", "--workers", "2"
            )
        for key, command in runs.items():
            times, loads = [], []
            for _ in range(repeat if key == "synth_no_verify" else 1):
                figures = timed(command)
                times.append(figures["seconds"])
                loads += figures["load_average"]
                result = json.loads((out / "result.json").read_text())
                # Every process finds the in-process search's tree and score.
                assert result["score"] == pruned["score"], (key, result["score"], pruned["score"])
                assert result["tree"] == pruned["tree"], key
            row[f"{key}_seconds"] = statistics.median(times)
            row[f"{key}_load_average"] = [min(loads), max(loads)]
            if len(times) > 1:
                row[f"{key}_all_seconds"] = times
        if cold:
            cache = Path(scratch) / "empty-cache"
            env = {**os.environ, "ROMANESCO_CACHE_DIR": str(cache)}
            figures = timed(runs["synth_no_verify"], env)
            row["cold_seconds"] = figures["seconds"]
            row["cold_load_average"] = figures["load_average"]
    return row


def rust_arguments(command_line: str, setting: Setting, actions: str) -> list[str]:
    """The Rust binary's arguments; ``--actions`` alone gets the configuration's values."""
    arguments = command_line.split()
    if arguments[-1] != "--actions":
        return arguments
    _, config = resolve_config(setting.env, actions=actions, **setting.search_arguments())
    return [*arguments, *(repr(value) for value in config.actions.values)]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", nargs="*", choices=list(CONFIGURATIONS), default=None)
    parser.add_argument("--skip-naive", action="store_true")
    parser.add_argument("--workers", type=int, default=1, help="processes per search (1)")
    parser.add_argument(
        "--cap", type=float, default=1800.0, help="seconds before a search is stopped (1800)"
    )
    parser.add_argument(
        "--naive-sample",
        type=float,
        default=30.0,
        help="seconds of naive search that measure its rate where it is not run to the end (30)",
    )
    parser.add_argument(
        "--rust", default=os.environ.get("BROCCOLI_RUST"),
        help="the paper's Rust binary, run on the paper configurations (default: $BROCCOLI_RUST)",
    )  # fmt: skip
    parser.add_argument(
        "--rust-cap", type=float, default=None,
        help="seconds before a Rust run is stopped (default: none)",
    )  # fmt: skip
    parser.add_argument(
        "--repeat", type=int, default=1,
        help="times the warm --no-verify synth runs; its figure is the median (1)",
    )  # fmt: skip
    parser.add_argument(
        "--cold", nargs="*", choices=list(CONFIGURATIONS), default=None,
        help="the configurations also run with an empty cache (default: those Rust runs)",
    )  # fmt: skip
    args = parser.parse_args()
    if args.rust is not None and not os.access(args.rust, os.X_OK):
        parser.error(f"--rust must name an executable file, got {args.rust!r}")
    # Compile the kernels before timing anything.
    for setting in (MCC, PENC, CPC):
        romanesco.synthesise(setting.env, depth=1, actions="uniform:2", grid="count:1",
                             horizon=5, initial_states=setting.initial_states)  # fmt: skip
    previous = json.loads(RESULTS.read_text()) if RESULTS.exists() else {}
    # Each configuration run replaces its row: the others (--only), and the naive runs
    # (--skip-naive), keep their figures, even when this run is stopped.
    rows = {name: row for name, row in previous.get("configurations", {}).items()
            if name in CONFIGURATIONS}  # fmt: skip
    for name, (setting, actions, naive, rust) in CONFIGURATIONS.items():
        if args.only and name not in args.only:
            continue
        row: dict[str, Any] = {
            "env": setting.env, "actions": actions, "grid": setting.grid,
            "horizon": setting.horizon, "initial_states": setting.initial_states,
            "depth": setting.depth, "max_nodes": setting.max_nodes,
            "space_trees": space_trees(setting, actions),
            "pruned": run(setting, actions, True, args.workers, args.cap),
        }  # fmt: skip
        pruned = row["pruned"]
        # The naive search rolls out the whole space; the pruned one this share of it.
        row["pruned_share_of_space"] = pruned["trees_considered"] / row["space_trees"]
        line = (
            f"{name:<15} score {pruned['score']!r:<20} {pruned['trees_considered']:>11,} trees "
            f"{pruned['env_steps']:>15,} steps {pruned['seconds']:>9.2f} s "
            f"{pruned['peak_rss_mib']:>7.1f} MiB"
        )
        if pruned["finished"]:
            cold = rust is not None if args.cold is None else name in args.cold
            row.update(end_to_end(setting, actions, pruned, cold, args.repeat))
            line += f"  synth {row['synth_no_verify_seconds']:.2f} s"
            if "cold_seconds" in row:
                line += f" (empty cache {row['cold_seconds']:.1f} s)"
            if "synth_workers_2_seconds" in row:
                line += f" (2 workers {row['synth_workers_2_seconds']:.2f} s)"
        if rust is not None and args.rust is not None:
            command = [args.rust, *rust_arguments(rust, setting, actions)]
            with tempfile.TemporaryDirectory() as scratch:
                # It writes the best tree's rollouts into ./actions/ after its search.
                (Path(scratch) / "actions").mkdir()
                figures = timed(command, cwd=Path(scratch), cap=args.rust_cap)
            row["rust_command"] = command[1:]
            row["rust_load_average"] = figures["load_average"]
            if not figures["finished"]:
                # Stopped: it takes longer than this, so no ratio is claimed.
                row["rust_stopped_after_seconds"] = figures["seconds"]
                line += f"  (Rust stopped after {figures['seconds']:.0f} s)"
            else:
                row["rust_seconds"] = figures["seconds"]
                row["rust_stdout_tail"] = figures["stdout"].strip().splitlines()[-4:]
            if "rust_seconds" in row and "synth_no_verify_seconds" in row:
                row["speedup_vs_rust"] = round(
                    row["rust_seconds"] / row["synth_no_verify_seconds"], 2
                )
                line += f"  (Rust {row['rust_seconds']:.2f} s: x{row['speedup_vs_rust']})"
        print(line, flush=True)
        if args.skip_naive and "naive" in rows.get(name, {}):
            # Keep the naive run recorded before.
            row["naive"] = rows[name]["naive"]
        elif not args.skip_naive:
            # The small spaces naive to the end; the others for --naive-sample seconds,
            # which measures the naive search's rate on this very configuration.
            row["naive"] = run(
                setting, actions, False, args.workers, args.cap if naive else args.naive_sample
            )
        if "naive" in row:
            slow = row["naive"]
            if slow["finished"]:
                assert slow["score"] == pruned["score"] and slow["tree"] == pruned["tree"]
                row["naive_seconds"] = slow["seconds"]
            else:
                # Estimated: the whole space at the rate measured on its first trees.
                row["naive_seconds_estimated"] = round(
                    row["space_trees"] / slow["trees_per_second"], 1
                )
            naive_seconds = row.get("naive_seconds", row.get("naive_seconds_estimated"))
            if pruned["finished"]:  # a stopped search has no speed-up to speak of
                row["speedup_vs_naive"] = round(naive_seconds / pruned["seconds"], 2)
            print(
                f"{'':<15} naive {slow['trees_considered']:>11,} trees "
                f"{slow['seconds']:>9.2f} s"
                + (
                    ""
                    if slow["finished"]
                    else f" (of {row['space_trees']:,}: estimated {naive_seconds:,.0f} s)"
                )
                + (f": pruning x{row['speedup_vs_naive']}" if "speedup_vs_naive" in row else ""),
                flush=True,
            )
        rows[name] = row
        # After every configuration, so that a stopped run keeps what it measured.
        document = {"machine": machine(), "configurations": rows}
        RESULTS.parent.mkdir(parents=True, exist_ok=True)
        write_text_atomic(RESULTS, json.dumps(document, indent=2) + "\n")
    print(f"wrote {RESULTS}")


if __name__ == "__main__":
    main()
