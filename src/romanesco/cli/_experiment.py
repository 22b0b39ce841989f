"""``romanesco experiment``: the paper's experiments as CSV, Markdown tables and PNG plots.

    exp1     uniform sets of growing size, pruned against naive (Figure 4)
    exp2     uniform against the geometric sets (Table 1)
    exp3     cheap trees, Theorem 1 checked and re-checked (Tables 2 and 3)
    exp4     TD3-informed action sets (Figure 5; needs the td3 discretiser)
    compare  every discretiser at the same number of actions

``--quick`` runs tiny settings (seconds, for CI); without it the paper's
settings run, which takes hours for some environments (see the README).
Everything is computed before the first file is written; a failed check
(pruned differs from naive, a Theorem 1 certificate that does not hold)
is written into the tables and exits with 1.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from romanesco.cli._common import COMMAND_HELP, EXIT_FAILED, EXIT_INTERRUPTED, EXIT_OK, EXIT_USAGE
from romanesco.cli._out import lock_directory
from romanesco.cli._synth import ProgressBar
from romanesco.errors import SpecError
from romanesco.experiments import EXPERIMENTS, Hooks, run_experiment

DEFAULT_OUT = "romanesco-experiments"


def register(commands: Any) -> None:
    """Add the ``experiment`` command."""
    parser = commands.add_parser(
        "experiment",
        help=COMMAND_HELP["experiment"],
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("name", choices=list(EXPERIMENTS), help="which experiment")
    parser.add_argument(
        "--env", action="append", default=None, metavar="ID",
        help="environment ID (repeatable; default: the experiment's own set)",
    )  # fmt: skip
    parser.add_argument("--quick", action="store_true", help="tiny settings, for CI")
    parser.add_argument(
        "--out",
        default=None,
        metavar="DIR",
        help=f"output directory (default ./{DEFAULT_OUT}/NAME)",
    )
    parser.add_argument(
        "--naive-cap", type=_seconds, default=None, metavar="SECONDS",
        help="exp1: skip naive searches predicted to take longer (seconds; default 600, "
        "no limit with --quick)",
    )  # fmt: skip
    parser.add_argument("--quiet", action="store_true", help="no progress display")
    parser.set_defaults(run=run)


def _seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--naive-cap must be a number, got {text!r}") from None
    if not value > 0:
        raise argparse.ArgumentTypeError(f"--naive-cap must be > 0, got {text!r}")
    return value


def run(args: argparse.Namespace) -> int:
    out = Path(args.out) if args.out is not None else Path(DEFAULT_OUT) / args.name
    with lock_directory(out, "--out"):
        return _run(args, out)


def _run(args: argparse.Namespace, out: Path) -> int:
    """Run the experiment and write its files (with ``out`` locked)."""
    bar = None if args.quiet else ProgressBar(sys.stderr)
    hooks = Hooks() if bar is None else Hooks(progress=bar, stage=_stage(bar))
    try:
        report = run_experiment(
            args.name,
            envs=tuple(args.env) if args.env else None,
            quick=args.quick,
            hooks=hooks,
            naive_cap=args.naive_cap,
        )
    except SpecError:
        _close(bar)
        raise  # main names the flag (cli._common.flagged)
    except KeyboardInterrupt:  # SearchInterrupted too: a partial experiment is no record
        _close(bar)
        print(f"romanesco experiment: interrupted; {args.name} wrote nothing", file=sys.stderr)
        return EXIT_INTERRUPTED
    _close(bar)
    paths = report.write(out)
    print(report.markdown)
    print(f"wrote {len(paths)} files to {out}: {', '.join(p.name for p in paths)}")
    if report.failures:
        for failure in report.failures:
            print(f"romanesco experiment: check failed: {failure}", file=sys.stderr)
        return EXIT_FAILED
    return EXIT_OK


def _stage(bar: ProgressBar) -> Any:
    def stage(text: str) -> None:
        bar.close()
        print(text, file=sys.stderr, flush=True)
        bar.set_stage(text)

    return stage


def _close(bar: ProgressBar | None) -> None:
    if bar is not None:
        bar.close()


def _usage(message: str) -> int:
    print(f"romanesco experiment: error: {message}", file=sys.stderr)
    return EXIT_USAGE
