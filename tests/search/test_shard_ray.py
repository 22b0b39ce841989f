"""``executor="ray"``: the sharded search on a local Ray cluster."""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator

import pytest

from romanesco.search import resolve_config, search_pruned
from romanesco.search._problem import Problem
from romanesco.verify.search_checks import check_same_result

# The dist extra: without Ray installed this module is skipped, not an import error.
ray = pytest.importorskip("ray")


@pytest.fixture(scope="module")
def cluster() -> Iterator[None]:
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        yield
    finally:
        ray.shutdown()


@pytest.mark.slow
def test_ray_executor_returns_the_unsharded_tree(cluster: None) -> None:
    env, config = resolve_config(
        "broccoli/mcc", depth=2, actions="uniform:3", grid="count:3", horizon=300
    )
    sharded = search_pruned(env, config, executor="ray", workers=2, unit_trees=30)
    check_same_result(sharded, search_pruned(env, config), label="ray")
    assert 0 < sharded.stats.trees_considered <= Problem(env, config).size()
    # Without pruning every tree is rolled out, whichever task searches it.
    config = dataclasses.replace(config, prune=False)
    sharded = search_pruned(env, config, executor="ray", workers=2, unit_trees=300)
    assert sharded.stats.trees_considered == Problem(env, config).size()
    assert sharded.stats.env_steps == search_pruned(env, config).stats.env_steps
    assert ray.is_initialized()  # the search leaves a cluster it did not start running
