"""``romanesco.synthesise``: the search with any discretiser's actions."""

from __future__ import annotations

import functools
from collections.abc import Sequence

import numpy as np

from romanesco.discretise._registry import StaticDiscretiser, actions_for, resolve_discretiser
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
from romanesco.search import synthesise as search_synthesise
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
) -> Result:
    """:func:`romanesco.search.synthesise`, with ``actions`` any discretiser spec.

    A ``cheap-trees`` spec runs its sample searches and then the final
    search (each the reference search when ``naive``); its randomness
    comes from the spec's ``seed=``, and the result records the samples and
    the Theorem 1 certificate under ``discretiser``. ``td3`` and ``critic``
    specs load (or train) their teacher, choose the actions and search them
    the same way, recording what they did under ``discretiser``. ``workers``
    and ``executor`` shard each search (see :func:`romanesco.search.synthesise`).
    ``incumbent`` (a tree of the space: a warm start) needs a static action set.

    Examples
    --------
    >>> result = synthesise("broccoli/mcc", depth=1, actions="geo-recession:4",
    ...                     grid="list:;0.0", initial_states="list:-0.5,0")
    >>> result.config.actions.values
    (-1.0, -0.5, 0.5, 1.0)
    """
    environment = make(env) if isinstance(env, str) else env
    if not isinstance(environment, Environment):
        raise SpecError(f"env must be an environment ID or an Environment, got {env!r}")
    if isinstance(actions, str):
        discretiser = resolve_discretiser(actions)
        if not isinstance(discretiser, StaticDiscretiser):
            if incumbent is not None:
                raise SpecError(
                    f"incumbent needs a static action set, not the searching discretiser "
                    f"{actions!r}"
                )
            _, config = resolve_config(
                environment,
                depth=depth,
                max_nodes=max_nodes,
                actions=actions_for(discretiser, environment.spec),
                grid=grid,
                initial_states=initial_states,
                horizon=horizon,
                prune=prune,
                aggregate=aggregate,
            )
            search = (
                search_naive
                if naive
                else functools.partial(search_pruned, workers=workers, executor=executor)
            )
            return discretiser.run(environment, config, progress=progress, search=search)
        actions = discretiser.action_set(environment.spec)
    return search_synthesise(
        environment,
        depth=depth,
        max_nodes=max_nodes,
        actions=actions,
        grid=grid,
        initial_states=initial_states,
        horizon=horizon,
        prune=prune,
        aggregate=aggregate,
        naive=naive,
        progress=progress,
        workers=workers,
        executor=executor,
        incumbent=incumbent,
    )
