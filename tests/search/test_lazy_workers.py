"""The lazy search over worker processes: the same tree and score as in one process."""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess
import sys
import time
from pathlib import Path
from typing import Any
from unittest import mock

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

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
from romanesco.search._kernel import better
from romanesco.verify.search_checks import Instance, check_same_result, deep_instances, instances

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


def _shard_alone(
    problem: _lazy.LazyProblem, rules: int, shard: tuple[int, int, int]
) -> tuple[bool, float, tuple[int, ...]] | None:
    """One shard searched by itself, from no incumbent: its best ``(goal, score, key)``, if any."""
    incumbent = np.zeros(3)
    inc_key = np.full(problem.key_length, -1, dtype=np.int64)
    stats = np.zeros(4, dtype=np.int64)
    state = problem.new_state()
    arguments = (incumbent, inc_key, stats, np.zeros((0, 2)), state)
    while not problem.run(rules, np.array(shard, dtype=np.int64), 10**6, *arguments):
        pass
    if not incumbent[_lazy.HAVE_BEST]:
        return None
    size = problem.shapes[int(inc_key[0])].size
    key = tuple(int(v) for v in inc_key[: 3 * size + 2])
    return (bool(incumbent[_lazy.BEST_GOAL]), float(incumbent[_lazy.BEST_SCORE]), key)


@settings(
    max_examples=30,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(
    instance=instances() | deep_instances(),
    count=st.integers(2, 6),
    level=st.integers(1, 4),
)
def test_shards_pruning_apart_still_own_every_leaf(
    instance: Instance, count: int, level: int
) -> None:
    """A branch's shard is a function of its path alone, not of what the shard cut before.

    Searched apart, each shard prunes with the best of its own leaves only, so
    each explores a different part of the space above the level that parts
    them. Every leaf still has exactly one owner, so the best of the shards'
    bests (goal, then score, then the least key) is the one-shard search's.
    """
    config = dataclasses.replace(instance.config, rules=_rules.ALL_RULES)
    env = instance.env
    alone = _lazy.search(env, config, seed=False)
    problem = _lazy.LazyProblem(env, config)
    rules = _lazy.lazy_bits(config.rules)
    found = [_shard_alone(problem, rules, (count, index, level)) for index in range(count)]
    bests = [best for best in found if best is not None]
    event(f"shards that own a leaf: {'all' if len(bests) == count else 'some'}")
    best = bests[0]
    for goal, score, key in bests[1:]:
        if better(goal, score, best[0], best[1]) or (
            not better(best[0], best[1], goal, score) and key < best[2]
        ):
            best = (goal, score, key)
    goal, score, key = best
    assert (goal, key) == (alone.goal, alone.key)
    assert score == alone.score or (math.isnan(score) and math.isnan(alone.score))


@settings(
    max_examples=25,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(
    instance=instances(max_trees=400),
    count=st.integers(2, 5),
    level=st.integers(1, 4),
    ruled=st.booleans(),
)
def test_a_branch_belongs_to_the_shard_its_first_choices_hash_to(
    instance: Instance, count: int, level: int, ruled: bool
) -> None:
    """:func:`_lazy._owned`'s contract, checked at every decision of the plain-Python kernel.

    The test follows the path of choices itself (a backtrack restores the
    path's length, and the choice it forces is the next one taken) and
    hashes it with :func:`_lazy._path_hash` from the start: each time the
    kernel decides whether this shard owns the branch it is on, its verdict
    must be that of the path's first ``level`` choices.
    """
    env = make(instance.config.env, compiled=False)
    config = dataclasses.replace(instance.config, rules=_rules.ALL_RULES if ruled else 0)
    path: list[int] = []
    verdicts = [0]
    choosing = [False]
    real_choose, real_owned = _lazy._choose, _lazy._owned

    def owner_by_path(ctl: np.ndarray, shard: np.ndarray) -> bool:
        hashed = 0
        for alt in path[: ctl[_lazy.C_PATH]]:
            hashed = _lazy._path_hash(hashed, alt)
        verdicts[0] += 1
        return hashed % shard[_lazy.S_COUNT] == shard[_lazy.S_INDEX]

    def choose(*arguments: Any) -> int:
        ctl, shard = arguments[0], arguments[-1]
        before = int(ctl[_lazy.C_PATH])
        del path[before:]
        taken = int(ctl[_lazy.C_FORCED]) if ctl[_lazy.C_FORCED] >= 0 else 0
        choosing[0] = True  # its own call of _owned is checked here, once the path has it
        choice = int(real_choose(*arguments))
        choosing[0] = False
        if ctl[_lazy.C_PATH] == before + 1:
            path.append(taken)
            if before + 1 == shard[_lazy.S_LEVEL]:
                assert (choice >= 0) == owner_by_path(ctl, shard), path
        return choice

    def owned(ctl: np.ndarray, shard: np.ndarray) -> bool:
        verdict = bool(real_owned(ctl, shard))
        if shard[_lazy.S_COUNT] > 1 and not choosing[0]:
            assert verdict == owner_by_path(ctl, shard), path[: ctl[_lazy.C_PATH]]
        return verdict

    with mock.patch.object(_lazy, "_choose", choose), mock.patch.object(_lazy, "_owned", owned):
        sharded = _lazy.search(env, config, seed=False, shards=(count, level))
    assert verdicts[0] > 0
    alone = _lazy.search(env, config, seed=False)
    assert (sharded.key, sharded.goal) == (alone.key, alone.goal)
