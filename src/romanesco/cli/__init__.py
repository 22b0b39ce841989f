"""The ``romanesco`` command line.

Exit codes: 0 success, 1 a check failed, 2 bad usage or bad input, 130
interrupted (Ctrl-C), 143 terminated (SIGTERM). Library code never prints;
the commands do. Each command is a module with a ``register(subparsers)``
function that sets ``run``.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence

from romanesco import __version__
from romanesco.cli import _distil, _envs, _experiment, _export, _replay, _synth, _teacher, _verify
from romanesco.cli._common import EXIT_INTERRUPTED, EXIT_OK, EXIT_USAGE
from romanesco.cli._signals import handling_sigterm, interrupted_code
from romanesco.errors import RomanescoError

__all__ = ["main"]

COMMANDS = (_synth, _export, _replay, _verify, _envs, _experiment, _teacher, _distil)


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="romanesco",
        description="Provably optimal decision-tree policies for continuous control.",
    )
    parser.add_argument("--version", action="version", version=f"romanesco {__version__}")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND")
    for command in COMMANDS:
        command.register(commands)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code."""
    parser = _parser()
    args = parser.parse_args(argv)  # argparse exits with 2 on bad usage
    if args.command is None:
        parser.print_help(sys.stderr)
        return EXIT_USAGE
    try:
        with handling_sigterm():
            code: int = args.run(args)
    except KeyboardInterrupt:
        # Commands that can keep something catch it themselves; here nothing is left to keep.
        print(f"romanesco {args.command}: interrupted", file=sys.stderr)
        return interrupted_code()
    except RomanescoError as error:
        print(f"romanesco {args.command}: error: {error}", file=sys.stderr)
        return EXIT_USAGE
    except BrokenPipeError:
        # The reader went away (romanesco ... | head): stop quietly, as other tools do.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_OK
    return interrupted_code() if code == EXIT_INTERRUPTED else code
