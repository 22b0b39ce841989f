"""From spec strings to a search problem: the environment and its :class:`SearchConfig`.

:func:`romanesco.synthesise` (the front door) resolves its parameters here.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from romanesco.envs import Environment, make
from romanesco.errors import SpecError
from romanesco.search._actions import ActionSet
from romanesco.search._grid import PredicateGrid
from romanesco.search._result import SearchConfig
from romanesco.search._rules import ALL_RULES

__all__ = ["resolve_config"]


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
        states_spec = spec.default_initial_states if initial_states is None else initial_states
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
