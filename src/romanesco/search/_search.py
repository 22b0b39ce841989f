"""The naive search (the oracle) and the pruned search.

Both walk the canonical order of :mod:`romanesco.search._space` and keep
the first tree that no later tree beats, so they return the same tree. The
pruned search runs in this process or sharded (:mod:`romanesco.search._parallel`),
and can write checkpoints and resume from them (:mod:`romanesco.search._checkpoint`).
"""

from __future__ import annotations

import itertools
import time
from dataclasses import dataclass, replace

import numpy as np

from romanesco._version import __version__
from romanesco.envs import Environment
from romanesco.errors import RomanescoError, SpecError
from romanesco.search import _kernel, _lazy, _parallel
from romanesco.search._checkpoint import Checkpoint, CheckpointWriter
from romanesco.search._ctrl_c import catching_ctrl_c, raise_if_pressed
from romanesco.search._incumbent import incumbent_found
from romanesco.search._parallel import Outcome, ShardPool
from romanesco.search._problem import Found, Position, Problem, found_from, merge
from romanesco.search._result import Result, SearchConfig, SearchStats
from romanesco.search._rollout import aggregate, evaluate_block, evaluate_tree, first_best
from romanesco.search._rules import ALL_RULES
from romanesco.search._space import SearchSpace, Shape
from romanesco.search._tracker import Prefix, Progress, ProgressCallback, Tracker
from romanesco.tree import Node, TreeDocument

__all__ = ["Progress", "ProgressCallback", "SearchInterrupted", "search_naive", "search_pruned"]

# Trees per naive batch: large enough for numpy to pay off, small enough for memory.
_NAIVE_BATCH = 4096


class SearchInterrupted(KeyboardInterrupt):
    """Ctrl-C stopped a search; ``result`` is the best tree found so far (or None).

    ``reason`` says why there is no result when a caller knows better than
    "no tree was scored yet" (a discretiser stopped before its final search).
    It is a :class:`KeyboardInterrupt`, so code that does not catch it stops
    as on any Ctrl-C.
    """

    def __init__(self, result: Result | None, reason: str | None = None) -> None:
        super().__init__("search interrupted")
        self.result = result
        self.reason = reason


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
    return _result(env, config, best.tree(), best.goal, best.score, stats, True)


