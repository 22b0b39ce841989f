"""The pruned search returns exactly the naive search's tree and score."""

from __future__ import annotations

import dataclasses
import math

from hypothesis import HealthCheck, event, given, settings

from romanesco.envs import ENVIRONMENTS, make
from romanesco.search import Result, search_naive, search_pruned
from romanesco.verify.search_checks import outcomes

from .strategies import Instance, instances


def assert_same(pruned: Result, naive: Result) -> None:
    assert pruned.tree == naive.tree
    assert math.copysign(1.0, pruned.score) == math.copysign(1.0, naive.score)
    assert pruned.score == naive.score or (math.isnan(pruned.score) and math.isnan(naive.score))
    assert pruned.goal == naive.goal
    assert pruned.returns == naive.returns or all(
        a == b or (math.isnan(a) and math.isnan(b))
        for a, b in zip(pruned.returns, naive.returns, strict=True)
    )
    assert pruned.reached_goal == naive.reached_goal
    assert pruned.proven_optimal and naive.proven_optimal
    # Pruning only skips trees: it never rolls out more than the oracle.
    assert pruned.stats.trees_considered <= naive.stats.trees_considered


@settings(
    max_examples=240,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(instances())
def test_pruned_search_equals_naive_search(instance: Instance) -> None:
    all_scores: list[tuple[bool, float]] = []
    rolled_out: list[tuple[bool, float]] = []
    naive = search_naive(instance.env, instance.config, scores=all_scores)
    pruned = search_pruned(instance.env, instance.config, scores=rolled_out)
    assert_same(pruned, naive)
    # Each skipped tree repeats the trace of a tree rolled out, so no outcome is lost.
    assert outcomes(rolled_out) == outcomes(all_scores)
    event(f"splits in the space: {instance.config.max_nodes}")
    event(
        "pruning skipped trees"
        if pruned.stats.trees_considered < naive.stats.trees_considered
        else "pruning skipped nothing"
    )


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(instances())
def test_compiled_kernel_without_pruning_equals_naive_search(instance: Instance) -> None:
    config = dataclasses.replace(instance.config, prune=False)
    unpruned = search_pruned(instance.env, config)
    naive = search_naive(instance.env, config)
    assert_same(unpruned, naive)
    assert unpruned.stats.trees_considered == naive.stats.trees_considered


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(instances())
def test_plain_kernel_equals_naive_search(instance: Instance) -> None:
    # The same algorithm, uncompiled: the path environments outside the registry take.
    plain = make(instance.config.env, compiled=False)
    assert_same(search_pruned(plain, instance.config), search_naive(instance.env, instance.config))


def test_every_environment_is_drawn() -> None:
    drawn = set()

    @settings(max_examples=80, deadline=None, database=None, derandomize=True)
    @given(instances())
    def collect(instance: Instance) -> None:
        drawn.add(instance.config.env)

    collect()
    assert drawn == set(ENVIRONMENTS)
