"""The README's tour runs as written: every code block, top to bottom, in one fresh folder.

The blocks are read from ``README.md`` between ``## A short tour`` and the
next top-level section: each ``sh`` command (a line, with its ``\\``
continuations) runs in ``bash`` as a user types it, each ``python`` block
as a script, all in one temporary folder in README order, so a command
finds exactly the files that the commands before it wrote. A command exits
0 unless its comment says ``exits N``. The installed ``romanesco`` and
``python`` come first on the ``PATH``, as in the activated ``.venv`` the
README's install makes; the kernel cache is the session's.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"
#: A command's expected exit code, when not 0, is in its comment: ``# exits 1: ...``.
_EXITS = re.compile(r"#.*\bexits (\d+)\b")


@dataclass(frozen=True)
class Step:
    """One command or script of the tour, with the README line it starts on."""

    language: str
    code: str
    line: int

    @property
    def expected_code(self) -> int:
        found = _EXITS.search(self.code) if self.language == "sh" else None
        return int(found.group(1)) if found else 0


def tour_steps(text: str) -> list[Step]:
    """The tour's commands and scripts in README order.

    >>> text = "## A short tour", "```sh", "romanesco a \\\\", "  --b  # exits 1", "```", "## Next"
    >>> [(s.code, s.line, s.expected_code) for s in tour_steps("\\n".join(text))]
    [('romanesco a \\\\\\n  --b  # exits 1', 3, 1)]
    """
    lines = text.splitlines()
    start = lines.index("## A short tour")
    end = next(i for i in range(start + 1, len(lines)) if lines[i].startswith("## "))
    steps: list[Step] = []
    block: list[tuple[int, str]] | None = None
    language = ""
    for number in range(start + 1, end):
        line = lines[number]
        if block is None and line.startswith("```") and line != "```":
            block, language = [], line[3:].strip()
        elif block is not None and line == "```":
            steps.extend(_steps(language, block))
            block = None
        elif block is not None:
            block.append((number + 1, line))
    assert block is None, "a code block of the tour is not closed"
    return steps


def _steps(language: str, block: list[tuple[int, str]]) -> list[Step]:
    if language == "python":
        return [Step("python", "\n".join(line for _, line in block), block[0][0])]
    assert language == "sh", f"a tour block in {language!r}: say how to run it"
    commands: list[Step] = []
    pending: list[str] = []
    for number, line in block:
        if not pending:
            first = number
        pending.append(line)
        if not line.rstrip().endswith("\\"):
            commands.append(Step("sh", "\n".join(pending), first))
            pending = []
    assert not pending, "a command of the tour ends in a continuation"
    return commands


def test_every_block_of_the_tour_is_read() -> None:
    text = README.read_text()
    tour = text[text.index("\n## A short tour\n") :]
    tour = tour[: tour.index("\n## ", 1)]
    fences = [line for line in tour.splitlines() if line.startswith("```")]
    steps = tour_steps(text)
    python = sum(step.language == "python" for step in steps)
    assert len(fences) % 2 == 0 and python == sum(fence == "```python" for fence in fences)
    assert {step.language for step in steps} == {"sh", "python"}
    commands = [step.code.split()[1] for step in steps if step.language == "sh"]
    for command in ("synth", "teacher", "distil", "envs", "export", "replay", "verify"):
        assert command in commands


@pytest.mark.slow
def test_every_command_of_the_tour_runs_as_written(tmp_path: Path) -> None:
    bin_folder = str(Path(sys.executable).parent)
    environment = {
        **os.environ,
        "PATH": f"{bin_folder}{os.pathsep}{os.environ.get('PATH', '')}",
        "PYTHONUNBUFFERED": "1",
    }
    for step in tour_steps(README.read_text()):
        shell = "bash" if step.language == "sh" else sys.executable
        argv = [shell, "-c", step.code]
        done = subprocess.run(
            argv, cwd=tmp_path, env=environment, capture_output=True, text=True,
            stdin=subprocess.DEVNULL, timeout=900, check=False,
        )  # fmt: skip
        assert done.returncode == step.expected_code, (
            f"README.md line {step.line}: {step.code}\nexit {done.returncode}, "
            f"expected {step.expected_code}\n{done.stdout[-3000:]}\n{done.stderr[-3000:]}"
        )
