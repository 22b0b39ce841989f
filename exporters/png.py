"""The ``png`` target: a drawing of the tree, made with matplotlib (Agg, no system binary).

Leaves are spread evenly left to right, each split centred over its
children, one row per depth. Boxes show ``name <= t`` and the actions with
the same exact text as the DOT target; the left edge of a split is ``yes``,
the right one ``no`` (NaN included).
"""

from __future__ import annotations

import io

from romanesco.tree import Leaf, TreeDocument

from ._target import ExportOptions, Target
from ._walk import tree_graph
from .dot import node_label

__all__ = ["TARGET", "render_png"]

_MAX_WIDTH_INCHES = 48.0


def render_png(document: TreeDocument, options: ExportOptions) -> bytes:
    """Return the PNG bytes of the drawing."""
    # Imported here: matplotlib is slow to import and only this target needs it.
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    graph = tree_graph(document.root)
    x: list[float] = [0.0] * len(graph.nodes)
    children: dict[int, list[int]] = {}
    for edge in graph.edges:
        children.setdefault(edge.parent, []).append(edge.child)
    leaves = [number for number, node in enumerate(graph.nodes) if isinstance(node, Leaf)]
    for order, number in enumerate(leaves):
        x[number] = float(order)
    for number in reversed(range(len(graph.nodes))):  # children come after parents in preorder
        if number in children:
            x[number] = sum(x[child] for child in children[number]) / len(children[number])
    depth = max(graph.depths)
    width = min(_MAX_WIDTH_INCHES, max(4.0, 1.9 * len(leaves)))
    height = max(2.0, 1.3 * (depth + 1))
    font = max(5.0, min(10.0, 10.0 * width / (1.9 * len(leaves))))

    figure = Figure(figsize=(width, height), dpi=100)
    FigureCanvasAgg(figure)
    axes = figure.add_axes((0.0, 0.0, 1.0, 1.0))
    axes.set_xlim(-0.6, len(leaves) - 0.4)
    axes.set_ylim(-depth - 0.5, 0.5)
    axes.axis("off")
    for edge in graph.edges:
        start = (x[edge.parent], -graph.depths[edge.parent])
        end = (x[edge.child], -graph.depths[edge.child])
        axes.plot([start[0], end[0]], [start[1], end[1]], color="0.4", linewidth=1.0, zorder=1)
        axes.text(
            (start[0] + end[0]) / 2,
            (start[1] + end[1]) / 2,
            "yes" if edge.le else "no",
            fontsize=font * 0.85,
            ha="center",
            va="center",
            color="0.3",
            parse_math=False,
            bbox={"boxstyle": "round,pad=0.1", "facecolor": "white", "edgecolor": "none"},
            zorder=2,
        )
    for number, node in enumerate(graph.nodes):
        leaf = isinstance(node, Leaf)
        axes.text(
            x[number],
            -graph.depths[number],
            node_label(document, node, full_names=True),
            fontsize=font,
            ha="center",
            va="center",
            parse_math=False,
            bbox={
                "boxstyle": "round,pad=0.4" if leaf else "square,pad=0.4",
                "facecolor": "#e8f2e0" if leaf else "#f4f4f4",
                "edgecolor": "#4a7a3a" if leaf else "0.3",
            },
            zorder=3,
        )
    buffer = io.BytesIO()
    # No Software entry, so the same tree gives the same bytes.
    figure.savefig(buffer, format="png", metadata={"Software": None})
    return buffer.getvalue()


TARGET = Target(
    name="png",
    description="PNG drawing of the tree (matplotlib)",
    suffix=".png",
    render=render_png,
    binary=True,
)
