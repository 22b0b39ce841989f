"""Random small search instances, for checking the pruned search against the oracle."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from hypothesis import strategies as st

from romanesco.envs import ENVIRONMENTS, Environment, make
from romanesco.search import ActionSet, PredicateGrid, SearchConfig, SearchSpace

# The oracle rolls out every tree; keep each instance small enough for it.
MAX_TREES = 6000


@dataclass(frozen=True)
class Instance:
    env: Environment
    config: SearchConfig

    def __repr__(self) -> str:
        c = self.config
        return (
            f"Instance(env={c.env!r}, depth={c.depth}, max_nodes={c.max_nodes}, "
            f"horizon={c.horizon}, aggregate={c.aggregate!r}, actions={c.actions.values}, "
            f"grid={c.grid.thresholds}, initial_states={c.initial_states})"
        )


def _observed(
    env: Environment,
    states: np.ndarray,
    actions: tuple[float, ...],
    steps: int,
    rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray]:
    """Observations that rollouts really reach: thresholds on the edge between <= and <.

    Returns the early ones (the initial states and a few steps under each
    constant action, which many trees share) and those along a random rollout.
    """
    early = [env.observe(states)]
    for action in actions:
        current = states
        for _ in range(3):
            step = env.step(current, np.full(len(current), action))
            current = step.states[~step.terminated]
            if not len(current):
                break
            early.append(env.observe(current))
    late = [early[0]]
    current = states
    for _ in range(steps):
        step = env.step(current, rng.choice(actions, size=len(current)))
        current = step.states[~step.terminated]
        if not len(current):
            break
        late.append(env.observe(current))
    return np.concatenate(early), np.concatenate(late)


@st.composite
def instances(draw: st.DrawFn, env_ids: tuple[str, ...] = tuple(ENVIRONMENTS)) -> Instance:
    env_id = draw(st.sampled_from(env_ids))
    env = make(env_id)
    spec = env.spec
    seeds = draw(st.lists(st.integers(0, 10_000), min_size=1, max_size=3, unique=True))
    states = np.array([env.reset_state(s) for s in seeds])
    n_actions = draw(st.integers(1, 3))
    actions = draw(
        st.lists(
            st.sampled_from([spec.action_low, spec.action_high, 0.0])
            | st.floats(spec.action_low, spec.action_high, allow_nan=False),
            min_size=n_actions, max_size=n_actions, unique=True,
        )
    )  # fmt: skip
    action_set = ActionSet.of(actions, spec)
    horizon = draw(st.integers(0, 150))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    early, late = _observed(env, states, action_set.values, min(horizon, 60), rng)
    n_features = len(spec.features)
    budget = draw(st.integers(1, 4))
    thresholds: list[set[float]] = [set() for _ in range(n_features)]
    for _ in range(budget):
        feature = draw(st.integers(0, n_features - 1))
        low, high = spec.ranges[feature]
        source = draw(st.sampled_from(["early", "late", "range"]))
        if source == "range":
            value = draw(st.floats(low, high, allow_nan=False))
        else:
            # A value some observation takes exactly: the edge between <= and <.
            observed = early if source == "early" else late
            value = float(observed[draw(st.integers(0, len(observed) - 1)), feature])
        thresholds[feature].add(value)
    grid = PredicateGrid(tuple(tuple(sorted(t)) for t in thresholds))
    # Full depth-2 trees first: hypothesis favours the first choices.
    depth = draw(st.sampled_from([2, 2, 2, 1, 0]))
    max_nodes = draw(st.sampled_from([2**depth - 1] * 3 + list(range(2**depth - 1, -1, -1))))
    space = SearchSpace(grid, action_set, depth, max_nodes)
    while space.count() > MAX_TREES and space.max_nodes > 0:
        space = SearchSpace(grid, action_set, depth, space.max_nodes - 1)
    config = SearchConfig(
        env=env_id,
        grid=grid,
        actions=action_set,
        initial_states=tuple(tuple(float(v) for v in s) for s in states),
        initial_states_spec=None,
        horizon=horizon,
        depth=depth,
        max_nodes=space.max_nodes,
        prune=True,
        aggregate=draw(st.sampled_from(["min", "min", "mean"])),
    )
    return Instance(env, config)
