"""critic: the facility-location MIP against brute force, and the discretiser end to end."""

from __future__ import annotations

import itertools
import json
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from romanesco.discretise import CriticActions, facility_location, resolve_discretiser, synthesise
from romanesco.discretise._critic import aggregate_states, set_value
from romanesco.errors import SpecError
from romanesco.search import Result

SETTINGS: dict[str, Any] = dict(depth=1, grid="count:3", initial_states="gym-seeds:0-1", horizon=40)
SPEC = "critic:k=3,grid=9,states=2,max_states=60"


@st.composite
def instances(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray, int]:
    rows, columns = draw(st.integers(1, 6)), draw(st.integers(1, 6))
    # Whole numbers keep every objective exact, so "equal" means equal.
    values = draw(st.lists(st.integers(-20, 20), min_size=rows * columns, max_size=rows * columns))
    weights = draw(st.lists(st.integers(1, 4), min_size=rows, max_size=rows))
    k = draw(st.integers(1, columns))
    return np.array(values, float).reshape(rows, columns), np.array(weights, float), k


@given(instances())
@settings(max_examples=60, deadline=None)
def test_the_mip_finds_the_brute_force_optimum(
    instance: tuple[np.ndarray, np.ndarray, int],
) -> None:
    values, weights, k = instance
    brute = max(
        set_value(values, weights, subset)
        for subset in itertools.combinations(range(values.shape[1]), k)
    )
    choice = facility_location(values, k, weights)
    assert len(choice.chosen) == k and len(set(choice.chosen)) == k
    assert choice.objective == brute
    assert choice.objective == set_value(values, weights, choice.chosen)
    assert choice.status == "optimal"
    # The solver saw values shifted by their minimum: the same optimum up to that constant.
    shifted = brute - values.min() * weights.sum()
    assert abs(choice.solver_objective - shifted) <= 1e-6 * max(1.0, abs(shifted))


def test_the_mip_refuses_bad_k() -> None:
    with pytest.raises(SpecError, match=r"k must be between 1 and the 3 candidates, got 4"):
        facility_location(np.zeros((2, 3)), 4)


def test_identical_states_merge_with_their_count_as_weight() -> None:
    obs = np.array([[1.0, 2.0], [0.0, 1.0], [1.0, 2.0], [1.0, 2.0]])
    rows, weights = aggregate_states(obs, 10, np.random.default_rng(0))
    assert rows.tolist() == [[0.0, 1.0], [1.0, 2.0]] and weights.tolist() == [1.0, 3.0]
    kept, kept_weights = aggregate_states(
        np.arange(20.0).reshape(10, 2), 4, np.random.default_rng(0)
    )
    assert len(kept) == 4 and kept_weights.tolist() == [1.0] * 4
    assert kept.tolist() == sorted(kept.tolist())


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("critic:k=0", r"parameter k must be >= 1, got 0 in 'critic:k=0'"),
        ("critic:k=9,grid=5", r"parameter k must be <= grid \(5\), got 9"),
        ("critic:grid=1", r"parameter grid must be >= 2, got 1"),
        ("critic:k=2,depth=3", r"critic has no parameter 'depth'"),
        ("critic:k=x", r"parameter k must be a whole number, got 'x'"),
    ],
)
def test_spec_errors_name_the_parameter_and_the_value(spec: str, message: str) -> None:
    with pytest.raises(SpecError, match=message):
        resolve_discretiser(spec)


def test_the_positional_form_and_the_grid() -> None:
    critic = resolve_discretiser("critic:4")
    assert isinstance(critic, CriticActions) and critic.k == 4 and critic.grid == 41
    assert CriticActions("c", critic.source, grid=41).candidates(-2.0, 2.0) == [
        round(-2.0 + 0.1 * i, 10) for i in range(41)
    ]  # fmt: skip


@pytest.fixture(scope="module")
def result() -> Result:
    return synthesise("Pendulum-v1", actions=SPEC, **SETTINGS)


def test_the_chosen_actions_maximise_the_shipped_critic(result: Result) -> None:
    from romanesco.discretise._teacher_source import teacher_rollout
    from romanesco.envs import make
    from romanesco.teacher import shipped_teacher

    record = result.discretiser
    assert record is not None and record["spec"] == SPEC
    grid = CriticActions("c", None, grid=9).candidates(-2.0, 2.0)  # type: ignore[arg-type]
    assert record["grid"] == grid
    chosen = record["chosen"]
    assert len(chosen) == 3 and set(chosen) <= set(grid)
    assert list(result.config.actions.values) == chosen
    assert record["visited_states"] == 400 and record["states_used"] == 60
    assert record["solver"]["status"] == "optimal" and record["solver"]["name"] == "HIGHS"
    # Recompute the critic table and check the choice against every 3-subset.
    teacher = shipped_teacher("Pendulum-v1")
    _, episodes = teacher_rollout(make("Pendulum-v1"), teacher, 2, 0)
    rows, weights = aggregate_states(episodes.pooled_observations(), 60, np.random.default_rng(0))
    q = np.stack([teacher.q_values(rows, np.full(len(rows), a)) for a in grid], axis=1)
    columns = tuple(grid.index(a) for a in chosen)
    assert record["objective"] == set_value(q, weights, columns)
    best = max(set_value(q, weights, s) for s in itertools.combinations(range(9), 3))
    # HiGHS proves optimality up to its feasibility tolerance on these float values.
    assert record["objective"] >= best - 1e-9 * abs(best)


def test_the_record_round_trips_through_the_result_json(result: Result) -> None:
    assert Result.from_json(json.loads(result.dumps())) == result


def test_ctrl_c_in_the_search_keeps_the_best_tree_so_far_and_the_record() -> None:
    from romanesco.search import Progress, SearchInterrupted, resolve_config

    env, config = resolve_config(
        "MountainCarContinuous-v0", actions=[1.0], **{**SETTINGS, "grid": "count:9"}
    )
    stages: list[str] = []

    def interrupt(progress: Progress) -> None:
        if progress.best_score is not None:
            raise KeyboardInterrupt

    critic = resolve_discretiser("critic:k=3,grid=5")
    assert isinstance(critic, CriticActions)
    with pytest.raises(SearchInterrupted) as caught:
        critic.run(env, config, progress=interrupt, stage=stages.append)
    partial = caught.value.result
    assert partial is not None and not partial.proven_optimal
    assert partial.discretiser is not None
    assert list(partial.config.actions.values) == partial.discretiser["chosen"]
    assert stages == ["teacher", "search"]


@pytest.mark.slow
def test_synth_json_prints_only_the_json_in_a_fresh_process(tmp_path: Any) -> None:
    import subprocess
    import sys

    # HiGHS prints a banner on its first use in a process; it must not reach stdout.
    completed = subprocess.run(
        [sys.executable, "-m", "romanesco", "synth", "--env", "MountainCarContinuous-v0",
         "--actions", "critic:k=2,grid=5", "--depth", "1", "--grid", "count:3",
         "--initial-states", "gym-seeds:0-1", "--horizon", "50", "--out", str(tmp_path),
         "--json", "--quiet", "--no-verify"],
        capture_output=True, text=True, check=True,
    )  # fmt: skip
    printed = json.loads(completed.stdout)
    assert printed["discretiser"]["spec"] == "critic:k=2,grid=5"
    assert printed["discretiser"]["solver"]["status"] == "optimal"
    assert printed == json.loads((tmp_path / "result.json").read_text())
