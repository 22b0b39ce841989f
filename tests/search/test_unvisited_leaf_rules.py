"""The unvisited-leaves rule: exact on random instances, and it fires on the paper's runs."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from hypothesis import HealthCheck, event, given, settings

import romanesco
from romanesco.search import _rules, resolve_config, search_pruned
from romanesco.verify.search_checks import check_pruned_equals_naive

from .strategies import Instance, instances
from .test_return_bound_rules import goal_instances, search_with_bound

PAPER_MCC = {
    "grid": "increment:0.1,0.014",
    "initial_states": "list:-0.5,0",
    "horizon": 999,
}


@settings(
    max_examples=120,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(instances())
def test_unvisited_leaves_with_return_bounds_equal_the_naive_search(instance: Instance) -> None:
    # The memo's stored traces of abandoned trees are reused under a rising bound.
    rules = _rules.UNVISITED_LEAVES | _rules.RETURN_BOUNDS
    check_pruned_equals_naive(Instance(instance.env, replace(instance.config, rules=rules)))


def _mcc(rules: int, actions: str) -> romanesco.Result:
    return search_pruned(
        *resolve_config(
            "broccoli/mcc", depth=2, max_nodes=3, actions=actions, rules=rules, **PAPER_MCC
        )
    )


def test_unvisited_leaves_fire_on_the_papers_mountain_car() -> None:
    # Same trees walked, fewer rolled out: trees differing only at a leaf no rollout
    # of an earlier tree with the same thresholds visited are looked up instead.
    others = _rules.ALL_RULES & ~_rules.UNVISITED_LEAVES
    without = _mcc(others, "uniform:3")
    with_rule = _mcc(_rules.ALL_RULES, "uniform:3")
    assert with_rule.tree == without.tree
    assert with_rule.score.hex() == without.score.hex()
    assert with_rule.stats.trees_considered < 0.9 * without.stats.trees_considered


def test_unvisited_leaves_fire_on_a_single_leaf() -> None:
    # Horizon 0: no leaf is ever visited, so one tree stands for all of a shape's.
    result = search_pruned(
        *resolve_config(
            "broccoli/mcc", depth=0, max_nodes=0, actions="uniform:5", horizon=0,
            initial_states="list:-0.5,0", rules=_rules.UNVISITED_LEAVES,
        )
    )  # fmt: skip
    assert result.stats.trees_considered == 1
    assert result.tree.root.action == -1.0


def _walks_the_same_trees(instance: Instance) -> None:
    without = search_with_bound(instance, np.zeros(3), _rules.ALL_RULES & ~_rules.UNVISITED_LEAVES)
    with_rule = search_with_bound(instance, np.zeros(3))
    assert with_rule[:2] == without[:2]
    # Each skipped tree stands in for a rollout: its stored observations drive the
    # threshold walk exactly as rolling it out would.
    assert with_rule[2] + with_rule[3] == without[2]
    event("the memo skipped trees" if with_rule[3] else "the memo skipped nothing")


@settings(
    max_examples=150,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(instances())
def test_the_memo_walks_the_same_trees(instance: Instance) -> None:
    _walks_the_same_trees(instance)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(goal_instances())
def test_the_memo_walks_the_same_trees_where_trees_reach_the_goal(instance: Instance) -> None:
    _walks_the_same_trees(instance)
