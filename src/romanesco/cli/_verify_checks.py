"""``romanesco verify search``, ``verify theorem1`` and ``verify property``."""

from __future__ import annotations

import argparse
import json
import sys
import time
from typing import Any, TextIO

from romanesco.cli._common import EXIT_FAILED, EXIT_OK
from romanesco.cli._export import load_tree
from romanesco.cli._out import check_folder_of
from romanesco.errors import ResultFormatError, SpecError
from romanesco.search import Result
from romanesco.verify import check_property, check_search, check_theorem1, read_theorem1

__all__ = ["register_property", "register_search", "register_theorem1"]


def _positive(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1, got {text!r}")
    return value


def _integer(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer, got {text!r}") from None


def register_search(checks: Any) -> None:
    parser = checks.add_parser(
        "search",
        help="property-test the search: pruned == naive, monotonicity, determinism",
        description=(
            "Draw random small search instances with hypothesis (or cut down the "
            "configuration of --config RESULT: fewer thresholds, actions and initial states, "
            "a shorter horizon, a smaller tree, small enough for the naive search) and check "
            "on each: the pruned search returns the naive search's tree, score, returns and "
            "goal flags and reaches every (goal, score) outcome the naive search sees; one "
            "action, split or level fewer never scores better (goal first, then score); two "
            "pruned runs give the identical result. Sharded == unsharded is not checked here "
            "(it needs worker processes; the test suite checks it). Exit 1 with the shrunk "
            "counterexample on a failure."
        ),
    )
    parser.add_argument(
        "--config", metavar="RESULT", help="cut instances down from this romanesco.result/1 file"
    )
    parser.add_argument(
        "--examples", type=_positive, default=100, metavar="N", help="instances (default 100)"
    )
    parser.add_argument(
        "--seed", type=_integer, default=0, metavar="S", help="hypothesis seed (default 0)"
    )
    parser.set_defaults(run=run_search)


def run_search(args: argparse.Namespace) -> int:
    if not check_folder_of("verify search", args.config):
        return EXIT_FAILED
    config = None
    if args.config is not None:
        try:
            config = Result.read(args.config).config
        except ResultFormatError as error:
            raise ResultFormatError(f"--config: {error}") from None
    report = check_search(
        examples=args.examples, seed=args.seed, config=config,
        progress=_SearchProgress(args.examples, sys.stderr),
    )  # fmt: skip
    source = (
        "drawn over every environment"
        if config is None
        else f"cut down from {args.config} ({config.env})"
    )
    print(
        f"{report.examples} examples, seed {args.seed}, {source}: {report.seconds:.1f} s\n"
        "checked: pruned == naive (tree, score, returns, goal flags, outcome set), "
        "monotonicity (actions, splits, depth), determinism\n"
        "not checked here: sharded == unsharded (needs worker processes; the test suite checks it)"
    )
    if report.ok:
        print("all passed")
        return EXIT_OK
    print(f"\nFAILED: {report.failure}")
    print(
        f"counterexample (shrunk in {report.shrink_runs} further runs): {report.counterexample!r}"
    )
    return EXIT_FAILED


class _SearchProgress:
    """``example 12/100`` on stderr: the first at once, a line every few seconds, the last."""

    def __init__(self, total: int, stream: TextIO) -> None:
        self.total, self.stream = total, stream
        self.last = -1e9

    def __call__(self, examples: int, shrink_runs: int) -> None:
        now = time.perf_counter()
        if now - self.last < 5.0 and examples not in (1, self.total):
            return
        self.last = now
        shrinking = f", shrinking a failure ({shrink_runs} runs)" if shrink_runs else ""
        self.stream.write(f"example {examples}/{self.total}{shrinking}\n")
        self.stream.flush()


def register_theorem1(checks: Any) -> None:
    parser = checks.add_parser(
        "theorem1",
        help="check a cheap-trees result's Theorem 1 certificate",
        description=(
            "Re-evaluate every sampled tree of RESULT's 'discretiser' record in the final "
            "configuration and compare with its recorded score bit for bit; check that the "
            "final search space contains every sampled top tree (thresholds in the grid, "
            "actions in the action set, depth and size within bounds), that the final score "
            "is at least the best sampled score (goal first, then score) and that the recorded "
            "certificate says so. Exit 1 when the theorem fails or the record disagrees."
        ),
    )
    parser.add_argument("result", metavar="RESULT", help="a romanesco.result/1 JSON file")
    parser.set_defaults(run=run_theorem1)


def run_theorem1(args: argparse.Namespace) -> int:
    if not check_folder_of("verify theorem1", args.result):
        return EXIT_FAILED
    result, discretiser = read_theorem1(args.result)
    check = check_theorem1(result, discretiser)
    for sample in check.samples:
        contained = "in the final space" if not sample.outside else "; ".join(sample.outside)
        if not sample.top:
            contained = f"not a top tree ({contained})"
        match = "matches" if sample.score_matches else f"recorded {sample.recorded_score!r}"
        print(
            f"sample {sample.index}: score {sample.score!r} (goal {sample.goal}, {match}), "
            f"{contained}"
        )
    print(f"best sample score: {check.best_sample_score!r} (goal {check.best_sample_goal})")
    print(f"final score:       {check.final_score!r} (goal {check.final_goal})")
    print(f"precondition holds: {json.dumps(check.precondition_holds)}")
    print(f"theorem 1 holds:    {json.dumps(check.holds)}")
    for problem in check.problems:
        print(f"FAILED: {problem}")
    if check.ok:
        print("certificate checked")
        return EXIT_OK
    if not check.holds:
        print("FAILED: theorem 1 does not hold for this result")
    return EXIT_FAILED


def register_property(checks: Any) -> None:
    parser = checks.add_parser(
        "property",
        help="prove a property of the tree's policy with z3, or refute it",
        description=(
            "EXPR uses the tree's feature names and 'action', comparisons < <= > >= == !=, "
            "'and', 'or', 'not', '->' (implication, loosest, right-associative), parentheses "
            "and decimal literals read as exact decimals (-0.07, 1e-3). Features are float64, "
            "compared with literals exactly. Quantified over every finite observation unless "
            "--include-nonfinite. Exit 0 when proved, 1 with a counterexample observation."
        ),
    )
    parser.add_argument("tree", metavar="TREE", help="a romanesco.tree/1 JSON file")
    parser.add_argument(
        "--assert", dest="expression", required=True, metavar="EXPR", help="the property"
    )
    parser.add_argument(
        "--include-nonfinite",
        action="store_true",
        help="also quantify over NaN and infinite features (IEEE 754 comparisons)",
    )
    parser.set_defaults(run=run_property)


def run_property(args: argparse.Namespace) -> int:
    if not check_folder_of("verify property", args.tree):
        return EXIT_FAILED
    document = load_tree(args.tree)
    try:
        check = check_property(document, args.expression, include_nonfinite=args.include_nonfinite)
    except SpecError as error:
        message = str(error)
        if message.startswith("expression"):
            raise SpecError("--assert" + message[len("expression") :]) from None
        raise
    if check.proved:
        print(f"proved: {check.expression}\n  for {check.domain}")
        return EXIT_OK
    print(f"refuted: {check.expression}\n  over {check.domain}")
    print(f"  counterexample: {check.counterexample}")
    return EXIT_FAILED
