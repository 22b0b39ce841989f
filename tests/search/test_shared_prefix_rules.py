"""The shared-prefix cache: the same trees, rollouts and results, fewer environment steps."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings

import romanesco
from romanesco.search import _kernel, _parallel, _rules, resolve_config, search_pruned

from .strategies import Instance, instances
from .test_return_bound_rules import PAPER_PENC, goal_instances


def _run(instance: Instance, rules: int) -> romanesco.Result:
    return search_pruned(instance.env, replace(instance.config, rules=rules))


def _same_walk_fewer_steps(instance: Instance) -> None:
    without = _run(instance, _rules.ALL_RULES & ~_rules.SHARED_PREFIXES)
    with_rule = _run(instance, _rules.ALL_RULES)
    assert with_rule.tree == without.tree
    assert with_rule.score.hex() == without.score.hex()
    assert with_rule.returns == without.returns
    # The cache replaces steps, never trees or rollouts.
    assert with_rule.stats.trees_considered == without.stats.trees_considered
    assert with_rule.stats.rollouts == without.stats.rollouts
    assert with_rule.stats.env_steps <= without.stats.env_steps
    event(
        "the cache saved steps"
        if with_rule.stats.env_steps < without.stats.env_steps
        else "the cache saved nothing"
    )


@settings(
    max_examples=150,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(instances())
def test_the_cache_walks_the_same_trees(instance: Instance) -> None:
    _same_walk_fewer_steps(instance)


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(goal_instances())
def test_the_cache_walks_the_same_trees_where_trees_reach_the_goal(instance: Instance) -> None:
    _same_walk_fewer_steps(instance)


def test_shared_prefixes_fire_on_the_papers_pendulum() -> None:
    runs = []
    for rules in (_rules.ALL_RULES & ~_rules.SHARED_PREFIXES, _rules.ALL_RULES):
        runs.append(
            search_pruned(
                *resolve_config(
                    "broccoli/penc", depth=2, max_nodes=2, actions="uniform:4", rules=rules,
                    **PAPER_PENC,
                )
            )
        )  # fmt: skip
    without, with_rule = runs
    assert with_rule.tree == without.tree
    assert with_rule.stats.trees_considered == without.stats.trees_considered
    assert with_rule.stats.env_steps < 0.8 * without.stats.env_steps


def test_the_cache_is_off_beyond_its_limit() -> None:
    states = np.zeros((1, 4))
    assert _kernel.new_prefix_cache(states, 4, 10**7).state.shape[0] == 0
    assert _kernel.new_prefix_cache(states, 4, 999).state.shape == (1, 1000, 4)


def test_what_the_rules_skip_does_not_depend_on_how_codes_are_cut_into_calls(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # The memo and the prefix cache outlive kernel calls: one code per call gives
    # the same trees, rollouts and environment steps as the adaptive chunks.
    settings = dict(PAPER_PENC, initial_states="list:0.5,0;0.2,0")
    first = romanesco.synthesise(
        "broccoli/penc", depth=2, max_nodes=2, actions="uniform:3", **settings
    )
    monkeypatch.setattr(_parallel, "_CHUNK_SECONDS", 1e-9)
    again = romanesco.synthesise(
        "broccoli/penc", depth=2, max_nodes=2, actions="uniform:3", **settings
    )
    assert again.tree == first.tree
    assert (again.stats.trees_considered, again.stats.rollouts, again.stats.env_steps) == (
        first.stats.trees_considered,
        first.stats.rollouts,
        first.stats.env_steps,
    )
