"""``romanesco verify``: checks of what romanesco claims.

Each check is a subcommand of ``verify`` (``register`` adds them in
``SUBCOMMANDS``): ``exports``, ``replay``, ``result``, ``search``,
``theorem1``, ``property`` and ``reach``.
"""

from __future__ import annotations

import argparse
from typing import Any

from romanesco.cli._common import COMMAND_HELP, EXIT_FAILED, EXIT_OK
from romanesco.cli._export import c_type_argument, load_tree
from romanesco.cli._out import check_folder_of
from romanesco.cli._verify_checks import register_property, register_search, register_theorem1
from romanesco.cli._verify_reach import register_reach
from romanesco.cli._verify_replay import register_replay
from romanesco.cli._verify_result import register_result
from romanesco.errors import SpecError
from romanesco.exporters import C_COMPARES, parse_c_type
from romanesco.verify import VERIFIABLE_TARGETS, ExportCheck, check_export, check_exports

_DEFAULT_C_TYPES = ("double", "float", "fixed:Q16.16")


def register(commands: Any) -> None:
    """Add the ``verify`` command group to the top-level subparsers."""
    parser = commands.add_parser("verify", help=COMMAND_HELP["verify"])
    checks = parser.add_subparsers(dest="check", metavar="CHECK", required=True)
    for register_check in SUBCOMMANDS:
        register_check(checks)


def _register_exports(checks: Any) -> None:
    parser = checks.add_parser(
        "exports",
        help="prove each export equal to the tree, then run it on boundary points",
        description=(
            "For each target: a z3 proof that no input makes the artifact differ from the "
            "tree, and a differential run (the C compiled by gcc and clang and called "
            "through ctypes, the Python imported, SMT-LIB evaluated by z3) compared bit "
            "for bit. Exit 1 on any failure, with the counterexample. png is a picture "
            "and c-main calls the c header; neither is checked."
        ),
    )
    parser.add_argument("tree", metavar="TREE", help="a romanesco.tree/1 JSON file")
    parser.add_argument(
        "--to",
        nargs="+",
        action="extend",
        choices=list(VERIFIABLE_TARGETS),
        metavar="TARGET",
        help=f"targets to check (default: all of {', '.join(VERIFIABLE_TARGETS)})",
    )
    parser.add_argument(
        "--c-type",
        nargs="+",
        action="extend",
        type=c_type_argument,
        metavar="double|float|fixed:Qm.n",
        help=f"C variants to check (default: {' '.join(_DEFAULT_C_TYPES)})",
    )
    parser.add_argument(
        "--c-compare",
        nargs="+",
        action="extend",
        choices=list(C_COMPARES),
        metavar="fp|bits",
        help="C comparison modes to check (default: fp bits; bits for double and float only)",
    )
    parser.add_argument(
        "--artifact",
        metavar="FILE",
        help="check this file (one --to, and one --c-type for c) instead of a fresh export",
    )
    parser.add_argument("--no-differential", action="store_true", help="prove only")
    parser.set_defaults(run=run_exports)


SUBCOMMANDS = (
    _register_exports,
    register_replay,
    register_result,
    register_search,
    register_theorem1,
    register_property,
    register_reach,
)


def run_exports(args: argparse.Namespace) -> int:
    if not check_folder_of("verify exports", args.tree):
        return EXIT_FAILED
    document = load_tree(args.tree)
    targets = args.to or list(VERIFIABLE_TARGETS)
    c_types = args.c_type or list(_DEFAULT_C_TYPES)
    c_compares = args.c_compare or list(C_COMPARES)
    if args.artifact is not None:
        if args.to is None or len(args.to) != 1:
            raise SpecError(f"--artifact needs exactly one --to TARGET, got {args.to or 'none'}")
        if args.to[0] == "c" and args.c_type is not None and len(args.c_type) != 1:
            raise SpecError(f"--artifact needs at most one --c-type, got {' '.join(c_types)}")
        if args.to[0] == "c" and args.c_compare is not None and len(args.c_compare) != 1:
            raise SpecError(
                f"--artifact needs at most one --c-compare, got {' '.join(args.c_compare)}"
            )
        if args.to[0] != "c" and (args.c_type is not None or args.c_compare is not None):
            raise SpecError(f"--c-type and --c-compare apply only to --to c, got --to {args.to[0]}")
        try:
            with open(args.artifact, "rb") as stream:  # the bytes the consumer reads
                data = stream.read()
        except OSError as error:
            raise SpecError(
                f"--artifact {args.artifact!r} cannot be read: {error.strerror}"
            ) from error
        c_type = args.c_type[0] if args.c_type else "double"
        c_compare = args.c_compare[0] if args.c_compare else "fp"
        try:
            check = check_export(
                document,
                args.to[0],
                c_type=c_type if args.to[0] == "c" else "double",
                c_compare=c_compare if args.to[0] == "c" else "fp",
                artifact=data,
                differential=not args.no_differential,
            )
        except SpecError as error:
            raise SpecError(f"--c-compare {c_compare}: {error}") from error
        checks = [check]
    else:
        if (args.c_type is not None or args.c_compare is not None) and "c" not in targets:
            raise SpecError(
                f"--c-type and --c-compare apply only to --to c, got --to {' '.join(targets)}"
            )
        if args.c_compare == ["bits"] and all(
            parse_c_type(c_type).kind == "fixed" for c_type in c_types
        ):
            raise SpecError(
                f"--c-compare bits applies to double and float, got --c-type {' '.join(c_types)}"
            )
        checks = check_exports(
            document,
            targets,
            c_types=c_types,
            c_compares=c_compares,
            differential=not args.no_differential,
        )
    unexportable = [check for check in checks if check.unexportable is not None]
    if len(unexportable) == len(checks):
        raise SpecError(
            f"TREE {args.tree!r} cannot be exported to any requested target: "
            + "; ".join(f"{check.label}: {check.unexportable}" for check in unexportable)
        )
    print(_table(checks))
    failures = [check for check in checks if not check.ok]
    for check in failures:
        for kind, outcome in (("proof", check.proof), ("differential run", check.differential)):
            if outcome is not None and not outcome.ok:
                print(f"\n{check.label}: {kind} failed: {outcome.detail}")
                if outcome.counterexample is not None:
                    print(f"  counterexample: {outcome.counterexample}")
    return EXIT_FAILED if failures else EXIT_OK


def _table(checks: list[ExportCheck]) -> str:
    rows = [("target", "proof", "differential run")]
    for check in checks:
        if check.unexportable is not None:
            rows.append((check.label, f"not checked: {check.unexportable}", ""))
            continue
        cells = []
        for outcome in (check.proof, check.differential):
            if outcome is None:
                cells.append("skipped")
            else:
                mark = outcome.detail if outcome.ok else f"FAILED: {outcome.detail.split(':')[0]}"
                cells.append(f"{mark} [{outcome.seconds:.2f} s]")
        rows.append((check.label, cells[0], cells[1]))
    widths = [max(len(row[column]) for row in rows) for column in range(3)]
    return "\n".join(
        "  ".join(cell.ljust(width) for cell, width in zip(row, widths, strict=True)).rstrip()
        for row in rows
    )
