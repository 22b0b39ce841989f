"""``romanesco verify replay TRACE``: replay a trace with four implementations."""

from __future__ import annotations

import argparse
from typing import Any

from romanesco.cli._common import EXIT_FAILED, EXIT_OK
from romanesco.cli._out import check_folder_of, check_input_file
from romanesco.errors import DocumentError
from romanesco.verify import (
    IMPLEMENTATIONS,
    ReplayResult,
    TraceDigestError,
    read_trace,
    replay_trace,
)

__all__ = ["register_replay", "replay_table"]


def register_replay(checks: Any) -> None:
    """Add ``verify replay`` to the ``verify`` group."""
    parser = checks.add_parser(
        "replay",
        help="replay a trace bit for bit with the IR, Python, C and gymnasium",
        description=(
            "Check the trace's SHA-256 digest, then replay it with the tree IR (plain "
            "Python kernels), the exported Python module, the exported C compiled and "
            "called through ctypes at every step, and gymnasium itself for the faithful "
            "environments. Every state, observation, action, reward, return and "
            "termination flag must equal the trace's bit for bit, and the tree's feature "
            "names the environment's. Exit 1 on a divergence, an altered file or one that "
            "cannot be checked (not a trace: an unknown or repeated key, say)."
        ),
    )
    parser.add_argument("trace", metavar="TRACE", help="a romanesco.trace/1 file")
    parser.add_argument(
        "--only",
        nargs="+",
        action="extend",
        choices=list(IMPLEMENTATIONS),
        metavar="IMPLEMENTATION",
        help=f"implementations to run (default: all of {', '.join(IMPLEMENTATIONS)})",
    )
    parser.add_argument(
        "--compiler", choices=("gcc", "clang"), help="C compiler (default: gcc, else clang)"
    )
    parser.set_defaults(run=run_replay)


def run_replay(args: argparse.Namespace) -> int:
    check_input_file(args.trace, "trace")
    if not check_folder_of("verify replay", args.trace):
        return EXIT_FAILED
    try:
        trace = read_trace(args.trace)
    except TraceDigestError as error:
        print(f"refuted: {error}")
        return EXIT_FAILED
    except DocumentError as error:
        print(f"cannot check: {error}")
        return EXIT_FAILED
    results = replay_trace(trace, args.only or IMPLEMENTATIONS, compiler=args.compiler)
    print(replay_table(results))
    failures = [result for result in results if not result.ok]
    for result in failures:
        # One line each: a divergence refutes the trace; an implementation that could not run
        # leaves it unchecked.
        verdict = "cannot check" if result.status == "failed" else "refuted"
        print(f"\n{verdict}: {result.implementation}: {result.status}: {result.detail}")
    return EXIT_FAILED if failures else EXIT_OK


def replay_table(results: list[ReplayResult]) -> str:
    """Implementation x result, one row each, aligned."""
    rows = [("implementation", "result", "how")]
    for result in results:
        if result.status == "diverged" and result.divergence is not None:
            step = result.divergence.step
            where = "at the start" if step is None else f"at step {step}"
            cell = f"diverged {where} (episode {result.divergence.episode})"
            rows.append((result.implementation, cell, result.divergence.field))
        elif result.status == "not applicable":
            rows.append((result.implementation, "not applicable", result.detail))
        else:
            rows.append((result.implementation, result.status, result.detail))
    widths = [max(len(row[column]) for row in rows) for column in range(3)]
    return "\n".join(
        "  ".join(cell.ljust(width) for cell, width in zip(row, widths, strict=True)).rstrip()
        for row in rows
    )
