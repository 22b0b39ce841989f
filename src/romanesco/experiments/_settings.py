"""The search settings of the paper's experiments, and their quick versions.

A :class:`Setting` is everything of a search except its actions. The paper's
settings come from the commands in the paper's code repository
(``mmjvanderkuil/discretising-continuous-action-spaces``, README and
``Experiment Analysis/action_exp/*.sh``): depth 2 with up to 3 predicates,
Broccoli's ``--num-iters`` H as ``horizon`` H - 1 (DESIGN section 3.2).
The quick settings are coarse grids and short horizons that run each
experiment in seconds (for CI); they check the machinery, not the paper.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

__all__ = [
    "CHEAP_TREES_GRIDS",
    "FAITHFUL",
    "FAITHFUL_QUICK",
    "PAPER",
    "PAPER_QUICK",
    "Setting",
]


@dataclass(frozen=True, slots=True)
class Setting:
    """A search configuration without its actions: env, horizon, grid, starts, tree size."""

    env: str
    horizon: int
    grid: str
    initial_states: str
    depth: int = 2
    max_nodes: int = 3

    def search_arguments(self) -> dict[str, Any]:
        """Keyword arguments for :func:`romanesco.synthesise` (everything but ``actions``)."""
        return {
            "depth": self.depth,
            "max_nodes": self.max_nodes,
            "grid": self.grid,
            "initial_states": self.initial_states,
            "horizon": self.horizon,
        }

    def replace(self, **changes: Any) -> Setting:
        """A copy with some fields changed."""
        return dataclasses.replace(self, **changes)


# The paper's Table 1 settings (README of the paper's repository: mcc --num-iters 1000,
# penc --num-iters 100 in the experiment scripts, cpc --num-iters 10000).
PAPER: dict[str, Setting] = {
    "broccoli/mcc": Setting("broccoli/mcc", 999, "increment:0.1,0.014", "list:-0.5,0"),
    "broccoli/penc": Setting("broccoli/penc", 99, "increment:0.1,0.1", "list:0.5,0"),
    "broccoli/cpc": Setting(
        "broccoli/cpc", 9999, "increment:0.1,0.1,0.05,0.1", "list:-0.05,0.05,0.05,0.05"
    ),
}

# The cheap-trees sample scripts (2a_mcc.sh) use a finer velocity grid for mcc.
CHEAP_TREES_GRIDS: dict[str, str] = {"broccoli/mcc": "increment:0.1,0.01"}

# Coarse grids, at most 2 predicates, a short cart-pole horizon.
PAPER_QUICK: dict[str, Setting] = {
    "broccoli/mcc": Setting("broccoli/mcc", 999, "increment:0.3,0.035", "list:-0.5,0", 2, 2),
    "broccoli/penc": Setting("broccoli/penc", 99, "increment:0.5,2", "list:0.5,0", 2, 2),
    "broccoli/cpc": Setting(
        "broccoli/cpc", 99, "increment:0.8,0.5,0.2,0.5", "list:-0.05,0.05,0.05,0.05", 2, 2
    ),
}

# The faithful environments, where the teachers are trained: each environment's own
# horizon, the ten gymnasium start states reset(seed=0..9) and grids that keep one search
# at 5 actions within minutes (mcc about 2, cart-pole under 1, Pendulum about 5 on 2 cores).
FAITHFUL: dict[str, Setting] = {
    "MountainCarContinuous-v0": Setting(
        "MountainCarContinuous-v0", 999, "count:9", "gym-seeds:0-9"
    ),
    "Pendulum-v1": Setting("Pendulum-v1", 200, "count:5", "gym-seeds:0-9"),
    "CartPoleContinuous-v1": Setting("CartPoleContinuous-v1", 500, "count:5", "gym-seeds:0-9"),
}

FAITHFUL_QUICK: dict[str, Setting] = {
    env: setting.replace(grid="count:2", initial_states="gym-seeds:0-1", depth=1, max_nodes=1)
    for env, setting in FAITHFUL.items()
}
