"""``romanesco.synthesise``: one call from specs to an optimal tree."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from romanesco.envs import Environment, make
from romanesco.errors import SpecError
from romanesco.search._actions import ActionSet
from romanesco.search._grid import PredicateGrid
from romanesco.search._result import Result, SearchConfig
from romanesco.search._rules import ALL_RULES
from romanesco.search._search import ProgressCallback, search_naive, search_pruned
from romanesco.tree import Node

__all__ = ["resolve_config", "synthesise"]


def resolve_config(
    env: str | Environment,
    *,
    depth: int = 2,
    max_nodes: int | None = None,
    actions: str | ActionSet | Sequence[float] = "uniform:3",
    grid: str | PredicateGrid = "count:9",
    initial_states: str | np.ndarray | Sequence[Sequence[float]] | None = None,
    horizon: int | None = None,
    prune: bool = True,
    aggregate: str = "min",
    rules: int = ALL_RULES,
) -> tuple[Environment, SearchConfig]:
    """Turn spec strings or objects into an environment and a :class:`SearchConfig`.

    ``rules`` is the bit set of pruning rules a pruned search applies
    (:mod:`romanesco.search._rules`; all of them by default).
    """
    environment = make(env) if isinstance(env, str) else env
    if not isinstance(environment, Environment):
        raise SpecError(f"env must be an environment ID or an Environment, got {env!r}")
    spec = environment.spec
    if isinstance(grid, str):
        grid = PredicateGrid.parse(grid, spec)
    elif not isinstance(grid, PredicateGrid):
        raise SpecError(f"grid must be a spec string or a PredicateGrid, got {grid!r}")
    if grid.n_features != len(spec.features):
        raise SpecError(
            f"grid must have one threshold list per feature of {spec.id} "
            f"({len(spec.features)}), got {grid.n_features}"
        )
    if isinstance(actions, str):
        actions = ActionSet.parse(actions, spec)
    elif not isinstance(actions, ActionSet):
        actions = ActionSet.of(actions, spec)
    if initial_states is None or isinstance(initial_states, str):
        states_spec = initial_states or spec.default_initial_states
        states = environment.initial_states(states_spec)
    else:
        states_spec = None
        rows = np.asarray(initial_states, dtype=np.float64)
        if rows.ndim != 2:
            raise SpecError(f"initial_states must be a 2-D array of states, got shape {rows.shape}")
        if rows.shape[1] != environment.state_size:
            rows = np.array([environment.make_state(tuple(r)) for r in rows])
        states = rows
    if max_nodes is None:
        max_nodes = 2**depth - 1 if isinstance(depth, int) and 0 <= depth < 63 else 0
    config = SearchConfig(
        env=spec.id,
        grid=grid,
        actions=actions,
        initial_states=tuple(tuple(float(v) for v in row) for row in states),
        initial_states_spec=states_spec,
        horizon=spec.horizon if horizon is None else horizon,
        depth=depth,
        max_nodes=max_nodes,
        prune=prune,
        aggregate=aggregate,
        rules=rules,
    )
    return environment, config


def synthesise(
    env: str | Environment = "MountainCarContinuous-v0",
    *,
    depth: int = 2,
    max_nodes: int | None = None,
    actions: str | ActionSet | Sequence[float] = "uniform:3",
    grid: str | PredicateGrid = "count:9",
    initial_states: str | np.ndarray | Sequence[Sequence[float]] | None = None,
    horizon: int | None = None,
    prune: bool = True,
    aggregate: str = "min",
    naive: bool = False,
    progress: ProgressCallback | None = None,
    workers: int | None = None,
    executor: str = "process",
    incumbent: Node | None = None,
) -> Result:
    """Find the optimal tree: the best of depth <= ``depth`` with <= ``max_nodes`` splits.

    Parameters take the command line's spec strings or the objects they
    name. ``max_nodes`` defaults to a full tree (``2**depth - 1``);
    ``initial_states`` to the environment's default; ``horizon`` to its
    horizon (maximum actions per rollout). ``prune=False`` rolls out every
    tree in the compiled kernel; ``naive=True`` runs the reference search
    written for clarity instead (slow; the oracle). ``workers`` shards the
    search over processes (None: every core, or this process alone for a
    space of fewer than 5 million trees; 1: this process alone), or with
    ``executor="ray"`` over a Ray cluster (every CPU of it for None); the
    result is the same tree and score for any number of workers. The naive
    search ignores both. ``incumbent``, a tree that lies in the space (a
    distilled tree, the optimum of a smaller search), seeds the pruned
    search's bound with its result: the same tree and score, fewer trees
    rolled out; outside the space it is refused, naming what is outside.

    Examples
    --------
    >>> result = synthesise("broccoli/mcc", depth=1, actions="uniform:2",
    ...                     grid="list:;0.0", initial_states="list:-0.5,0")
    >>> print(result.tree.root)
    if obs[1] <= 0.0:
        action -1.0
    else:
        action 1.0
    """
    environment, config = resolve_config(
        env,
        depth=depth,
        max_nodes=max_nodes,
        actions=actions,
        grid=grid,
        initial_states=initial_states,
        horizon=horizon,
        prune=prune,
        aggregate=aggregate,
    )
    if naive:
        if incumbent is not None:
            raise SpecError("incumbent seeds the pruned search; the naive search takes none")
        return search_naive(environment, config, progress=progress)
    return search_pruned(
        environment,
        config,
        progress=progress,
        workers=workers,
        executor=executor,
        incumbent=incumbent,
    )
