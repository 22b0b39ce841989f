"""The manual's generated parts: the command-line page and the tables of figures.

The hooks in ``docs/hooks/`` import no MkDocs, so they run here as they run
in ``mkdocs build``: the command-line page is checked against what the
installed program's ``--help`` prints, every table against its record in
``bench/results/``.
"""

from __future__ import annotations

import functools
import importlib.util
import json
import re
import subprocess
import sys
from pathlib import Path
from types import ModuleType

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _hook(name: str) -> ModuleType:
    spec = importlib.util.spec_from_file_location(name, ROOT / "docs" / "hooks" / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@functools.cache
def _help(*words: str) -> str:
    done = subprocess.run(
        [sys.executable, "-m", "romanesco", *words, "--help"],
        capture_output=True, text=True, check=True, env={"COLUMNS": "200", "PATH": ""},
    )  # fmt: skip
    return done.stdout


def _section(page: str, title: str) -> str:
    start = page.index(f" `{title}`\n")
    end = re.compile(r"^#+ `", re.MULTILINE).search(page, start + len(title) + 3)
    return page[start : end.start() if end else len(page)]


def test_the_command_line_page_has_every_flag_the_program_takes() -> None:
    page = _hook("cli_reference").render()
    commands = re.findall(r"^    (\w+) ", _help(), flags=re.MULTILINE)
    assert {"synth", "export", "verify", "teacher"} <= set(commands)
    for command in commands:
        words = [command]
        # A command's subcommands are its lower-case positional entries (arguments are
        # upper-case, TREE, RESULT).
        positionals = _help(command).partition("positional arguments:")[2].partition("options:")
        subcommands = re.findall(r"^    ([a-z][\w-]*)", positionals[0], flags=re.MULTILINE)
        for title in [words] + [[command, sub] for sub in subcommands]:
            usage = _help(*title).split("\n\n")[0]  # every option, and no prose
            flags = set(re.findall(r"(?<![\w-])(--[\w-]+)", usage))
            section = _section(page, " ".join(["romanesco", *title]))
            for flag in flags - {"--help"}:
                assert f"`{flag}`" in section, f"romanesco {' '.join(title)} {flag}"


def test_every_table_says_its_machine_date_and_load() -> None:
    figures = _hook("figures")
    for name, (file, _) in figures.TABLES.items():
        text = figures.on_page_markdown(f"<!-- figures: {name} -->", page=None)
        lines = text.splitlines()
        header = lines[0]
        assert lines[1].startswith("| --- |") and len(lines) > 3, name
        measured = lines[-1]
        assert measured.startswith("*Measured on ") and f"in `bench/results/{file}`" in measured
        assert re.search(r"recorded \d{4}-\d\d-\d\d", measured), name
        # A load column, or the load under the table (or why there is none).
        assert "| load |" in header or " load " in measured.split(f"{file}`;")[1], name


def test_a_table_has_a_row_per_configuration_of_its_record() -> None:
    figures = _hook("figures")
    record = json.loads((ROOT / "bench" / "results" / "thesis_suite.json").read_text())
    text = figures.on_page_markdown("<!-- figures: thesis_suite -->", page=None)
    for name, data in record["configurations"].items():
        (row,) = [line for line in text.splitlines() if line.startswith(f"| {name} |")]
        assert f"| {data['pruned']['score']!r} |" in row


def test_an_unknown_table_or_a_report_outside_the_results_stops_the_build() -> None:
    figures = _hook("figures")
    with pytest.raises(ValueError, match=r"no-such-table -->: no such table"):
        figures.on_page_markdown("<!-- figures: no-such-table -->", page=None)
    with pytest.raises(ValueError, match=r"only a \.md report under bench/results/"):
        figures.on_page_markdown("<!-- include: README.md -->", page=None)


def test_the_formats_section_lists_every_format_page(tmp_path: Path) -> None:
    (tmp_path / "formats").mkdir()
    for name in ("tree.md", "result.md"):
        (tmp_path / "formats" / name).write_text("# A format\n")
    config = {"docs_dir": str(tmp_path), "nav": [{"Home": "index.md"}]}
    _hook("formats_nav").on_config(config)
    assert config["nav"][-1] == {"Formats": ["formats/result.md", "formats/tree.md"]}