def search_pruned(
    env: Environment,
    config: SearchConfig,
    *,
    progress: ProgressCallback | None = None,
    scores: list[tuple[bool, float]] | None = None,
    workers: int | None = 1,
    executor: str = "process",
    checkpoint: CheckpointWriter | None = None,
    resume: Checkpoint | None = None,
    unit_trees: int | None = None,
    pool: ShardPool | None = None,
    incumbent: Node | None = None,
    strategy: str = "blocks",
) -> Result:
    """Broccoli's search with trace-based threshold pruning (``config.prune``).

    Built-in environments run the numba-compiled kernel; any other
    :class:`Environment` runs the same algorithm as plain Python. With
    ``config.prune`` False every tree is rolled out (the paper's naive search,
    compiled). Ctrl-C raises :class:`SearchInterrupted` with the best tree so far.
    ``scores``, if given, receives ``(goal, score)`` of every tree rolled out
    to the end (not those the return bound abandoned), in order (for tests of
    the pruning rules; it needs memory for the whole space, and one worker).

    ``workers`` shards the search: over this process and ``workers - 1``
    worker processes (``executor="process"``), or over at most ``workers``
    Ray tasks at a time (``executor="ray"``). None means every core (every
    CPU of the Ray cluster), and this process alone for a space of fewer
    than :data:`romanesco.search._parallel.AUTO_MIN_TREES` trees. Every
    number of workers returns the same tree and score. ``unit_trees`` is the
    size of a unit of sharded work in trees before pruning (default: about
    64 units per worker). ``checkpoint`` writes the finished prefix of the
    search now and then and on Ctrl-C; ``resume`` continues from such a
    checkpoint, which must be of this ``config``. ``pool``, a
    :class:`~romanesco.search._parallel.ShardPool`, shards the search over
    its processes instead of starting new ones (``workers`` is then the pool's).
    ``incumbent``, a tree of the space, starts the search's bound at its
    result (:mod:`romanesco.search._incumbent`): the same tree and score,
    usually fewer trees rolled out; a tree outside the space is refused.

    ``strategy`` picks the algorithm: ``"blocks"`` (the default here: the
    block kernel, which alone runs on Ray, checkpoints, records ``scores``
    and takes an ``incumbent``), ``"lazy"`` (:mod:`romanesco.search._lazy`,
    deciding each part of the tree when a rollout first needs it; sharded
    over ``workers`` processes, and in this process alone for None),
    or ``"auto"`` (:func:`romanesco.synthesise`'s default): lazy whenever
    the call needs none of the block kernel's features and its rules are
    all on (:func:`uses_lazy`). Both return the same tree and score, and
    both load their compiled kernels from the disk cache. Their stats count
    differently: the block kernel's ``trees_considered`` are trees, the lazy
    search's are the leaves of its search, each standing for every tree
    that shares its rollouts.
    """
    if uses_lazy(
        config, strategy, scores=scores, workers=workers, executor=executor,
        checkpoint=checkpoint, resume=resume, pool=pool, incumbent=incumbent,
    ):  # fmt: skip
        return _search_lazy(env, config, progress, 1 if workers is None else workers)
    problem = Problem(env, config)
    if incumbent is not None:
        problem.known = incumbent_found(problem, incumbent)
    if resume is not None:
        resume.require_config(config)
    tracker = Tracker(problem, progress, checkpoint, resume)
    if pool is not None:
        workers, executor = pool.workers, "process"
    count = _parallel.resolve_workers(workers, executor, problem, tracker.prefix.position)
    if scores is not None and (count > 1 or executor != "process"):
        raise SpecError(
            f"scores needs workers=1 and executor='process', got workers={workers!r} "
            f"and executor={executor!r}"
        )
    with catching_ctrl_c():
        if executor == "process" and count == 1:
            outcome = _search_here(problem, tracker, scores)
        else:
            outcome = _parallel.search_sharded(problem, tracker, count, executor, unit_trees, pool)
    if outcome.interrupted:
        tracker.checkpoint()
    prefix = tracker.prefix
    trees, rollouts, steps = outcome.extra_stats
    stats = SearchStats(
        prefix.trees + trees, prefix.rollouts + rollouts, prefix.steps + steps, tracker.seconds()
    )
    best = merge(prefix.found, outcome.extra_found)
    _check_known(problem, best, outcome.interrupted)
    result = None
    if best is not None:
        tree = problem.tree(best)
        result = _result(env, config, tree, best.goal, best.score, stats, not outcome.interrupted)
    if outcome.interrupted:
        raise SearchInterrupted(result)
    assert result is not None  # every space holds the single-leaf trees
    return result


def _check_known(problem: Problem, best: Found | None, interrupted: bool) -> None:
    """A finished search's best is at least the known tree's result, which the space holds."""
    known = problem.known
    if known is None or interrupted:
        return
    if best is None or _kernel.better(known.goal, known.score, best.goal, best.score):
        found = None if best is None else (best.goal, best.score)
        raise RomanescoError(
            f"internal error: the search's best {found!r} is worse than the incumbent's "
            f"{(known.goal, known.score)!r}, a tree of the same space"
        )


#: The values of :func:`search_pruned`'s ``strategy``.
STRATEGIES = ("auto", "lazy", "blocks")


def uses_lazy(
    config: SearchConfig,
    strategy: str,
    *,
    scores: object = None,
    workers: int | None = None,
    executor: str = "process",
    checkpoint: object = None,
    resume: object = None,
    pool: object = None,
    incumbent: object = None,
) -> bool:
    """Whether :func:`search_pruned` runs the lazy search for these arguments.

    ``"blocks"`` never does; ``"lazy"`` always does, and is refused
    (:class:`SpecError`, naming what needs the block kernel) with any of
    the block kernel's features; ``"auto"`` does when the call has none of
    them and the config's rules are all on.

    >>> from romanesco.search import resolve_config
    >>> _, config = resolve_config("broccoli/mcc", depth=2)
    >>> uses_lazy(config, "auto", workers=2), uses_lazy(config, "auto", executor="ray")
    (True, False)
    """
    if strategy not in STRATEGIES:
        raise SpecError(f"strategy must be one of {', '.join(STRATEGIES)}, got {strategy!r}")
    if strategy == "blocks":
        return False
    needs_blocks = {
        "prune=False": not config.prune,
        f"depth > {_lazy.MAX_LAZY_DEPTH}": config.depth > _lazy.MAX_LAZY_DEPTH,
        "scores": scores is not None,
        "checkpoint": checkpoint is not None,
        "resume": resume is not None,
        "pool": pool is not None,
        "executor 'ray'": executor != "process",
        "incumbent": incumbent is not None,
    }
    reasons = [name for name, needed in needs_blocks.items() if needed]
    if strategy == "lazy" and reasons:
        raise SpecError(f"strategy 'lazy' cannot run with {', '.join(reasons)}")
    # A caller that chose the block kernel's rules checks that kernel.
    return not reasons and (strategy == "lazy" or config.rules == ALL_RULES)


