"""The lazy search returns exactly the naive search's tree and score, to depth 3."""

from __future__ import annotations

import dataclasses

import numpy as np
from hypothesis import HealthCheck, event, given, settings

from romanesco.envs import make
from romanesco.search import _lazy, _rules, search_naive, search_pruned
from romanesco.verify.search_checks import (
    Instance,
    check_lazy_equals_naive,
    check_same_result,
    deep_instances,
    instances,
    outcomes,
)


@settings(
    max_examples=80,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(instances())
def test_lazy_search_equals_naive_search(instance: Instance) -> None:
    check_lazy_equals_naive(instance)


@settings(
    max_examples=80,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(deep_instances())
def test_lazy_search_equals_naive_search_at_depth_3(instance: Instance) -> None:
    result = check_lazy_equals_naive(instance)
    event(f"splits in the space: {instance.config.max_nodes}")
    event(f"splits in the answer: {repr(result.tree.root).count('Split(')}")


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(instances())
def test_plain_lazy_search_equals_naive_search(instance: Instance) -> None:
    # The same algorithm, uncompiled: the path environments outside the registry take.
    plain = make(instance.config.env, compiled=False)
    check_same_result(
        search_pruned(plain, instance.config, strategy="lazy"),
        search_naive(instance.env, instance.config),
    )


@settings(
    max_examples=60,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(instances() | deep_instances())
def test_a_memo_forgotten_at_every_step_changes_nothing(instance: Instance) -> None:
    # The smallest memo fills at once and is emptied again and again, frames
    # re-rooted each time: the answer, and with no rules every outcome, stay.
    every: list[tuple[bool, float]] = []
    naive = search_naive(instance.env, instance.config, scores=every)
    for rules in (0, _rules.ALL_RULES):
        config = dataclasses.replace(instance.config, rules=rules)
        rows = np.full((naive.stats.trees_considered + 1, 2), np.nan)
        found = _lazy.search(instance.env, config, seed=False, recorded=rows, memo_nodes=1)
        assert _lazy.LazyProblem(instance.env, config).tree(found.key or ()) == naive.tree.root
        assert outcomes([(found.goal, found.score)]) == outcomes([(naive.goal, naive.score)])
        if rules == 0:
            seen = outcomes([(bool(g), float(v)) for g, v in rows[: found.trees]])
            assert seen == outcomes(every)
