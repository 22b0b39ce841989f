"""``romanesco export``: a tree document as Python, C, SMT-LIB, rules, DOT or PNG."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from romanesco._atomic import write_bytes_atomic
from romanesco.cli._common import COMMAND_HELP, EXIT_OK
from romanesco.cli._out import check_output_file
from romanesco.errors import SpecError
from romanesco.exporters import C_COMPARES, EXPORTERS, check_name, export, parse_c_type
from romanesco.tree import TreeDocument, read_tree


def register(commands: Any) -> None:
    """Add the ``export`` command to the top-level subparsers."""
    parser = commands.add_parser(
        "export",
        help=COMMAND_HELP["export"],
        description=(
            "Export a romanesco.tree/1 document. Every text target is exact: "
            "`romanesco verify exports` proves it computes the tree's function. "
            "c-main is an example program for the c header of the same --name."
        ),
    )
    parser.add_argument("tree", metavar="TREE", help="a romanesco.tree/1 JSON file")
    parser.add_argument("--to", required=True, choices=list(EXPORTERS), help="the target")
    parser.add_argument(
        "--c-type",
        default="double",
        type=c_type_argument,
        metavar="double|float|fixed:Qm.n",
        help="the C variant (c and c-main only; fixed point needs m + n = 32)",
    )
    parser.add_argument(
        "--c-compare",
        default="fp",
        choices=list(C_COMPARES),
        help=(
            "how the C decides (c and c-main only): fp, floating-point comparisons; bits, "
            "integer comparisons of the IEEE bit patterns, exact under -ffast-math, "
            "flush-to-zero and denormals-are-zero (double and float only)"
        ),
    )
    parser.add_argument(
        "--name", default="policy", type=name_argument, help="the function's name (policy)"
    )
    parser.add_argument(
        "-o",
        "--output",
        metavar="FILE",
        help="write here, atomically (stdout when omitted): a new path or a regular file, not "
        "a symbolic link, FIFO or device (docs/cli-files.md)",
    )
    parser.set_defaults(run=run)


def c_type_argument(text: str) -> str:
    """argparse type for ``--c-type``: checked, returned as given."""
    try:
        parse_c_type(text)
    except SpecError as error:
        raise argparse.ArgumentTypeError(str(error)) from error
    return text


def name_argument(text: str) -> str:
    """argparse type for ``--name``."""
    try:
        return check_name(text)
    except SpecError as error:
        raise argparse.ArgumentTypeError(str(error)) from error


def load_tree(path: str) -> TreeDocument:
    """Read TREE, turning a missing or unreadable file into a SpecError naming it."""
    try:
        return read_tree(path)
    except OSError as error:
        raise SpecError(f"TREE {path!r} cannot be read: {error.strerror}") from error


def run(args: argparse.Namespace) -> int:
    target = EXPORTERS[args.to]
    if target.binary and args.output is None:
        raise SpecError(f"--to {args.to} writes binary data: give -o FILE")
    if args.output is not None:
        check_output_file(Path(args.output), "-o")
    document = load_tree(args.tree)
    artifact = export(
        document, args.to, name=args.name, c_type=args.c_type, c_compare=args.c_compare
    )
    data = artifact if isinstance(artifact, bytes) else artifact.encode("utf-8")
    if args.output is None:
        sys.stdout.write(data.decode("utf-8"))
    else:
        try:
            write_bytes_atomic(args.output, data)
        except OSError as error:
            raise SpecError(f"-o {args.output!r} cannot be written: {error.strerror}") from error
    return EXIT_OK
