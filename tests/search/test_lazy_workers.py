"""The lazy search over worker processes: the same tree and score as in one process."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
import time
from pathlib import Path

import pytest

from romanesco.envs import make
from romanesco.errors import SpecError
from romanesco.search import (
    Progress,
    SearchInterrupted,
    _lazy,
    _rules,
    resolve_config,
    search_naive,
    search_pruned,
)
from romanesco.verify.search_checks import check_same_result

CONFIGS = {
    "mcc": dict(
        env_id="broccoli/mcc", depth=2, actions="uniform:3", grid="count:4",
        initial_states="list:-0.5,0", horizon=300,
    ),
    "cpc-ties": dict(
        env_id="broccoli/cpc", depth=2, actions="uniform:3", grid="count:2",
        initial_states="list:-0.05,0.05,0.05,0.05", horizon=60,
    ),
    "penc-two-starts": dict(
        env_id="broccoli/penc", depth=2, actions="uniform:3", grid="count:3",
        initial_states="list:0.5,0;-0.5,0.1", horizon=40,
    ),
}  # fmt: skip


@pytest.mark.parametrize("name", list(CONFIGS))
def test_two_workers_return_the_naive_search_tree(name: str) -> None:
    arguments = dict(CONFIGS[name])
    env, config = resolve_config(arguments.pop("env_id"), **arguments)
    naive = search_naive(env, config)
    for rules in (0, _rules.ALL_RULES):
        ruled = dataclasses.replace(config, rules=rules)
        check_same_result(search_pruned(env, ruled, strategy="lazy", workers=2), naive)
        # Without rules the workers' leaves partition the one process's.
        if rules == 0:
            alone = _lazy.search(env, ruled, seed=False)
            shared = _lazy.search(env, ruled, seed=False, workers=3, shards=(7, 2))
            assert (shared.key, shared.trees) == (alone.key, alone.trees)


def test_depth_3_over_workers_is_seeded_and_equal() -> None:
    env, config = resolve_config(
        "broccoli/mcc", depth=3, max_nodes=4, actions="uniform:3", grid="count:2",
        initial_states="list:-0.5,0", horizon=200,
    )  # fmt: skip
    alone = _lazy.search(env, config)
    shared = _lazy.search(env, config, workers=2)
    assert shared.finished and alone.finished
    assert (shared.key, shared.goal, shared.score) == (alone.key, alone.goal, alone.score)


def test_ctrl_c_stops_the_workers_with_the_best_tree_so_far() -> None:
    env, config = resolve_config(
        "broccoli/mcc", depth=3, max_nodes=7, actions="uniform:5", grid="increment:0.1,0.014",
        initial_states="list:-0.5,0",
    )  # fmt: skip
    reports: list[Progress] = []

    def stop(progress: Progress) -> None:
        reports.append(progress)
        if progress.seconds > 3.0:
            raise KeyboardInterrupt

    began = time.perf_counter()
    with pytest.raises(SearchInterrupted) as stopped:
        search_pruned(env, config, progress=stop, strategy="lazy", workers=2)
    # Stopped where asked (the workers are terminated, not waited for).
    assert time.perf_counter() - began < 60.0
    result = stopped.value.result
    assert result is not None and not result.proven_optimal
    assert result.score >= 95.85  # at least the depth-2 optimum it was seeded with
    # The workers' leaves are counted while they run.
    assert reports[-1].trees_considered > reports[0].trees_considered


def test_a_stopped_search_counts_the_workers_cpu_on_unfinished_shards() -> None:
    env, config = resolve_config(
        "broccoli/mcc", depth=3, max_nodes=7, actions="uniform:5", grid="increment:0.1,0.014",
        initial_states="list:-0.5,0",
    )  # fmt: skip

    def stop(progress: Progress) -> None:
        if progress.seconds > 4.0:
            raise KeyboardInterrupt

    outcome = _lazy.search(env, config, progress=stop, workers=2)
    assert not outcome.finished
    assert outcome.shards_done < outcome.shards == 2 * _lazy.SHARDS_PER_WORKER
    # Both workers ran shards that did not finish; their time and memory still count.
    assert outcome.worker_cpu_seconds > 1.0
    assert outcome.worker_peak_mib > 10.0


def test_workers_need_an_environment_a_worker_can_rebuild() -> None:
    class Renamed(type(make("broccoli/mcc"))):  # type: ignore[misc]
        pass

    env = Renamed()
    _, config = resolve_config("broccoli/mcc", depth=1, actions="uniform:2", grid="count:1")
    with pytest.raises(SpecError, match="workers > 1 need a built-in environment"):
        _lazy.search(env, config, workers=2)


@pytest.mark.parametrize(
    ("keywords", "message"),
    [
        ({"workers": 0}, "workers must be an integer >= 1, got 0"),
        ({"workers": True}, "workers must be an integer >= 1, got True"),
        ({"shards": (0, 1)}, r"shards must be \(count >= 1, level >= 1\), got \(0, 1\)"),
        ({"shards": (2, 0)}, r"shards must be \(count >= 1, level >= 1\), got \(2, 0\)"),
    ],
)
def test_bad_workers_and_shards_are_refused(keywords: dict[str, object], message: str) -> None:
    env, config = resolve_config("broccoli/mcc", depth=1, actions="uniform:2", grid="count:1")
    with pytest.raises(SpecError, match=message):
        _lazy.search(env, config, **keywords)  # type: ignore[arg-type]


def test_synth_with_two_workers_writes_the_one_process_tree(tmp_path: Path) -> None:
    trees = []
    for workers in ("1", "2"):
        out = tmp_path / workers
        subprocess.run(
            [sys.executable, "-m", "romanesco", "synth", "--env", "broccoli/mcc", "--depth", "2",
             "--actions", "uniform:3", "--grid", "count:4", "--initial-states", "list:-0.5,0",
             "--workers", workers, "--no-verify", "--out", str(out)],
            check=True, capture_output=True, text=True,
        )  # fmt: skip
        trees.append(json.loads((out / "tree.json").read_text()))
    assert trees[0] == trees[1]
