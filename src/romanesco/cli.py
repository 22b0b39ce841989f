"""The ``romanesco`` command line.

Exit codes: 0 success, 1 a check failed, 2 bad usage or bad input. Library
code never prints; this module does.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence

from romanesco import __version__
from romanesco.envs import ENVIRONMENTS
from romanesco.errors import RomanescoError

__all__ = ["main"]

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_USAGE = 2


def _command_envs(args: argparse.Namespace) -> int:
    specs = [cls.spec for cls in ENVIRONMENTS.values()]
    if args.json:
        print(json.dumps([spec.to_json() for spec in specs], indent=2))
        return EXIT_OK
    width = max(len(spec.id) for spec in specs)
    for spec in specs:
        kind = "goal" if spec.goal else "no goal"
        features = ", ".join(spec.features)
        print(
            f"{spec.id:<{width}}  features ({features})  "
            f"actions [{spec.action_low:g}, {spec.action_high:g}]  "
            f"horizon {spec.horizon}  {kind}"
        )
    return EXIT_OK


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="romanesco",
        description="Provably optimal decision-tree policies for continuous control.",
    )
    parser.add_argument("--version", action="version", version=f"romanesco {__version__}")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND")
    envs = commands.add_parser("envs", help="list the built-in environments")
    envs.add_argument("--json", action="store_true", help="print the specs as a JSON list")
    envs.set_defaults(run=_command_envs)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code."""
    parser = _parser()
    args = parser.parse_args(argv)  # argparse exits with 2 on bad usage
    if args.command is None:
        parser.print_help(sys.stderr)
        return EXIT_USAGE
    try:
        code: int = args.run(args)
    except RomanescoError as error:
        print(f"romanesco {args.command}: error: {error}", file=sys.stderr)
        return EXIT_USAGE
    return code
