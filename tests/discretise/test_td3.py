"""td3: the paper's teacher method, from a real (tiny) TD3 teacher to the searched trees."""

from __future__ import annotations

import itertools
import json
import math
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from romanesco.cli import main
from romanesco.discretise import (
    TD3Sets,
    dedupe,
    draw_representative_sets,
    resolve_discretiser,
    synthesise,
)
from romanesco.errors import SpecError
from romanesco.search import Result

SETTINGS: dict[str, Any] = dict(depth=1, grid="count:3", initial_states="gym-seeds:0-1", horizon=40)
SPEC = "td3:teacher=train,timesteps=300,seed=2,states=3,actions=4,sets=3,mean_tol=0.2,std_tol=0.2"


@pytest.fixture(scope="module")
def result() -> Result:
    return synthesise("Pendulum-v1", actions=SPEC, **SETTINGS)


def test_the_defaults_are_the_papers() -> None:
    td3 = resolve_discretiser("td3")
    assert isinstance(td3, TD3Sets)
    assert (td3.states, td3.actions, td3.sets, td3.dedupe, td3.seed) == (10, 8, 5, 0.01, 0)
    assert td3.source.teacher == "shipped"


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("td3:sets=0", r"parameter sets must be >= 1, got 0 in 'td3:sets=0'"),
        ("td3:actions=many", r"parameter actions must be a whole number, got 'many'"),
        ("td3:mean_tol=-1", r"parameter mean_tol must be a finite number >= 0, got '-1'"),
        ("td3:dedupe=nan", r"parameter dedupe must be a finite number >= 0, got 'nan'"),
        ("td3:colour=red", r"td3 has no parameter 'colour'"),
        ("td3:timesteps=10", r"parameter timesteps needs teacher=train, got teacher='shipped'"),
        ("td3:seed=1,seed=2", r"parameter seed is given twice"),
    ],
)
def test_spec_errors_name_the_parameter_and_the_value(spec: str, message: str) -> None:
    with pytest.raises(SpecError, match=message):
        resolve_discretiser(spec)


def test_a_teacher_for_another_environment_is_refused() -> None:
    from romanesco.teacher import shipped_teacher_path

    path = shipped_teacher_path("Pendulum-v1")
    with pytest.raises(SpecError, match=r"teacher must be a teacher for MountainCarContinuous-v0"):
        synthesise("MountainCarContinuous-v0", actions=f"td3:teacher={path}", **SETTINGS)


pools = st.lists(
    st.floats(-2.0, 2.0, allow_nan=False).map(lambda v: float(np.float32(v))),
    min_size=4, max_size=40,
)  # fmt: skip


@given(pools, st.integers(1, 4), st.floats(0.0, 1.0), st.floats(0.0, 1.0), st.integers(0, 9))
@settings(max_examples=60, deadline=None)
def test_accepted_sets_are_representative_and_rejected_ones_are_not(
    pool: list[float], size: int, mean_tol: float, std_tol: float, seed: int
) -> None:
    values = np.array(pool)
    mean, std = float(np.mean(values)), float(np.std(values))
    try:
        drawn = draw_representative_sets(
            values, size, 2, mean_tolerance=mean_tol, std_tolerance=std_tol, tries=30,
            rng=np.random.default_rng(seed),
        )  # fmt: skip
    except SpecError as error:
        assert "no representative set" in str(error) and "in 30 tries" in str(error)
        drawn = None
    # Replay the generator: every draw before an accepted one was rejected.
    rng = np.random.default_rng(seed)
    expected: list[tuple[list[float], int]] | None = []
    for _ in range(2):
        for attempt in range(1, 31):
            draw = values[rng.choice(len(values), size=size, replace=False)]
            good = abs(np.mean(draw) - mean) <= mean_tol and abs(np.std(draw) - std) <= std_tol
            if good:
                assert expected is not None
                expected.append(([float(v) for v in draw], attempt))
                break
        else:
            expected = None  # 30 rejections: the discretiser gives up
            break
    assert drawn == expected


def test_an_unrepresentative_pool_stops_with_a_clear_error() -> None:
    pool = np.array([-1.0, 1.0] * 10)
    with pytest.raises(SpecError, match=r"no representative set 1 in 50 tries .* raise mean_tol"):
        # Three draws from +-1 never have the pool's mean 0 within 0.1.
        draw_representative_sets(
            pool, 3, 1, mean_tolerance=0.1, std_tolerance=1.0, tries=50,
            rng=np.random.default_rng(0),
        )  # fmt: skip


