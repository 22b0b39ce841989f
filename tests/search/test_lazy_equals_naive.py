"""The lazy search returns exactly the naive search's tree and score, to depth 3."""

from __future__ import annotations

from hypothesis import HealthCheck, event, given, settings

from romanesco.envs import make
from romanesco.search import search_naive, search_pruned
from romanesco.verify.search_checks import (
    Instance,
    check_lazy_equals_naive,
    check_same_result,
    deep_instances,
    instances,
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
