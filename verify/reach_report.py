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

import numpy as np

from romanesco._atomic import write_bytes_atomic, write_text_atomic

from .reach import ReachReport

__all__ = ["COLOURS", "reach_png", "write_reach"]

#: Map colour of each verdict.
COLOURS = {"proved": "#2e8b57", "refuted": "#c0392b", "unknown": "#b0b0b0"}


def reach_png(report: ReachReport) -> bytes:
    """A map of the initial box coloured by verdict (two widest dimensions, or a bar in 1-D).

    Boxes that are not proved are drawn at least 0.3 % of an axis wide, so
    that a tiny unknown or refuted region still shows. Each verdict's boxes
    are one collection of rectangles, drawn at once: a map of a million
    boxes takes seconds, not the minutes one patch a box took.
    """
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot
    from matplotlib.collections import PolyCollection
    from matplotlib.patches import Patch

    names = report.state_variables
    dims = [i for i in range(len(report.lo)) if report.lo[i] < report.hi[i]]
    dims.sort(key=lambda i: -(report.hi[i] - report.lo[i]))
    figure, axes = pyplot.subplots(figsize=(8, 2.4 if len(dims) < 2 else 6))
    # Proved boxes first; the others on top, at least 0.3 % of an axis wide so they show.
    for verdict in ("proved", "unknown", "refuted"):
        boxes = [box for box in report.boxes if box.verdict == verdict]
        if not boxes:
            continue
        corners = np.zeros((len(boxes), 2, 2))  # per box: (x, y) low, then high
        corners[:, 1, :] = 1.0  # a fixed axis spans the plot
        for axis, i in enumerate(dims[:2]):
            lo = np.array([box.lo[i] for box in boxes])
            hi = np.array([box.hi[i] for box in boxes])
            if verdict != "proved":
                least = 0.003 * (report.hi[i] - report.lo[i])
                middle = lo + (hi - lo) / 2
                thin = hi - lo < least
                lo = np.where(thin, middle - least / 2, lo)
                hi = np.where(thin, middle + least / 2, hi)
            corners[:, 0, axis], corners[:, 1, axis] = lo, hi
        (x0, y0), (x1, y1) = corners[:, 0].T, corners[:, 1].T
        polygons = np.stack(
            [np.stack(pair, axis=1) for pair in ((x0, y0), (x1, y0), (x1, y1), (x0, y1))], axis=1
        )
        colour = COLOURS[verdict]
        # Boxes thinner than a pixel still show: a zero-width edge in the verdict's colour.
        axes.add_collection(
            PolyCollection(list(polygons), facecolors=colour, edgecolors=colour, linewidths=0.3)
        )
    points = [box.counterexample for box in report.boxes if box.counterexample is not None]
    if points and dims:
        xs = [point[dims[0]] for point in points]
        ys = [point[dims[1]] if len(dims) >= 2 else 0.5 for point in points]
        axes.plot(xs, ys, "x", color="black", markersize=6, linestyle="none")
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
