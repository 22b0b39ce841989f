"""What an experiment produces (CSV, Markdown, PNG plots, result files) and how it is written."""

from __future__ import annotations

import csv
import glob
import io
import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from romanesco._atomic import write_bytes_atomic
from romanesco.search import Progress

__all__ = ["Hooks", "Report", "csv_text", "markdown_table", "number"]


@dataclass(frozen=True, slots=True)
class Hooks:
    """Where an experiment reports what it does: the searches' progress and each stage's name."""

    progress: Callable[[Progress], None] | None = None
    stage: Callable[[str], None] | None = None

    def enter(self, text: str) -> None:
        """Name the stage that starts now."""
        if self.stage is not None:
            self.stage(text)


@dataclass(frozen=True, slots=True)
class Report:
    """An experiment's outputs, all in memory until :meth:`write`.

    ``failures`` lists the checks that failed (the command exits 1 when it is
    not empty); ``files`` maps file names to their bytes (the CSV, the
    Markdown, the plots, result JSON files).
    """

    name: str
    columns: tuple[str, ...]
    rows: tuple[dict[str, Any], ...]
    markdown: str
    plots: dict[str, bytes] = field(default_factory=dict)
    extra: dict[str, str] = field(default_factory=dict)
    failures: tuple[str, ...] = ()

    @property
    def files(self) -> dict[str, bytes]:
        files = {
            f"{self.name}.csv": csv_text(self.columns, self.rows).encode("utf-8"),
            f"{self.name}.md": self.markdown.encode("utf-8"),
        }
        files.update(self.plots)
        files.update({name: text.encode("utf-8") for name, text in self.extra.items()})
        return files

    def write(self, out_dir: str | os.PathLike[str]) -> list[Path]:
        """Write every file into ``out_dir`` (created), each atomically; the paths written.

        The plots and result files an earlier run of the same experiment left
        there (``NAME-*.png``, ``NAME-*.json``: of other environments, say)
        are removed, so that the folder holds this run's files only.

        >>> import tempfile
        >>> out = Path(tempfile.mkdtemp())
        >>> _ = Report("exp9", ("a",), (), "", plots={"exp9-old.png": b""}).write(out)
        >>> [p.name for p in Report("exp9", ("a",), (), "").write(out)], sorted(os.listdir(out))
        (['exp9.csv', 'exp9.md'], ['exp9.csv', 'exp9.md'])
        """
        files = self.files  # render everything before the first file is written
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        paths = []
        for name, data in files.items():
            path = out / name
            write_bytes_atomic(path, data)
            paths.append(path)
        for stale in out.glob(f"{glob.escape(self.name)}-*"):
            if stale.suffix in (".png", ".json") and stale.name not in files and stale.is_file():
                stale.unlink()
        return paths


def csv_text(columns: Sequence[str], rows: Sequence[dict[str, Any]]) -> str:
    """The rows as CSV text with a header; missing cells are empty."""
    stream = io.StringIO()
    writer = csv.DictWriter(stream, fieldnames=list(columns), lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({key: _cell(row.get(key)) for key in columns})
    return stream.getvalue()


def _cell(value: Any) -> Any:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)
    return value


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    """A GitHub Markdown table."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(cell) for cell in row) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def number(value: float | int | None, digits: int = 6) -> str:
    """A short human-readable number for the Markdown tables (the CSV keeps every digit)."""
    if value is None:
        return "-"
    if isinstance(value, int):
        return f"{value:,}"
    if not math.isfinite(value):
        return repr(value)
    if value != 0 and (abs(value) >= 1e7 or abs(value) < 1e-3):
        return f"{value:.3g}"
    return f"{value:.{digits}g}"
