"""The outcome of a search and its ``romanesco.result/1`` JSON."""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from romanesco._atomic import write_folder
from romanesco.errors import DocumentError, ResultFormatError, RomanescoError, SpecError
from romanesco.search._actions import ActionSet
from romanesco.search._grid import PredicateGrid
from romanesco.search._rollout import aggregate
from romanesco.search._rules import ALL_RULES, check_rules, rule_bits, rule_names
from romanesco.tree import TreeDocument, dumps_tree

if TYPE_CHECKING:
    from romanesco._documents import Reader

# Reading documents (romanesco._documents) is imported where a document is read: a search
# that writes its result never does.

__all__ = ["RESULT_FORMAT", "Result", "SearchConfig", "SearchStats"]

RESULT_FORMAT = "romanesco.result/1"
AGGREGATES = ("min", "mean")
_CONFIG_KEYS = (
    "env", "grid", "actions", "initial_states", "horizon", "depth", "max_nodes", "prune",
    "aggregate",
)  # fmt: skip
_RESULT_KEYS = (
    "format", "version", "env", "config", "tree", "score", "goal", "returns", "reached_goal",
    "proven_optimal", "stats",
)  # fmt: skip
_STATS_KEYS = ("trees_considered", "rollouts", "env_steps", "seconds")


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
    def from_json(cls, data: object, reader: Reader | None = None, path: str = "$") -> SearchConfig:
        """Read :meth:`to_json`'s output strictly; ``reader`` names the document in errors.

        Raises
        ------
        ResultFormatError
            (or ``reader``'s error) naming the JSON path of the first bad value.
        """
        from romanesco._documents import Reader

        reader = reader or Reader(ResultFormatError, "search config")
        config = reader.fields(data, path, required=_CONFIG_KEYS, optional=("rules",))
        grid = reader.fields(config["grid"], f"{path}.grid", required=("spec", "thresholds"))
        thresholds = reader.array(grid["thresholds"], f"{path}.grid.thresholds")
        actions = reader.fields(config["actions"], f"{path}.actions", required=("spec", "values"))
        states = reader.fields(
            config["initial_states"], f"{path}.initial_states", required=("spec", "states")
        )
        rows = reader.array(states["states"], f"{path}.initial_states.states", non_empty=True)
        aggregate = reader.string(config["aggregate"], f"{path}.aggregate")
        if aggregate not in AGGREGATES:
            raise reader.fail(
                f"{path}.aggregate", f"must be one of {AGGREGATES}, got {aggregate!r}"
            )
        parts: dict[str, Any] = {}
        for key, make in (
            (
                "grid",
                lambda: PredicateGrid(
                    tuple(
                        reader.numbers(values, f"{path}.grid.thresholds[{i}]")
                        for i, values in enumerate(thresholds)
                    ),
                    spec=reader.optional_string(grid["spec"], f"{path}.grid.spec"),
                ),
            ),
            (
                "actions",
                lambda: ActionSet(
                    reader.numbers(actions["values"], f"{path}.actions.values"),
                    spec=reader.optional_string(actions["spec"], f"{path}.actions.spec"),
                ),
            ),
        ):
            try:
                parts[key] = make()
            except SpecError as error:
                if isinstance(error, DocumentError):
                    raise
                raise reader.fail(f"{path}.{key}", str(error)) from None
        return cls(
            env=reader.string(config["env"], f"{path}.env"),
            grid=parts["grid"],
            actions=parts["actions"],
            initial_states=tuple(
                reader.numbers(row, f"{path}.initial_states.states[{i}]")
                for i, row in enumerate(rows)
            ),
            initial_states_spec=reader.optional_string(
                states["spec"], f"{path}.initial_states.spec"
            ),
            horizon=reader.integer(config["horizon"], f"{path}.horizon", minimum=0),
            depth=reader.integer(config["depth"], f"{path}.depth", minimum=0),
            max_nodes=reader.integer(config["max_nodes"], f"{path}.max_nodes", minimum=0),
            prune=reader.boolean(config["prune"], f"{path}.prune"),
            aggregate=aggregate,
            # Results written before the rules were configurable applied all of them.
            rules=(
                _read_rules(reader, config["rules"], f"{path}.rules")
                if "rules" in config
                else ALL_RULES
            ),
        )


