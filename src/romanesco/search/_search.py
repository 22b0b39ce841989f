"""The naive search (the oracle) and the pruned search.

Both walk the canonical order of :mod:`romanesco.search._space` and keep
the first tree that no later tree beats, so they return the same tree.
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from romanesco import __version__
from romanesco.envs import Environment, KernelEnvironment
from romanesco.errors import RomanescoError
from romanesco.search import _kernel
from romanesco.search._result import Result, SearchConfig, SearchStats
from romanesco.search._rollout import aggregate, evaluate, evaluate_block, first_best
from romanesco.search._space import SearchSpace, Shape
from romanesco.tree import Node, TreeDocument

__all__ = ["Progress", "SearchInterrupted", "search_naive", "search_pruned"]

# Trees per naive batch: large enough for numpy to pay off, small enough for memory.
_NAIVE_BATCH = 4096
# The pruned search returns to Python about this often (seconds), for progress and Ctrl-C.
_CHUNK_SECONDS = 0.2


@dataclass(frozen=True, slots=True)
class Progress:
    """A progress report: trees rolled out so far out of the space's size, best score, seconds."""

    trees_considered: int
    space_size: int
    best_score: float | None
    seconds: float


ProgressCallback = Callable[[Progress], None]


class SearchInterrupted(KeyboardInterrupt):
    """Ctrl-C stopped a search; ``result`` is the best tree found so far (or None).

    It is a :class:`KeyboardInterrupt`, so code that does not catch it stops
    as on any Ctrl-C.
    """

    def __init__(self, result: Result | None) -> None:
        super().__init__("search interrupted")
        self.result = result


@dataclass(slots=True)
class _Best:
    goal: bool
    score: float
    shape: Shape
    features: tuple[int, ...]
    thresholds: tuple[float, ...]
    actions: tuple[float, ...]

    def tree(self) -> Node:
        return self.shape.build(self.features, self.thresholds, self.actions)


def search_naive(
    env: Environment,
    config: SearchConfig,
    *,
    progress: ProgressCallback | None = None,
    scores: list[tuple[bool, float]] | None = None,
) -> Result:
    """Roll out every tree of the space and keep the first best one.

    Written for clarity: it is the oracle the pruned search is tested against.
    ``scores``, if given, receives ``(goal, score)`` of every tree in order.
    """
    space = _space(config)
    initial = config.initial_state_array
    mean = config.aggregate == "mean"
    best: _Best | None = None
    trees = steps = 0
    size = space.count()
    start = time.perf_counter()
    for shape in space.shapes:
        for features in space.feature_assignments(shape):
            grids = [config.grid.thresholds[f] for f in features]
            combos = itertools.product(
                itertools.product(config.actions.values, repeat=shape.n_leaves),
                itertools.product(*grids),
            )
            while batch := list(itertools.islice(combos, _NAIVE_BATCH)):
                actions = np.array([a for a, _ in batch], dtype=np.float64)
                thresholds = np.array([t for _, t in batch], dtype=np.float64).reshape(
                    len(batch), shape.size
                )
                evaluation = evaluate_block(
                    env, shape, features, thresholds, actions, initial, config.horizon
                )
                block_scores = [aggregate(row, mean) for row in evaluation.returns]
                goals = [bool(row.all()) and env.spec.goal for row in evaluation.terminated]
                if scores is not None:
                    scores.extend(zip(goals, block_scores, strict=True))
                i = first_best(block_scores, goals)
                if best is None or _kernel.better(goals[i], block_scores[i], best.goal, best.score):
                    best = _Best(
                        goals[i],
                        block_scores[i],
                        shape,
                        features,
                        tuple(batch[i][1]),
                        tuple(batch[i][0]),
                    )
                trees += len(batch)
                steps += evaluation.steps
                if progress is not None:
                    progress(Progress(trees, size, best.score, time.perf_counter() - start))
    assert best is not None  # every space holds the single-leaf trees
    stats = SearchStats(trees, trees * len(initial), steps, time.perf_counter() - start)
    return _result(env, config, best, stats, proven_optimal=True)


