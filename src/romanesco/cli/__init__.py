"""The ``romanesco`` command line.

Exit codes: 0 success, 1 a check failed, 2 bad usage or bad input, 130
interrupted (Ctrl-C), 143 terminated (SIGTERM). Library code never prints;
the commands do. Each command is a module with a ``register(subparsers)``
function that sets ``run``; only the module of the command being run is
imported (``romanesco --help`` imports none), so each command loads what it
uses and nothing more.
"""

from __future__ import annotations

import argparse
import gc
import importlib
import os
import sys
from collections.abc import Sequence

from romanesco._ctrl_c import catching_ctrl_c, raise_if_pressed
from romanesco.cli._common import (
    COMMAND_HELP,
    COMMANDS,
    EXIT_FAILED,
    EXIT_INTERRUPTED,
    EXIT_OK,
    EXIT_USAGE,
    command_parser,
    flagged,
)
from romanesco.cli._signals import handling_sigterm, interrupted_code
from romanesco.errors import RomanescoError

__all__ = ["main", "run"]


def _parser(command: str) -> argparse.ArgumentParser:
    """The parser: every command listed, the options of ``command`` alone read in full."""
    parser = argparse.ArgumentParser(
        prog="romanesco",
        description="Provably optimal decision-tree policies for continuous control.",
    )
    parser.add_argument("--version", action=_Version, help="show the version and exit")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, module in COMMANDS.items():
        if name == command:
            importlib.import_module(module).register(commands)
        else:
            commands.add_parser(name, help=COMMAND_HELP[name])
    return parser


class _Version(argparse.Action):
    """``--version``: the version is looked up only when asked for."""

    def __init__(self, option_strings: Sequence[str], dest: str, help: str) -> None:
        super().__init__(option_strings, dest, nargs=0, help=help)

    def __call__(self, parser: argparse.ArgumentParser, *args: object) -> None:
        from romanesco._version import __version__

        print(f"romanesco {__version__}")
        parser.exit()


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code."""
    arguments = list(sys.argv[1:] if argv is None else argv)
    # The top level takes no option with a value: the first other word is the command.
    command = next((word for word in arguments if not word.startswith("-")), "")
    try:
        # Importing the command's module loads numpy, numba and the rest: seconds of
        # start-up in which a Ctrl-C must end the command as quietly as later.
        parser = _parser(command)
        # A command whose kernels need numba (not only their compiled extensions):
        # spare it numba's scipy import, whenever numba comes.
        from romanesco import _compiled
        from romanesco._after_import import after_import

        after_import("numba", _compiled.numba_without_blas_probe)
    except KeyboardInterrupt:
        print(f"{' '.join(filter(None, ('romanesco', command)))}: interrupted", file=sys.stderr)
        return interrupted_code()
    args = parser.parse_args(arguments)  # argparse exits with 2 on bad usage
    if args.command is None:
        parser.print_help(sys.stderr)
        return EXIT_USAGE
    if sys.stdout is None:
        # Started with its standard output closed (romanesco ... >&-).
        print(
            f"romanesco {args.command}: error: stdout is closed: give the command an open "
            "standard output (> FILE, or > /dev/null to drop what it prints)",
            file=sys.stderr,
        )
        return EXIT_USAGE
    from romanesco.cli._out import GuardedStdout

    stdout = sys.stdout
    try:
        sys.stdout = GuardedStdout(stdout)
        with handling_sigterm(), catching_ctrl_c():
            code: int = args.run(args)
            if code != EXIT_INTERRUPTED:
                # A Ctrl-C swallowed where nothing asked after it (romanesco._ctrl_c).
                raise_if_pressed()
            # What is buffered is written now, while a failure can still be reported.
            sys.stdout.flush()
    except KeyboardInterrupt:
        # Commands that can keep something catch it themselves; here nothing is left to keep.
        print(f"romanesco {args.command}: interrupted", file=sys.stderr)
        return interrupted_code()
    except RomanescoError as error:
        # Library errors name parameters; the user typed flags (cli._common.flagged).
        message = flagged(error, command_parser(parser, args))
        print(f"romanesco {args.command}: error: {message}", file=sys.stderr)
        return EXIT_USAGE
    except BrokenPipeError:
        # The reader went away (romanesco ... | head): stop quietly, as other tools do.
        os.dup2(os.open(os.devnull, os.O_WRONLY), stdout.fileno())
        return EXIT_OK
    except OSError as error:
        # A file no command expected to fail (a file-size limit, a full disk): one line, no
        # traceback; what the command writes itself it writes atomically, so nothing is partial.
        where = f" {error.filename!r}" if error.filename is not None else ""
        print(
            f"romanesco {args.command}: error: a file{where} cannot be written or read "
            f"({error.strerror or error}); the command stopped",
            file=sys.stderr,
        )
        return EXIT_FAILED
    finally:
        sys.stdout = stdout
    return interrupted_code() if code == EXIT_INTERRUPTED else code


def run() -> int:
    """The ``romanesco`` program (and ``python -m romanesco``): :func:`main`, then its exit.

    The process ends right after: every object it made is frozen
    (``gc.freeze``), so that the interpreter's shutdown frees them without
    one more pass of the cycle collector over all of them and numpy's. It
    took 40 to 45 ms of a ``romanesco synth`` of half a second here. Exit
    handlers (``atexit``) still run, and everything still alive is freed
    as before; only garbage in cycles at the very end is left to the
    operating system.
    """
    code = main()
    gc.freeze()
    return code
