"""PNG plots with matplotlib's Agg backend (no display needed), returned as bytes."""

from __future__ import annotations

import io
from collections.abc import Sequence

import matplotlib

matplotlib.use("Agg")  # before pyplot: no display, same output everywhere

from matplotlib import pyplot as plt
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

__all__ = ["Series", "bar_chart", "line_panels"]

Series = tuple[str, Sequence[float], Sequence[float | None], str]  # label, x, y, line style


def _png(figure: Figure) -> bytes:
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=100)
    plt.close(figure)
    return buffer.getvalue()


def line_panels(
    title: str, xlabel: str, panels: Sequence[tuple[str, Sequence[Series]]], *, log: bool = True
) -> bytes:
    """One row of panels, each ``(ylabel, series)``; missing points (None) are left out."""
    figure, axes = plt.subplots(1, len(panels), figsize=(5 * len(panels), 4), squeeze=False)
    for axis, (ylabel, series) in zip(axes[0], panels, strict=True):
        for label, xs, ys, style in series:
            points = [(x, y) for x, y in zip(xs, ys, strict=True) if y is not None]
            if points:
                axis.plot([p[0] for p in points], [p[1] for p in points], style, label=label)
        axis.set_xlabel(xlabel)
        axis.set_ylabel(ylabel)
        axis.xaxis.set_major_locator(MaxNLocator(integer=True))
        if log:
            axis.set_yscale("log")
        axis.grid(True, alpha=0.3)
        axis.legend(fontsize="small")
    figure.suptitle(title)
    figure.tight_layout()
    return _png(figure)


def bar_chart(
    title: str,
    groups: Sequence[str],
    bars: Sequence[tuple[str, Sequence[float | None]]],
    ylabel: str,
    *,
    log: bool = False,
    reference: float | None = None,
    reference_label: str = "",
) -> bytes:
    """Grouped bars: one group per label in ``groups``, one bar per ``(label, values)``."""
    figure, axis = plt.subplots(figsize=(max(5.0, 1.2 * len(groups) * len(bars)), 4))
    width = 0.8 / max(len(bars), 1)
    for index, (label, values) in enumerate(bars):
        xs = [g + index * width for g, v in enumerate(values) if v is not None]
        ys = [v for v in values if v is not None]
        axis.bar(xs, ys, width, label=label)
    if reference is not None:
        axis.axhline(reference, color="black", linestyle="--", label=reference_label)
    axis.set_xticks([g + width * (len(bars) - 1) / 2 for g in range(len(groups))], list(groups))
    axis.set_ylabel(ylabel)
    if log:
        axis.set_yscale("log")
    axis.legend(fontsize="small")
    axis.set_title(title)
    figure.tight_layout()
    return _png(figure)