def search_pruned(
    env: Environment,
    config: SearchConfig,
    *,
    progress: ProgressCallback | None = None,
    scores: list[tuple[bool, float]] | None = None,
) -> Result:
    """Broccoli's search with trace-based threshold pruning (``config.prune``).

    Built-in environments run the numba-compiled kernel; any other
    :class:`Environment` runs the same algorithm as plain Python. With
    ``config.prune`` False every tree is rolled out (the paper's naive search,
    compiled). Ctrl-C raises :class:`SearchInterrupted` with the best tree so far.
    ``scores``, if given, receives ``(goal, score)`` of every tree rolled out
    to the end (not those the return bound abandoned), in order (for tests of
    the pruning rules; it needs memory for the whole space).
    """
    space = _space(config)
    initial = np.ascontiguousarray(config.initial_state_array)
    grid_values, grid_sizes = config.grid.padded()
    action_values = np.array(config.actions.values, dtype=np.float64)
    run, kernels = _kernels(env)
    incumbent = np.zeros(3)
    stats = np.zeros(3, dtype=np.int64)
    size = space.count()
    recorded = np.zeros((size if scores is not None else 0, 2))
    best: _Best | None = None
    start = time.perf_counter()
    interrupted = False
    try:
        for shape in space.shapes:
            le = np.array(shape.le, dtype=np.int64)
            gt = np.array(shape.gt, dtype=np.int64)
            best_codes = np.zeros(1 + shape.size, dtype=np.int64)
            n_codes = len(action_values) ** shape.n_leaves
            for features in space.feature_assignments(shape):
                feature_array = np.array(features, dtype=np.int64)
                memo = _kernel.new_memo(
                    shape.size, feature_array, grid_sizes, initial, config.horizon
                )
                code, chunk = 0, 1
                while code < n_codes:
                    stop = min(n_codes, code + chunk)
                    began = time.perf_counter()
                    improved = run(
                        kernels[0], kernels[1], kernels[2], kernels[3],
                        initial, config.horizon, env.spec.goal, config.aggregate == "mean",
                        le, gt, feature_array, grid_values, grid_sizes, action_values,
                        code, stop, config.prune, incumbent, best_codes, stats, recorded,
                        incumbent, _kernel.reward_bounds(env, action_values), _kernel.RULES,
                        *memo,
                    )  # fmt: skip
                    if improved:
                        best = _decode(incumbent, shape, features, best_codes, config)
                    code = stop
                    took = time.perf_counter() - began
                    chunk = max(1, int(chunk * min(4.0, _CHUNK_SECONDS / max(took, 1e-6))))
                    if progress is not None:
                        progress(
                            Progress(
                                int(stats[_kernel.TREES]),
                                size,
                                None if best is None else best.score,
                                time.perf_counter() - start,
                            )
                        )
    except KeyboardInterrupt:
        interrupted = True
    if scores is not None:
        count = int(stats[_kernel.TREES])
        scores.extend(
            (bool(goal), float(score))
            for goal, score in recorded[:count]
            if goal != _kernel.ABANDONED
        )
    totals = SearchStats(
        int(stats[_kernel.TREES]),
        int(stats[_kernel.ROLLOUTS]),
        int(stats[_kernel.STEPS]),
        time.perf_counter() - start,
    )
    result = None if best is None else _result(env, config, best, totals, not interrupted)
    if interrupted:
        raise SearchInterrupted(result)
    assert result is not None  # every space holds the single-leaf trees
    return result


def _space(config: SearchConfig) -> SearchSpace:
    return SearchSpace(config.grid, config.actions, config.depth, config.max_nodes)


def _decode(
    incumbent: np.ndarray,
    shape: Shape,
    features: tuple[int, ...],
    codes: np.ndarray,
    config: SearchConfig,
) -> _Best:
    n_actions = len(config.actions.values)
    rest = int(codes[0])
    digits = []
    for _ in range(shape.n_leaves):
        digits.append(rest % n_actions)
        rest //= n_actions
    actions = tuple(config.actions.values[d] for d in reversed(digits))
    thresholds = tuple(
        config.grid.thresholds[f][int(i)] for f, i in zip(features, codes[1:], strict=True)
    )
    return _Best(
        bool(incumbent[_kernel.BEST_GOAL]),
        float(incumbent[_kernel.BEST_SCORE]),
        shape,
        features,
        thresholds,
        actions,
    )


def _kernels(env: Environment) -> tuple[Callable[..., bool], tuple[Any, Any, Any, Any]]:
    """The kernel to run and its environment arguments (step, observe, start, params)."""
    if isinstance(env, KernelEnvironment):
        kernels = env.kernels()
        run = _kernel.search_block_compiled if kernels.compiled else _kernel.search_block
        return run, (kernels.step_one, kernels.observe_one, kernels.start_one, env.params)

    def step_one(state: np.ndarray, action: float, params: Any, out: np.ndarray) -> Any:
        step = env.step(state[None, :], np.array([action]))
        out[:] = step.states[0]
        return float(step.rewards[0]), bool(step.terminated[0])

    def observe_one(state: np.ndarray, params: Any, out: np.ndarray) -> None:
        out[:] = env.observe(state[None, :])[0]

    def start_one(state: np.ndarray, params: Any) -> Any:
        returns, terminated = env.start(state[None, :])
        return float(returns[0]), bool(terminated[0])

    return _kernel.search_block, (step_one, observe_one, start_one, None)


def _result(
    env: Environment, config: SearchConfig, best: _Best, stats: SearchStats, proven_optimal: bool
) -> Result:
    tree = best.tree()
    # Roll the winner out again with the reference rollout: the kernel's score must match.
    check = evaluate(env, [tree], config.initial_state_array, config.horizon)
    returns = tuple(float(r) for r in check.returns[0])
    reached = tuple(bool(t) and env.spec.goal for t in check.terminated[0])
    score = aggregate(check.returns[0], config.aggregate == "mean")
    goal = all(reached) and env.spec.goal
    if not (
        goal == best.goal and (score == best.score or (score != score and best.score != best.score))
    ):
        raise RomanescoError(
            f"internal error: the search scored its best tree {best.score!r} "
            f"(goal {best.goal}) but a fresh rollout gives {score!r} (goal {goal})"
        )
    return Result(
        config=config,
        tree=TreeDocument(tree, env.spec.features),
        score=score,
        goal=goal,
        returns=returns,
        reached_goal=reached,
        proven_optimal=proven_optimal,
        stats=stats,
        version=__version__,
    )
