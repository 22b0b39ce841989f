"""MkDocs hook: the command-line page, rendered from romanesco's own parser.

``docs/cli.md`` holds the line ``<!-- cli-reference -->``; at build time it
becomes one section per command and subcommand, each with its usage, its
description and a table of every argument, read from the ``argparse``
parser that ``romanesco`` itself runs (``romanesco.cli._parser``, which
registers one command's options in full). A flag added, renamed or
removed in the code is added, renamed or removed here, so the page cannot
drift from the program.
"""

from __future__ import annotations

import argparse
import os
from collections.abc import Iterator
from typing import Any

MARKER = "<!-- cli-reference -->"


def on_page_markdown(markdown: str, page: Any, **_: Any) -> str:
    """Replace the marker with the reference (mkdocs calls this for every page)."""
    if MARKER not in markdown:
        return markdown
    return markdown.replace(MARKER, render())


def render() -> str:
    """Markdown for every command of ``romanesco``, in ``romanesco --help``'s order."""
    from romanesco.cli import _parser
    from romanesco.cli._common import COMMANDS

    # argparse wraps usage lines to the terminal's width: fix it, so the page is the same
    # wherever it is built.
    os.environ["COLUMNS"] = "88"
    sections: list[str] = []
    for name in COMMANDS:
        command = _subparsers(_parser(name))[name]
        sections.extend(_sections(f"romanesco {name}", command, level=2))
    return "\n".join(sections)


def _subparsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    return {}


def _sections(title: str, parser: argparse.ArgumentParser, level: int) -> Iterator[str]:
    yield f"{'#' * level} `{title}`\n"
    if parser.description:
        yield f"{_escape(parser.description)}\n"
    # Without argparse's "usage: ", whose width the continuation lines are indented by.
    usage = "\n".join(
        line.removeprefix("usage: ").removeprefix(" " * len("usage: "))
        for line in parser.format_usage().strip().splitlines()
    )
    yield f"```text\n{usage}\n```\n"
    rows = [_row(parser, action) for action in parser._actions if _shown(action)]
    if rows:
        yield "| argument | value | what it does |\n|---|---|---|"
        yield from rows
        yield ""
    if parser.epilog:
        yield f"{_escape(parser.epilog)}\n"
    for name, subparser in _subparsers(parser).items():
        yield from _sections(f"{title} {name}", subparser, level + 1)


def _shown(action: argparse.Action) -> bool:
    return action.help is not argparse.SUPPRESS and not isinstance(
        action, argparse._SubParsersAction
    )


def _row(parser: argparse.ArgumentParser, action: argparse.Action) -> str:
    formatter = parser._get_formatter()
    if action.option_strings:
        names = ", ".join(f"`{option}`" for option in action.option_strings)
        shown = formatter._format_args(action, action.dest.upper())
        value = "" if action.nargs == 0 else f"`{shown}`"
    else:
        names = f"`{formatter._format_args(action, action.dest)}`"
        value = ""
    described = formatter._expand_help(action) if action.help else ""
    return f"| {names} | {value} | {_escape(described)} |"


def _escape(text: str) -> str:
    # Table cells and prose: a pipe would end the cell, a newline the row.
    return " ".join(text.split()).replace("|", "\\|")
