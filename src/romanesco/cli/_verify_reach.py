"""``romanesco verify reach TREE --env ID --box LO:HI,... (--goal | --safe EXPR)``."""

from __future__ import annotations

import argparse
import math
import re
import signal
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from romanesco.cli._common import EXIT_FAILED, EXIT_INTERRUPTED, EXIT_OK, whole_number
from romanesco.cli._export import load_tree
from romanesco.errors import SpecError

__all__ = ["parse_box", "register_reach"]

#: The exit code of a run stopped by SIGTERM (128 + 15, as a shell reports it).
EXIT_TERMINATED = 143


def parse_box(text: str) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """``LO:HI,LO:HI,...`` as ``(lows, highs)``; errors name ``--box`` and the bad part."""
    lows, highs = [], []
    for part in text.split(","):
        pieces = part.split(":")
        if len(pieces) != 2:
            raise SpecError(f"--box: each range must be LO:HI, got {part!r} in {text!r}")
        try:
            lo, hi = float(pieces[0]), float(pieces[1])
        except ValueError:
            raise SpecError(f"--box: LO and HI must be numbers, got {part!r} in {text!r}") from None
        if not (math.isfinite(lo) and math.isfinite(hi)) or lo > hi:
            raise SpecError(f"--box: each range needs finite LO <= HI, got {part!r} in {text!r}")
        lows.append(lo)
        highs.append(hi)
    return tuple(lows), tuple(highs)


def _seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"--budget must be a number of seconds > 0, got {text!r}")
    return value


def _finite(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"--min-return must be a finite number, got {text!r}")
    return value


def register_reach(checks: Any) -> None:
    """Add ``verify reach`` to the ``verify`` group."""
    parser = checks.add_parser(
        "reach",
        help="prove a tree policy over a whole box of initial states (reachability)",
        description=(
            "Push the initial box through the closed loop as sets of affine forms with "
            "outward rounding (float32 storage, libm's cos and sin, clipping and angle "
            "wrapping enclosed soundly), forking where a set straddles a tree threshold and "
            "bisecting the box where a proof fails. Each sub-box is proved (every rollout "
            "reaches the goal within the horizon, or stays in the safe set: every visited "
            "state satisfies EXPR and, where terminating is failing, none terminates), "
            "refuted (a concrete initial state whose exact rollout fails, replayed) or "
            "unknown (budget). --min-return R also bounds every episode's return from "
            "below. Where the affine proof stalls, every float state of the box (or of its "
            "reached sets, float32 after MountainCar's first step) is rolled out when there "
            "are at most --exhaust of them: a proof by exhaustion. Writes OUT/reach.json, "
            "reach.txt and reach.png. Exit 0 when the whole box is proved, 1 otherwise, 2 on "
            "bad input, 130 on Ctrl-C and 143 on SIGTERM (after writing what was decided)."
        ),
    )
    # Let "--box -0.6:-0.4,0:0", "--box -inf:0" and "--min-return -5" read as
    # values, not as unknown options.
    parser._negative_number_matcher = re.compile(r"^-(\.?\d|inf|nan)", re.IGNORECASE)
    parser.add_argument("tree", metavar="TREE", help="a romanesco.tree/1 JSON file")
    parser.add_argument("--env", required=True, metavar="ID", help="the environment")
    parser.add_argument(
        "--box",
        required=True,
        metavar="LO:HI,...",
        help="the initial box, one range per state variable",
    )
    what = parser.add_mutually_exclusive_group(required=True)
    what.add_argument("--goal", action="store_true", help="prove the goal is reached")
    what.add_argument("--safe", metavar="EXPR", help="prove every visited state satisfies EXPR")
    parser.add_argument(
        "--horizon",
        type=whole_number("--horizon"),
        metavar="H",
        help="actions (default: the env's)",
    )
    parser.add_argument(
        "--budget", type=_seconds, default=60.0, metavar="SECONDS", help="time budget (60)"
    )
    parser.add_argument(
        "--max-boxes",
        type=whole_number("--max-boxes"),
        metavar="N",
        help="at most N proof attempts, the same on every machine (default: no limit)",
    )
    parser.add_argument(
        "--min-return",
        type=_finite,
        metavar="R",
        help="also prove that every episode's return is at least R",
    )
    parser.add_argument(
        "--exhaust",
        type=whole_number("--exhaust"),
        default=200_000,
        metavar="N",
        help="roll out every float state of a stalled box when at most N (200000; 0: never)",
    )
    parser.add_argument(
        "--out", default="romanesco-out", metavar="DIR", help="output directory (romanesco-out)"
    )
    parser.set_defaults(run=run_reach)


@contextmanager
def _terminate_as_interrupt(caught: list[int]) -> Iterator[None]:
    """SIGTERM raises KeyboardInterrupt inside the block (noting it in ``caught``)."""

    def handle(signum: int, frame: object) -> None:
        caught.append(signum)
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, handle)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def run_reach(args: argparse.Namespace) -> int:
    caught: list[int] = []
    try:
        with _terminate_as_interrupt(caught):
            return _run(args, caught)
    except KeyboardInterrupt:
        print("romanesco verify reach: interrupted", file=sys.stderr)
    return EXIT_TERMINATED if caught else EXIT_INTERRUPTED


def _run(args: argparse.Namespace, caught: list[int]) -> int:
    from romanesco.envs import make
    from romanesco.verify.reach import check_reach, start_box_warnings
    from romanesco.verify.reach_report import write_reach

    document = load_tree(args.tree)
    lows, highs = parse_box(args.box)
    if args.env in _reach_envs():
        for warning in start_box_warnings(make(args.env), lows, highs):
            print(f"romanesco verify reach: warning: {warning}", file=sys.stderr)
    report = check_reach(
        document,
        args.env,
        lows,
        highs,
        goal=args.goal,
        safe=args.safe,
        horizon=args.horizon,
        budget=args.budget,
        max_boxes=args.max_boxes,
        min_return=args.min_return,
        exhaust=args.exhaust,
        on_start=lambda: print(
            f"romanesco verify reach: proving over {args.box} for at most {args.budget:g} s "
            "(Ctrl-C stops it and writes what is decided)",
            file=sys.stderr,
            flush=True,
        ),
    )
    try:
        paths = write_reach(report, args.out)
    except OSError as error:
        raise SpecError(f"--out {args.out!r} cannot be written: {error.strerror}") from error
    print(report.text(), end="")
    print("wrote " + ", ".join(str(path) for path in paths))
    if report.interrupted:
        print(
            "romanesco verify reach: interrupted; the boxes not decided are unknown",
            file=sys.stderr,
        )
        return EXIT_TERMINATED if caught else EXIT_INTERRUPTED
    return EXIT_OK if report.proved else EXIT_FAILED


def _reach_envs() -> tuple[str, ...]:
    from romanesco.envs import ENVIRONMENTS

    return tuple(env_id for env_id, cls in ENVIRONMENTS.items() if cls.reach_model is not None)
