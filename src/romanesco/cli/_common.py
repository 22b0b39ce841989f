"""Exit codes and helpers shared by the commands."""

from __future__ import annotations

import argparse
from collections.abc import Callable

__all__ = [
    "COMMANDS",
    "COMMAND_HELP",
    "EXIT_FAILED",
    "EXIT_INTERRUPTED",
    "EXIT_OK",
    "EXIT_USAGE",
    "whole_number",
]

EXIT_OK = 0
EXIT_FAILED = 1  # a check failed
EXIT_USAGE = 2  # bad usage or bad input
EXIT_INTERRUPTED = 130  # Ctrl-C, after writing what was found so far

#: Each command's module, imported only to run the command or print its help.
COMMANDS = {
    "synth": "romanesco.cli._synth",
    "export": "romanesco.cli._export",
    "replay": "romanesco.cli._replay",
    "verify": "romanesco.cli._verify",
    "envs": "romanesco.cli._envs",
    "experiment": "romanesco.cli._experiment",
    "teacher": "romanesco.cli._teacher",
    "distil": "romanesco.cli._distil",
}
#: Each command's line in ``romanesco --help``.
COMMAND_HELP = {
    "synth": "search for the optimal decision tree",
    "export": "export a tree as code, SMT-LIB, rules or a picture",
    "replay": "record a tree's rollout as a romanesco.trace/1 file",
    "verify": "prove and test what romanesco claims",
    "envs": "list the built-in environments",
    "experiment": "run the paper's experiments (tables and plots)",
    "teacher": "train TD3 teachers for the td3 and critic discretisers",
    "distil": "imitate a TD3 teacher with a tree (DAgger, CART): the imitation baseline",
}


def whole_number(flag: str, minimum: int = 0) -> Callable[[str], int]:
    """An argparse ``type`` for a whole number >= ``minimum``, its errors naming ``flag``.

    Every value below the minimum gets the same message (``--workers must be
    >= 1`` for 0 and for -1 alike).
    """

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"{flag} must be a whole number, got {text!r}"
            ) from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"{flag} must be >= {minimum}, got {text!r}")
        return value

    return parse
