"""``romanesco verify result RESULT``: re-derive a result's returns and score from a rollout."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from romanesco.cli._common import EXIT_FAILED, EXIT_OK
from romanesco.cli._out import check_folder_of
from romanesco.errors import TraceDigestError
from romanesco.search import Result
from romanesco.verify import read_trace
from romanesco.verify.result import check_result

__all__ = ["register_result"]


def register_result(checks: Any) -> None:
    """Add ``verify result`` to the ``verify`` group."""
    parser = checks.add_parser(
        "result",
        help="re-derive a result's returns, goal flags and score from a fresh rollout",
        description=(
            "Read RESULT strictly (every key with its type, the score the aggregate of the "
            "returns), roll its tree out again in its own configuration and compare every "
            "return, goal flag and the score bit for bit. With --trace, also check that the "
            "trace records this result's tree and configuration and reaches its returns. "
            "Exit 1 on a disagreement or an altered trace, 2 on a file that is not a result."
        ),
    )
    parser.add_argument("result", metavar="RESULT", help="a romanesco.result/1 file")
    parser.add_argument("--trace", metavar="TRACE", help="a romanesco.trace/1 file to check too")
    parser.set_defaults(run=run_result)


def run_result(args: argparse.Namespace) -> int:
    if not check_folder_of("verify result", args.result, args.trace):
        return EXIT_FAILED
    result = Result.read(args.result)
    trace = None
    if args.trace is not None:
        try:
            trace = read_trace(args.trace)
        except TraceDigestError as error:
            print(f"romanesco verify result: {error}", file=sys.stderr)
            return EXIT_FAILED
    check = check_result(result, trace)
    print(
        f"{args.result}: {result.config.env}, {len(check.returns)} initial states, "
        f"score {check.score!r} (goal {check.goal})"
    )
    if check.ok:
        also = f" and {args.trace} records them" if trace is not None else ""
        print(f"ok: the returns, goal flags and score are the fresh rollout's{also}")
        return EXIT_OK
    for problem in check.problems:
        print(f"FAILED: {problem}")
    return EXIT_FAILED
