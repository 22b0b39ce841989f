"""The outcome of a search and its ``romanesco.result/1`` JSON."""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from romanesco._atomic import write_text_atomic
from romanesco.errors import SpecError
from romanesco.search._actions import ActionSet
from romanesco.search._grid import PredicateGrid
from romanesco.search._rules import ALL_RULES, check_rules, rule_bits, rule_names
from romanesco.tree import TreeDocument, dumps_tree

__all__ = ["RESULT_FORMAT", "Result", "SearchConfig", "SearchStats"]

RESULT_FORMAT = "romanesco.result/1"
AGGREGATES = ("min", "mean")


@dataclass(frozen=True, slots=True)
class SearchConfig:
    """Everything that defines a search, enough to run it again.

    ``rules`` is the bit set of pruning rules a pruned search applies
    (:mod:`romanesco.search._rules`; all by default), so that it travels
    with the config to every worker.
    """

    env: str
    grid: PredicateGrid
    actions: ActionSet
    initial_states: tuple[tuple[float, ...], ...]
    initial_states_spec: str | None
    horizon: int
    depth: int
    max_nodes: int
    prune: bool
    aggregate: str = "min"
    rules: int = ALL_RULES

    def __post_init__(self) -> None:
        check_rules(self.rules)
        if self.aggregate not in AGGREGATES:
            raise SpecError(f"aggregate must be one of {AGGREGATES}, got {self.aggregate!r}")
        if not isinstance(self.horizon, int) or self.horizon < 0:
            raise SpecError(f"horizon must be an integer >= 0, got {self.horizon!r}")
        if not self.initial_states:
            raise SpecError("initial_states must name at least one state, got none")

    @property
    def initial_state_array(self) -> np.ndarray:
        return np.array(self.initial_states, dtype=np.float64)

    def to_json(self) -> dict[str, Any]:
        return {
            "env": self.env,
            "grid": self.grid.to_json(),
            "actions": self.actions.to_json(),
            "initial_states": {
                "spec": self.initial_states_spec,
                "states": [list(s) for s in self.initial_states],
            },
            "horizon": self.horizon,
            "depth": self.depth,
            "max_nodes": self.max_nodes,
            "prune": self.prune,
            "aggregate": self.aggregate,
            "rules": list(rule_names(self.rules)),
        }

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> SearchConfig:
        grid = data["grid"]
        actions = data["actions"]
        return cls(
            env=data["env"],
            grid=PredicateGrid(
                tuple(tuple(float(t) for t in f) for f in grid["thresholds"]), spec=grid["spec"]
            ),
            actions=ActionSet(tuple(float(a) for a in actions["values"]), spec=actions["spec"]),
            initial_states=tuple(
                tuple(float(v) for v in s) for s in data["initial_states"]["states"]
            ),
            initial_states_spec=data["initial_states"]["spec"],
            horizon=int(data["horizon"]),
            depth=int(data["depth"]),
            max_nodes=int(data["max_nodes"]),
            prune=bool(data["prune"]),
            aggregate=data["aggregate"],
            # Results written before the rules were configurable applied all of them.
            rules=rule_bits(data["rules"]) if "rules" in data else ALL_RULES,
        )


@dataclass(frozen=True, slots=True)
class SearchStats:
    """What a search did: trees rolled out, rollouts, environment steps, wall seconds."""

    trees_considered: int
    rollouts: int
    env_steps: int
    seconds: float

    def to_json(self) -> dict[str, Any]:
        return {
            "trees_considered": self.trees_considered,
            "rollouts": self.rollouts,
            "env_steps": self.env_steps,
            "seconds": self.seconds,
        }


@dataclass(frozen=True, slots=True)
class Result:
    """The best tree of a search, its score and how it was found.

    ``score`` aggregates ``returns`` (one per initial state); ``goal`` says
    whether the tree reached the goal from every initial state (always False
    for environments without a goal). ``proven_optimal`` is False when the
    search stopped early, for example on Ctrl-C. ``discretiser`` is the record
    of a discretiser that ran searches to choose the actions (cheap trees),
    or None.
    """

    config: SearchConfig
    tree: TreeDocument
    score: float
    goal: bool
    returns: tuple[float, ...]
    reached_goal: tuple[bool, ...]
    proven_optimal: bool
    stats: SearchStats
    version: str
    discretiser: dict[str, Any] | None = None

    def to_json(self) -> dict[str, Any]:
        data = {
            "format": RESULT_FORMAT,
            "version": self.version,
            "env": self.config.env,
            "config": self.config.to_json(),
            "tree": self.tree.to_json(),
            "score": _number(self.score),
            "goal": self.goal,
            "returns": [_number(r) for r in self.returns],
            "reached_goal": list(self.reached_goal),
            "proven_optimal": self.proven_optimal,
            "stats": self.stats.to_json(),
        }
        if self.discretiser is not None:
            data["discretiser"] = self.discretiser
        return data

    def dumps(self) -> str:
        return json.dumps(self.to_json(), indent=2, allow_nan=False)

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> Result:
        if not isinstance(data, dict) or data.get("format") != RESULT_FORMAT:
            found = data.get("format") if isinstance(data, dict) else type(data).__name__
            raise SpecError(f"result must have format {RESULT_FORMAT!r}, got {found!r}")
        stats = data["stats"]
        discretiser = data.get("discretiser")
        if discretiser is not None and not isinstance(discretiser, dict):
            raise SpecError(f"result discretiser must be an object, got {discretiser!r}")
        return cls(
            config=SearchConfig.from_json(data["config"]),
            tree=TreeDocument.from_json(data["tree"]),
            score=_from_number(data["score"]),
            goal=bool(data["goal"]),
            returns=tuple(_from_number(r) for r in data["returns"]),
            reached_goal=tuple(bool(g) for g in data["reached_goal"]),
            proven_optimal=bool(data["proven_optimal"]),
            stats=SearchStats(
                int(stats["trees_considered"]),
                int(stats["rollouts"]),
                int(stats["env_steps"]),
                float(stats["seconds"]),
            ),
            version=str(data["version"]),
            discretiser=discretiser,
        )

    @classmethod
    def read(cls, path: str | os.PathLike[str]) -> Result:
        return cls.from_json(json.loads(Path(path).read_text(encoding="utf-8")))

    def write(self, out_dir: str | os.PathLike[str]) -> tuple[Path, Path]:
        """Write ``result.json`` and ``tree.json`` into ``out_dir``, each atomically."""
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        tree_path, result_path = out / "tree.json", out / "result.json"
        write_text_atomic(tree_path, dumps_tree(self.tree) + "\n")
        write_text_atomic(result_path, self.dumps() + "\n")
        return result_path, tree_path


def _number(value: float) -> float | str:
    # JSON has no NaN or infinities; a diverging environment can produce them.
    return value if math.isfinite(value) else repr(value)


def _from_number(value: float | str) -> float:
    return float(value)