def _search_lazy(
    env: Environment, config: SearchConfig, progress: ProgressCallback | None, workers: int
) -> Result:
    """The lazy search, as a :class:`Result` (Ctrl-C: :class:`SearchInterrupted`)."""
    start = time.perf_counter()
    with catching_ctrl_c():
        outcome = _lazy.search(env, config, progress=progress, workers=workers)
        try:
            # A search done within its first kernel call asks no more after a Ctrl-C
            # that its kernel's compiler swallowed (romanesco._ctrl_c): ask here.
            raise_if_pressed()
        except KeyboardInterrupt:
            outcome = replace(outcome, finished=False)
    stats = SearchStats(outcome.trees, outcome.rollouts, outcome.steps, time.perf_counter() - start)
    result = None
    if outcome.key is not None:
        tree = _lazy.LazyProblem(env, config).tree(outcome.key)
        result = _result(env, config, tree, outcome.goal, outcome.score, stats, outcome.finished)
    if not outcome.finished:
        raise SearchInterrupted(result)
    assert result is not None  # a finished search decided at least one leaf
    return result


def _search_here(
    problem: Problem, tracker: Tracker, scores: list[tuple[bool, float]] | None
) -> Outcome:
    """The search in this process, in canonical order, from the tracker's prefix on."""
    prefix = tracker.prefix
    incumbent = np.zeros(3)
    found: Found | None = prefix.found
    if found is not None:
        incumbent[:] = (1.0, float(found.goal), found.score)
    stats = np.array([prefix.trees, prefix.rollouts, prefix.steps], dtype=np.int64)
    recorded = np.zeros((problem.size() if scores is not None else 0, 2))
    try:
        for block, first in problem.blocks_from(prefix.position):
            best_codes = np.zeros(1 + block.shape.size, dtype=np.int64)
            state = problem.new_block_state(block)
            code, chunk = first, 1
            while code < block.n_codes:
                stop = min(block.n_codes, code + chunk)
                began = time.perf_counter()
                # One process: the incumbent is the bound (the best tree so far).
                improved = problem.run(
                    block, code, stop, incumbent, best_codes, stats, recorded, incumbent, state
                )
                if improved:
                    found = found_from(incumbent, block, best_codes)
                if problem.decided(incumbent):
                    # Best possible: every later tree can at best tie the first best so far.
                    tracker.advance(Prefix(problem.end, found, *(int(v) for v in stats)))
                    tracker.tick()
                    return Outcome(False)
                code = stop
                chunk = _parallel.next_chunk(chunk, time.perf_counter() - began)
                tracker.advance(
                    Prefix(Position(block.index, code), found, *(int(v) for v in stats))
                )
                tracker.tick()
    except KeyboardInterrupt:
        return Outcome(True)
    finally:
        if scores is not None:
            count = int(stats[_kernel.TREES])
            scores.extend(
                (bool(goal), float(score))
                for goal, score in recorded[prefix.trees : count]
                if goal != _kernel.ABANDONED
            )
    return Outcome(False)


def _space(config: SearchConfig) -> SearchSpace:
    return SearchSpace(config.grid, config.actions, config.depth, config.max_nodes)


def _result(
    env: Environment,
    config: SearchConfig,
    tree: Node,
    kernel_goal: bool,
    kernel_score: float,
    stats: SearchStats,
    proven_optimal: bool,
) -> Result:
    # Roll the winner out again, as the tree (not the kernel's encoding of it) acts: the
    # kernel's score must match.
    check = evaluate_tree(env, tree, config.initial_state_array, config.horizon)
    returns = tuple(float(r) for r in check.returns[0])
    reached = tuple(bool(t) and env.spec.goal for t in check.terminated[0])
    score = aggregate(check.returns[0], config.aggregate == "mean")
    goal = all(reached) and env.spec.goal
    same_score = score == kernel_score or (score != score and kernel_score != kernel_score)
    if not (goal == kernel_goal and same_score):
        raise RomanescoError(
            f"internal error: the search scored its best tree {kernel_score!r} "
            f"(goal {kernel_goal}) but a fresh rollout gives {score!r} (goal {goal})"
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