def test_dedupe_merges_values_within_the_tolerance_of_the_last_kept() -> None:
    assert dedupe([0.0, 0.01, 0.02, 0.025, 0.5], 0.01) == [0.0, 0.02, 0.5]
    assert dedupe([0.3, -0.3, 0.3], 0.0) == [-0.3, 0.3]


@given(st.lists(st.floats(-2.0, 2.0, allow_nan=False), min_size=1), st.floats(0.0, 0.5))
def test_dedupe_keeps_spread_out_input_values_covering_every_input(
    values: list[float], within: float
) -> None:
    kept = dedupe(values, within)
    assert set(kept) <= set(values)
    assert all(b - a > within for a, b in itertools.pairwise(kept))
    for value in values:
        assert any(0.0 <= value - k <= within for k in kept)


def test_the_record_holds_the_pool_and_every_set(result: Result) -> None:
    record = result.discretiser
    assert record is not None and record["spec"] == SPEC and record["seed"] == 2
    teacher = record["teacher"]
    assert teacher["source"] == "train" and teacher["timesteps"] == 300 and teacher["seed"] == 2
    assert len(teacher["rollout_initial_states"]) == 3 and teacher["rollout_steps"] == [200] * 3
    pool = record["pool"]
    assert pool["size"] == 600 and -2.0 <= pool["min"] <= pool["max"] <= 2.0
    assert record["tolerances"] == {"mean": 0.8, "std": 0.8}  # 0.2 of the range 4
    assert len(record["sets"]) == 3
    for entry in record["sets"]:
        assert len(entry["drawn"]) == 4
        assert abs(entry["mean"] - pool["mean"]) <= 0.8 and abs(entry["std"] - pool["std"]) <= 0.8
        assert entry["actions"] == dedupe(entry["drawn"], 0.01)
        alone = synthesise("Pendulum-v1", actions=entry["actions"], **SETTINGS)
        assert entry["tree"] == alone.tree.to_json()
        assert (entry["score"], entry["goal"]) == (alone.score, alone.goal)


def test_the_best_set_is_the_answer(result: Result) -> None:
    record = result.discretiser
    assert record is not None
    sets = record["sets"]
    best = min(range(3), key=lambda i: (not sets[i]["goal"], -sets[i]["score"], i))
    assert record["best"] == best
    assert result.tree.to_json() == sets[best]["tree"] and result.score == sets[best]["score"]
    assert list(result.config.actions.values) == sets[best]["actions"]
    assert math.isfinite(result.score)


def test_the_record_round_trips_through_the_result_json(result: Result) -> None:
    assert Result.from_json(json.loads(result.dumps())) == result


@pytest.mark.slow
def test_synth_runs_td3_with_a_shipped_teacher(
    tmp_path: Any, capsys: pytest.CaptureFixture[str]
) -> None:
    code = main(
        ["synth", "--env", "CartPoleContinuous-v1", "--actions", "td3:sets=2,mean_tol=0.1",
         "--depth", "1", "--grid", "count:3", "--initial-states", "gym-seeds:0-1",
         "--horizon", "100", "--out", str(tmp_path), "--json", "--quiet", "--no-verify"]
    )  # fmt: skip
    assert code == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed["discretiser"]["spec"] == "td3:sets=2,mean_tol=0.1"
    assert len(printed["discretiser"]["sets"]) == 2
    written = json.loads((tmp_path / "result.json").read_text())
    assert written == printed


def test_synth_names_the_flag_for_a_bad_td3_spec(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["synth", "--actions", "td3:sets=x", "--quiet"]) == 2
    assert "--actions td3 parameter sets must be a whole number, got 'x'" in capsys.readouterr().err


def test_ctrl_c_in_a_set_leaves_no_result() -> None:
    from romanesco.search import Progress, SearchInterrupted, resolve_config

    env, config = resolve_config(
        "MountainCarContinuous-v0", actions=[1.0], **{**SETTINGS, "grid": "count:9"}
    )
    stages: list[str] = []

    def interrupt(progress: Progress) -> None:
        if stages[-1] == "set 2/2":
            raise KeyboardInterrupt

    td3 = resolve_discretiser("td3:sets=2,mean_tol=0.2,std_tol=0.2")
    assert isinstance(td3, TD3Sets)
    with pytest.raises(SearchInterrupted) as caught:
        td3.run(env, config, progress=interrupt, stage=stages.append)
    assert caught.value.result is None
    assert stages == ["teacher", "set 1/2", "set 2/2"]
