"""Writing a :class:`~romanesco.verify.reach.ReachReport`: reach.json, reach.txt, reach.png.

``reach.json`` stores floats as JSON numbers, Python's shortest text that
reads back to the same double (as ``result.json`` does); every file is
written atomically, so a reader never sees a partial one.
"""

from __future__ import annotations

import io
import json
import os
from pathlib import Path

from romanesco._atomic import write_bytes_atomic, write_text_atomic

from .reach import ReachReport

__all__ = ["COLOURS", "reach_png", "write_reach"]

#: Map colour of each verdict.
COLOURS = {"proved": "#2e8b57", "refuted": "#c0392b", "unknown": "#b0b0b0"}


def reach_png(report: ReachReport) -> bytes:
    """A map of the initial box coloured by verdict (two widest dimensions, or a bar in 1-D).

    Boxes that are not proved are drawn at least 0.3 % of an axis wide, so
    that a tiny unknown or refuted region still shows.
    """
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot
    from matplotlib.patches import Patch, Rectangle

    names = report.state_variables
    dims = [i for i in range(len(report.lo)) if report.lo[i] < report.hi[i]]
    dims.sort(key=lambda i: -(report.hi[i] - report.lo[i]))
    figure, axes = pyplot.subplots(figsize=(8, 2.4 if len(dims) < 2 else 6))
    # Proved boxes first; the others on top, at least 0.3 % of an axis wide so they show.
    ordered = sorted(report.boxes, key=lambda box: box.verdict != "proved")
    for box in ordered:
        colour = COLOURS[box.verdict]
        spans = []
        for i in dims[:2]:
            lo, hi = box.lo[i], box.hi[i]
            least = 0.003 * (report.hi[i] - report.lo[i]) if box.verdict != "proved" else 0.0
            if hi - lo < least:
                middle = lo + (hi - lo) / 2
                lo, hi = middle - least / 2, middle + least / 2
            spans.append((lo, hi - lo))
        if len(spans) == 2:
            xy, size = (spans[0][0], spans[1][0]), (spans[0][1], spans[1][1])
        elif spans:
            xy, size = (spans[0][0], 0.0), (spans[0][1], 1.0)
        else:
            xy, size = (0.0, 0.0), (1.0, 1.0)
        # Boxes thinner than a pixel still show: a zero-width edge in the verdict's colour.
        axes.add_patch(Rectangle(xy, *size, facecolor=colour, edgecolor=colour, linewidth=0.3))
        if box.counterexample is not None and dims:
            cy = box.counterexample[dims[1]] if len(dims) >= 2 else 0.5
            axes.plot([box.counterexample[dims[0]]], [cy], "x", color="black", markersize=6)
    if dims:
        axes.set_xlim(report.lo[dims[0]], report.hi[dims[0]])
        axes.set_xlabel(names[dims[0]])
    if len(dims) >= 2:
        axes.set_ylim(report.lo[dims[1]], report.hi[dims[1]])
        axes.set_ylabel(names[dims[1]])
    else:
        axes.set_ylim(0.0, 1.0)
        axes.set_yticks([])
    fixed = ", ".join(f"{names[i]} = {report.lo[i]!r}" for i in range(len(names)) if i not in dims)
    extra = f" (projection of {len(dims)} dimensions)" if len(dims) > 2 else ""
    axes.set_title(
        f"{report.env}: {100 * report.proved_fraction:.5f} % proved{extra}"
        " (boxes not proved drawn at least 0.3 % wide)" + (f"\n{fixed}" if fixed else ""),
        fontsize=10,
    )
    axes.legend(
        handles=[Patch(color=colour, label=verdict) for verdict, colour in COLOURS.items()],
        loc="upper right",
        fontsize=8,
    )
    figure.tight_layout()
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=120)
    pyplot.close(figure)
    return buffer.getvalue()


def write_reach(report: ReachReport, out_dir: str | os.PathLike[str]) -> list[Path]:
    """Write ``reach.json``, ``reach.txt`` and ``reach.png`` into ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / "reach.json", out / "reach.txt", out / "reach.png"]
    png = reach_png(report)
    write_text_atomic(paths[0], json.dumps(report.to_json(), indent=1, allow_nan=False) + "\n")
    write_text_atomic(paths[1], report.text())
    write_bytes_atomic(paths[2], png)
    return paths
