"""``executor="ray"``: the sharded search on a local Ray cluster."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
import ray

from romanesco.search import resolve_config, search_pruned
from romanesco.verify.search_checks import check_same_result


@pytest.fixture(scope="module")
def cluster() -> Iterator[None]:
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        yield
    finally:
        ray.shutdown()


@pytest.mark.slow
@pytest.mark.parametrize("env_id", ["broccoli/mcc", "CartPoleContinuous-v1"])
def test_ray_executor_returns_the_unsharded_tree(cluster: None, env_id: str) -> None:
    env, config = resolve_config(env_id, depth=2, actions="uniform:3", grid="count:3", horizon=300)
    sharded = search_pruned(env, config, executor="ray", workers=2, unit_trees=30)
    unsharded = search_pruned(env, config)
    check_same_result(sharded, unsharded, label="ray")
    assert sharded.stats.trees_considered == unsharded.stats.trees_considered
    assert sharded.stats.env_steps == unsharded.stats.env_steps
    assert ray.is_initialized()  # the search leaves a cluster it did not start running
