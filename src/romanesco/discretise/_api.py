"""``romanesco.synthesise``: the search with any discretiser's actions."""

from __future__ import annotations

import functools
from collections.abc import Sequence

import numpy as np

from romanesco.discretise._registry import (
    SearchingDiscretiser,
    StaticDiscretiser,
    actions_for,
    resolve_discretiser,
)
from romanesco.envs import Environment, make
from romanesco.errors import SpecError
from romanesco.search import (
    ActionSet,
    PredicateGrid,
    ProgressCallback,
    Result,
    resolve_config,
    search_naive,
    search_pruned,
)
from romanesco.tree import Node

__all__ = ["synthesise"]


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
    strategy: str = "auto",
) -> Result:
    """Find the optimal tree: the best of depth <= ``depth`` with <= ``max_nodes`` splits.

    The one front door of the search. Parameters take the command line's
    spec strings or the objects they name. ``actions`` is any discretiser
    spec (:data:`romanesco.discretise.DISCRETISERS`), an
    :class:`~romanesco.search.ActionSet` or a sequence of action values.
    ``max_nodes`` defaults to a full tree (``2**depth - 1``);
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
    It needs a static action set. ``strategy`` picks the pruned search's
    algorithm (:func:`romanesco.search.search_pruned`): ``"auto"`` runs the
    lazy search in this process unless the call asks for what only the block
    kernel does (more than one worker, Ray, an incumbent); ``"blocks"`` and
    ``"lazy"`` choose one. Every strategy returns the same tree and score.

    A ``cheap-trees`` spec runs its sample searches and then the final
    search (each the reference search when ``naive``); its randomness
    comes from the spec's ``seed=``, and the result records the samples and
    the Theorem 1 certificate under ``discretiser``. ``td3`` and ``critic``
    specs load (or train) their teacher, choose the actions and search them
    the same way, recording what they did under ``discretiser``.

    Examples
    --------
    >>> result = synthesise("broccoli/mcc", depth=1, actions="uniform:2",
    ...                     grid="list:;0.0", initial_states="list:-0.5,0")
    >>> print(result.tree.root)
    if obs[1] <= 0.0:
        action -1.0
    else:
        action 1.0
    >>> result = synthesise("broccoli/mcc", depth=1, actions="geo-recession:4",
    ...                     grid="list:;0.0", initial_states="list:-0.5,0")
    >>> result.config.actions.values
    (-1.0, -0.5, 0.5, 1.0)
    """
    environment = make(env) if isinstance(env, str) else env
    if not isinstance(environment, Environment):
        raise SpecError(f"env must be an environment ID or an Environment, got {env!r}")
    searcher: SearchingDiscretiser | None = None
    asked = actions
    if isinstance(actions, str):
        discretiser = resolve_discretiser(actions)
        if isinstance(discretiser, StaticDiscretiser):
            actions = discretiser.action_set(environment.spec)
        else:
            searcher = discretiser
            actions = actions_for(discretiser, environment.spec)
    if searcher is not None and incumbent is not None:
        raise SpecError(
            f"incumbent needs a static action set, not the searching discretiser {asked!r}"
        )
    if naive and incumbent is not None:
        raise SpecError("incumbent seeds the pruned search; the naive search takes none")
    _, config = resolve_config(
        environment,
        depth=depth,
        max_nodes=max_nodes,
        actions=actions,
        grid=grid,
        initial_states=initial_states,
        horizon=horizon,
        prune=prune,
        aggregate=aggregate,
    )
    if searcher is not None:
        search = (
            search_naive
            if naive
            else functools.partial(
                search_pruned, workers=workers, executor=executor, strategy=strategy
            )
        )
        return searcher.run(environment, config, progress=progress, search=search)
    if naive:
        return search_naive(environment, config, progress=progress)
    return search_pruned(
        environment,
        config,
        progress=progress,
        workers=workers,
        executor=executor,
        incumbent=incumbent,
        strategy=strategy,
    )