def _read_rules(reader: Reader, value: object, path: str) -> int:
    """The bit set of a config's ``rules``: a list of rule names."""
    names = [
        reader.string(name, f"{path}[{i}]") for i, name in enumerate(reader.array(value, path))
    ]
    try:
        return rule_bits(names)
    except SpecError as error:
        raise reader.fail(path, str(error)) from None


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
    def from_json(cls, data: object, *, name: str = "result") -> Result:
        """Read a ``romanesco.result/1`` document strictly; ``name`` starts every message.

        Every key must be present with its type (no extra key), and the
        document must agree with itself: one return and goal flag per
        initial state, the score the aggregate of the returns, the goal flag
        true exactly when every initial state reached the goal.

        Raises
        ------
        ResultFormatError
            Naming the JSON path of the first bad value.

        Examples
        --------
        >>> Result.from_json({"format": "romanesco.result/1"})
        Traceback (most recent call last):
        ...
        romanesco.errors.ResultFormatError: result: $: missing key 'version'
        """
        from romanesco._documents import Reader, check_format, show

        reader = Reader(ResultFormatError, name)
        check_format(reader, data, RESULT_FORMAT)
        document = reader.fields(data, "$", required=_RESULT_KEYS, optional=("discretiser",))
        config = SearchConfig.from_json(document["config"], reader, "$.config")
        env = reader.string(document["env"], "$.env")
        if env != config.env:
            raise reader.fail("$.env", f"must be the config's env {config.env!r}, got {env!r}")
        try:
            tree = TreeDocument.from_json(document["tree"])
        except RomanescoError as error:
            raise reader.fail("$.tree", str(error)) from None
        n = len(config.initial_states)
        returns = tuple(
            reader.number_or_nonfinite(value, f"$.returns[{i}]")
            for i, value in enumerate(_count(reader, document["returns"], "$.returns", n))
        )
        reached = tuple(
            reader.boolean(value, f"$.reached_goal[{i}]")
            for i, value in enumerate(_count(reader, document["reached_goal"], "$.reached_goal", n))
        )
        score = reader.number_or_nonfinite(document["score"], "$.score")
        expected = aggregate(np.array(returns), config.aggregate == "mean")
        if not (score == expected or (math.isnan(score) and math.isnan(expected))):
            raise reader.fail(
                "$.score",
                f"must be the {config.aggregate} of the returns, {expected!r}, got {score!r}",
            )
        goal = reader.boolean(document["goal"], "$.goal")
        if goal != all(reached):
            raise reader.fail(
                "$.goal",
                f"must say whether every reached_goal is true ({all(reached)}), got {goal}",
            )
        stats = reader.fields(document["stats"], "$.stats", required=_STATS_KEYS)
        discretiser = document.get("discretiser")
        if discretiser is not None and not isinstance(discretiser, dict):
            raise reader.fail("$.discretiser", f"must be an object, got {show(discretiser)}")
        return cls(
            config=config,
            tree=tree,
            score=score,
            goal=goal,
            returns=returns,
            reached_goal=reached,
            proven_optimal=reader.boolean(document["proven_optimal"], "$.proven_optimal"),
            stats=SearchStats(
                reader.integer(stats["trees_considered"], "$.stats.trees_considered", minimum=0),
                reader.integer(stats["rollouts"], "$.stats.rollouts", minimum=0),
                reader.integer(stats["env_steps"], "$.stats.env_steps", minimum=0),
                reader.number(stats["seconds"], "$.stats.seconds"),
            ),
            version=reader.string(document["version"], "$.version"),
            discretiser=discretiser,
        )

    @classmethod
    def read(cls, path: str | os.PathLike[str]) -> Result:
        """Read and check a ``result.json`` (see :meth:`from_json`); errors name the file."""
        from romanesco._documents import load

        reader, data = load(path, RESULT_FORMAT, ResultFormatError, "result")
        return cls.from_json(data, name=reader.name)

    def files(self) -> dict[str, bytes]:
        """``result.json`` and ``tree.json``: the files :meth:`write` writes, by name."""
        return {
            "tree.json": (dumps_tree(self.tree) + "\n").encode("utf-8"),
            "result.json": (self.dumps() + "\n").encode("utf-8"),
        }

    def write(self, out_dir: str | os.PathLike[str]) -> tuple[Path, Path]:
        """Write ``result.json`` and ``tree.json`` into ``out_dir`` as one unit.

        With a manifest of their digests (:func:`romanesco._atomic.write_folder`):
        a reader never sees this tree beside another search's result.
        """
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        write_folder(out, self.files())
        return out / "result.json", out / "tree.json"


def _number(value: float) -> float | str:
    # JSON has no NaN or infinities; a diverging environment can produce them.
    return value if math.isfinite(value) else repr(value)


def _count(reader: Reader, value: object, path: str, n: int) -> list[Any]:
    items = reader.array(value, path)
    if len(items) != n:
        raise reader.fail(path, f"must hold one value per initial state ({n}), got {len(items)}")
    return items
