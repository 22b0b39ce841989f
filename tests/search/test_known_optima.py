"""Pinned optima, determinism, results and interruption."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

import romanesco
from romanesco.envs import make
from romanesco.search import (
    Progress,
    Result,
    SearchInterrupted,
    resolve_config,
    search_naive,
    search_pruned,
)
from romanesco.tree import Leaf, Split, broccoli_threshold, read_tree

PAPER_MCC = {
    "depth": 2,
    "max_nodes": 3,
    "grid": "increment:0.1,0.014",
    "initial_states": "list:-0.5,0",
    "horizon": 999,
}


@pytest.mark.slow
def test_calibration_point_of_the_papers_code() -> None:
    # DESIGN 3.2: measured on the paper's own code.
    result = romanesco.synthesise("broccoli/mcc", actions="uniform:9", **PAPER_MCC)
    assert result.score == 97.50625
    assert result.goal and result.proven_optimal


def test_pinned_optimum_with_four_actions() -> None:
    result = romanesco.synthesise("broccoli/mcc", actions="uniform:4", **PAPER_MCC)
    assert result.score == 94.89999999999999
    assert result.tree.root == Split(
        0,
        broccoli_threshold(-1.2 + 0.1),
        Leaf(0.5),
        Split(1, broccoli_threshold(-0.07 + 5 * 0.014), Leaf(-0.5), Leaf(0.5)),
    )
    assert result.returns == (94.89999999999999,)
    assert result.reached_goal == (True,)


def test_search_is_deterministic() -> None:
    runs = [
        romanesco.synthesise(
            "Pendulum-v1", depth=2, actions="uniform:3", grid="count:2", horizon=60,
            initial_states="gym-seeds:0-2",
        ).to_json()
        for _ in range(2)
    ]  # fmt: skip
    for run in runs:
        del run["stats"]["seconds"]
    assert runs[0] == runs[1]


def test_result_json_round_trip_and_files(tmp_path: Path) -> None:
    result = romanesco.synthesise(
        "broccoli/cpc", depth=1, actions="uniform:2", grid="count:3", horizon=200
    )
    again = Result.from_json(json.loads(result.dumps()))
    assert again == result
    result_path, tree_path = result.write(tmp_path / "out")
    assert Result.read(result_path) == result
    assert read_tree(tree_path) == result.tree
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == [
        "manifest.json",
        "result.json",
        "tree.json",
    ]
    document = json.loads(result_path.read_text())
    assert document["format"] == "romanesco.result/1"
    assert document["env"] == "broccoli/cpc"
    assert set(document["config"]) >= {
        "grid", "actions", "initial_states", "horizon", "depth", "max_nodes", "prune",
    }  # fmt: skip
    assert set(document["stats"]) == {"trees_considered", "rollouts", "env_steps", "seconds"}
    assert document["returns"] == list(result.returns)
    assert document["version"] == romanesco.__version__


def test_results_agree_with_a_fresh_rollout() -> None:
    env, config = resolve_config(
        "CartPoleContinuous-v1", depth=2, actions="uniform:3", grid="count:2", horizon=120
    )
    result = search_pruned(env, config)
    tree = result.tree.root
    states = config.initial_state_array
    returns, done = env.start(states)
    for _ in range(config.horizon):
        live = ~done
        if not live.any():
            break
        actions = tree.act_batch(env.observe(states[live]))
        step = env.step(states[live], actions)
        states[live], returns[live], done[live] = (
            step.states,
            returns[live] + step.rewards,
            (step.terminated),
        )
    assert result.returns == tuple(returns)
    assert result.score == min(returns)


def test_ctrl_c_returns_the_best_tree_so_far() -> None:
    env, config = resolve_config("broccoli/mcc", actions="uniform:5", **PAPER_MCC)
    calls = []

    def progress(report: Progress) -> None:
        calls.append(report)
        if len(calls) == 3:
            raise KeyboardInterrupt

    with pytest.raises(SearchInterrupted) as interrupted:
        search_pruned(env, config, progress=progress, strategy="blocks")
    result = interrupted.value.result
    assert result is not None and not result.proven_optimal
    assert result.stats.trees_considered == calls[-1].trees_considered
    assert isinstance(interrupted.value, KeyboardInterrupt)


def test_naive_and_pruned_agree_on_mean_aggregation() -> None:
    env, config = resolve_config(
        "broccoli/penc", depth=1, actions="uniform:3", grid="count:4", horizon=40,
        initial_states="list:0.5,0;-0.3,0.2", aggregate="mean",
    )  # fmt: skip
    pruned, naive = search_pruned(env, config), search_naive(env, config)
    assert pruned.tree == naive.tree and pruned.score == naive.score
    assert pruned.score == (pruned.returns[0] + pruned.returns[1]) / 2


def test_gymnasium_adapter_runs_the_same_search() -> None:
    from romanesco.envs import from_gymnasium

    adapted = from_gymnasium("MountainCarContinuous-v0", goal=True)
    kernel = make("MountainCarContinuous-v0")
    options = {
        "depth": 1, "actions": "uniform:2", "grid": "count:2", "horizon": 150,
        "initial_states": "gym-seeds:0-1",
    }  # fmt: skip
    slow = romanesco.synthesise(adapted, **options)
    fast = romanesco.synthesise(kernel, **options)
    assert slow.tree.root == fast.tree.root
    assert slow.returns == fast.returns
    assert np.array_equal(
        np.array(slow.config.initial_states)[:, :2], np.array(fast.config.initial_states)[:, :2]
    )
    assert not math.isnan(slow.score)
