"""A search space's size and the memory it needs, computed from the specs before building it.

``grid="increment:1e-12"`` would build trillions of thresholds and
``depth=50`` lists every tree shape of up to 2**50 - 1 splits before the
first tree is rolled out. :func:`estimate` reads the sizes from the spec
strings (never building a grid or an action set), so that
:func:`~romanesco.search.resolve_config` (and with it
:func:`romanesco.synthesise` and ``romanesco synth``) refuses what cannot
fit in memory, naming the parameter to change, and the command line states
the size of what is merely long.

The memory figure is an estimate of what the Python objects of the grid,
the action set, the tree shapes and the search's blocks take (about 120
bytes per threshold or action, 200 bytes per shape plus 16 per split, 250
per block); the kernel's own buffers are capped by its limits.

Examples
--------
>>> from romanesco.envs import make
>>> budget = estimate(make("broccoli/mcc").spec, grid="count:9", actions=3, depth=2,
...                   max_nodes=3)
>>> budget.thresholds, budget.shapes, budget.blocks, budget.trees
((9, 9), 5, 19, 490053)
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import NamedTuple

from romanesco.envs import EnvSpec
from romanesco.errors import SpecError
from romanesco.search._actions import parse_parameters
from romanesco.search._grid import PredicateGrid

__all__ = [
    "Budget",
    "action_count",
    "available_memory",
    "check_size",
    "estimate",
    "refuse_if_too_big",
]

_BYTES_PER_VALUE = 120
_BYTES_PER_SHAPE = 200
_BYTES_PER_SPLIT = 16
_BYTES_PER_BLOCK = 250
# Shapes are counted exactly up to this many splits; a larger limit counts as "at least".
_COUNTED_SPLITS = 64


class Budget(NamedTuple):
    """Sizes of a search space: thresholds per feature, actions, shapes, blocks, trees, bytes.

    ``at_least`` is True when the shapes (and so everything after) were
    counted only up to :data:`_COUNTED_SPLITS` splits. (A named tuple: its
    class is made in a sixth of a frozen dataclass's time, at every start.)
    """

    thresholds: tuple[int, ...]
    actions: int
    shapes: int
    blocks: int
    trees: int
    at_least: bool

    @property
    def grid_bytes(self) -> int:
        return _BYTES_PER_VALUE * sum(self.thresholds)

    @property
    def action_bytes(self) -> int:
        return _BYTES_PER_VALUE * self.actions

    @property
    def space_bytes(self) -> int:
        """Memory of the shapes and blocks the search lists."""
        return _BYTES_PER_SHAPE * self.shapes + _BYTES_PER_BLOCK * self.blocks

    @property
    def bytes(self) -> int:
        return self.grid_bytes + self.action_bytes + self.space_bytes

    def describe(self) -> str:
        """``search space: 490,053 trees (5 shapes, 19 blocks), about 8.27 kB of memory``."""
        more = "at least " if self.at_least else ""
        return (
            f"search space: {more}{_count(self.trees)} trees ({more}{_count(self.shapes)} "
            f"shapes, {_count(self.blocks)} blocks), about {_bytes(self.bytes)} of memory"
        )


def action_count(spec: str) -> int | None:
    """The number of actions a static discretiser spec gives, without building them (or None)."""
    name, _, body = spec.partition(":")
    if name == "list":
        return len(body.split(","))
    if name in ("uniform", "geo-progression", "geo-recession"):
        try:
            return int(parse_parameters(spec, body, positional="n").get("n", ""))
        except (SpecError, ValueError):
            return None
    return None


def _threshold_counts(env: EnvSpec, grid: str | PredicateGrid) -> tuple[int, ...] | None:
    """Thresholds per feature of a grid (of a spec, an upper bound), or None if it cannot tell."""
    if isinstance(grid, PredicateGrid):
        return tuple(len(values) for values in grid.thresholds)
    kind, _, body = grid.partition(":")
    n = len(env.features)
    if kind == "list":
        chunks = body.split(";")
        return (
            tuple(len(c.split(",")) if c.strip() else 0 for c in chunks)
            if len(chunks) == n
            else None
        )
    parts = body.split(",")
    parts = parts * n if len(parts) == 1 else parts
    if kind not in ("increment", "count") or len(parts) != n:
        return None
    try:
        values = [float(part) for part in parts]
    except ValueError:
        return None
    if not all(math.isfinite(v) and v >= 0 for v in values):
        return None
    counts = []
    for (low, high), value in zip(env.ranges, values, strict=True):
        if kind == "count":
            counts.append(int(value))
        elif value == 0 or not (math.isfinite(low) and math.isfinite(high)):
            counts.append(0)
        else:
            counts.append(math.floor((high - low) / value))
    return tuple(counts)


def _shape_counts(depth: int, max_nodes: int) -> tuple[list[int], bool]:
    """Shapes of depth <= ``depth`` by number of splits (0..), and whether the list is cut short."""
    limit = min(max_nodes, 2 ** min(depth, 64) - 1)
    counted = min(limit, _COUNTED_SPLITS)
    by_size = [1] + [0] * counted  # depth 0: the leaf alone
    for _ in range(min(depth, 64)):
        deeper = [1] + [0] * counted
        for n in range(1, counted + 1):
            deeper[n] = sum(by_size[k] * by_size[n - 1 - k] for k in range(n))
        by_size = deeper
    return by_size, limit > counted


def estimate(
    env: EnvSpec,
    *,
    grid: str | PredicateGrid,
    actions: int | None,
    depth: int,
    max_nodes: int | None,
) -> Budget | None:
    """The sizes of the space the specs name (None when a spec does not parse: the search says why).

    ``actions`` is the number of actions (None for a searching discretiser:
    one is assumed). ``max_nodes`` None means a full tree.
    """
    thresholds = _threshold_counts(env, grid) if isinstance(grid, str | PredicateGrid) else None
    if thresholds is None or depth < 0 or (max_nodes is not None and max_nodes < 0):
        return None
    n_actions = 1 if actions is None or actions < 1 else actions
    usable = sum(1 for t in thresholds if t > 0)
    total = sum(thresholds)
    limit = 2 ** min(depth, 64) - 1 if max_nodes is None else max_nodes
    by_size, cut = _shape_counts(depth, limit if usable else 0)
    shapes = sum(by_size)
    blocks = sum(count * usable**n for n, count in enumerate(by_size))
    trees = sum(count * total**n * n_actions ** (n + 1) for n, count in enumerate(by_size))
    return Budget(thresholds, n_actions, shapes, blocks, trees, cut)


def available_memory() -> int | None:
    """Bytes of memory available now (``MemAvailable`` of ``/proc/meminfo``), None if unknown."""
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        return None
    return None


def check_size(
    env: EnvSpec,
    *,
    grid: str | PredicateGrid,
    actions: str | int | None,
    depth: int,
    max_nodes: int | None,
) -> Budget | None:
    """:func:`estimate` from specs (or sizes), then :func:`refuse_if_too_big`.

    ``actions`` is a static action spec, a number of actions or None (a
    searching discretiser: one action is assumed).
    """
    count = action_count(actions) if isinstance(actions, str) else actions
    budget = estimate(env, grid=grid, actions=count, depth=depth, max_nodes=max_nodes)
    if budget is not None:
        refuse_if_too_big(budget, grid=grid, actions=actions, depth=depth)
    return budget


def refuse_if_too_big(
    budget: Budget, *, grid: str | PredicateGrid, actions: str | int | None, depth: int
) -> None:
    """SpecError naming the size and the parameter to change when the space cannot fit."""
    available = available_memory()
    if available is None or budget.bytes <= available:
        return
    have = f"{_bytes(available)} is available"
    biggest = max(budget.grid_bytes, budget.action_bytes, budget.space_bytes)
    if biggest == budget.grid_bytes:
        counts = ", ".join(_count(t) for t in budget.thresholds)
        raise SpecError(
            f"grid {_spec(grid)} gives {counts} thresholds per feature, about "
            f"{_bytes(budget.grid_bytes)} of memory; {have}: choose a coarser grid",
            parameter="grid",
        )
    if biggest == budget.action_bytes:
        raise SpecError(
            f"actions {_spec(actions)} gives {_count(budget.actions)} actions, about "
            f"{_bytes(budget.action_bytes)} of memory; {have}: choose fewer actions",
            parameter="actions",
        )
    more = "at least " if budget.at_least else ""
    raise SpecError(
        f"depth {depth} gives {more}{_count(budget.shapes)} tree shapes and "
        f"{more}{_count(budget.blocks)} blocks to list, about {more}{_bytes(budget.space_bytes)} "
        f"of memory; {have}: lower the depth or the maximum number of splits",
        parameter="depth",
    )


def _spec(value: object) -> str:
    """A spec as the user gave it; a built grid or a count as what it is."""
    return repr(value) if isinstance(value, str) else f"of {type(value).__name__}"


def _count(n: int) -> str:
    return f"{n:,}" if n < 10**15 else f"{float(n):.3g}"


def _bytes(n: int) -> str:
    value = float(n)
    for unit in ("B", "kB", "MB", "GB", "TB", "PB", "EB"):
        if value < 1000:
            return f"{value:.3g} {unit}"
        value /= 1000
    return f"{value:.3g} ZB"
