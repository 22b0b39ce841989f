"""``romanesco verify search``: it passes on the real search and catches broken ones."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings

from romanesco import synthesise
from romanesco.cli import main
from romanesco.envs import make
from romanesco.errors import SpecError
from romanesco.search import (
    ActionSet,
    PredicateGrid,
    Result,
    SearchConfig,
    SearchSpace,
    search_pruned,
)
from romanesco.verify import SearchCheckFailure, check_search, search_checks
from romanesco.verify.search_checks import (
    MAX_TREES,
    Instance,
    check_deterministic,
    check_instance,
    check_monotone,
    shrunk_instances,
)

from ..tree.strategies import exactly


@pytest.fixture(scope="module")
def user_result() -> Result:
    return synthesise(
        "broccoli/mcc",
        depth=2,
        actions="uniform:5",
        grid="count:5",
        initial_states="list:-0.5,0;-0.45,0;-0.55,0.01;-0.6,0",
        horizon=400,
    )


def test_the_real_search_passes_and_the_count_is_reported() -> None:
    report = check_search(examples=25, seed=3)
    assert report.ok and report.failure is None and report.counterexample is None
    assert report.examples == 25 and report.shrink_runs == 0


def test_instances_cut_down_from_a_user_config_pass(user_result: Result) -> None:
    report = check_search(examples=15, seed=1, config=user_result.config)
    assert report.ok and report.examples == 15


USER_CONFIG = SearchConfig(
    env="broccoli/mcc",
    grid=PredicateGrid(((-0.9, -0.6, -0.3, 0.0, 0.3), (-0.05, 0.0, 0.05))),
    actions=ActionSet((-1.0, -0.5, 0.0, 0.5, 1.0)),
    initial_states=((-0.5, 0.0), (-0.4, 0.0), (-0.6, 0.0), (-0.45, 0.0)),
    initial_states_spec=None,
    horizon=999,
    depth=3,
    max_nodes=7,
    prune=True,
    aggregate="mean",
)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(instance=shrunk_instances(USER_CONFIG))
def test_cut_down_instances_take_only_the_users_values_and_fit_the_oracle(
    instance: Instance,
) -> None:
    config = instance.config
    assert config.env == "broccoli/mcc" and config.aggregate == "mean"
    assert set(config.actions.values) <= {-1.0, -0.5, 0.0, 0.5, 1.0}
    assert set(config.grid.thresholds[0]) <= {-0.9, -0.6, -0.3, 0.0, 0.3}
    assert set(config.grid.thresholds[1]) <= {-0.05, 0.0, 0.05}
    assert set(config.initial_states) <= {(-0.5, 0.0), (-0.4, 0.0), (-0.6, 0.0), (-0.45, 0.0)}
    assert 0 <= config.horizon <= 150 and config.depth <= 2
    space = SearchSpace(config.grid, config.actions, config.depth, config.max_nodes)
    assert space.count() <= MAX_TREES


def _drop_last_action(original: object) -> object:
    """A broken pruned search: it never uses the largest action."""

    def broken(env: object, config: SearchConfig, **kwargs: object) -> Result:
        values = config.actions.values
        if len(values) > 1:
            config = dataclasses.replace(config, actions=ActionSet(values[:-1]))
        return original(env, config, **kwargs)  # type: ignore[operator, no-any-return]

    return broken


def test_a_broken_pruned_search_is_caught_and_the_counterexample_shrunk(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setattr(search_checks, "search_pruned", _drop_last_action(search_pruned))
    report = check_search(examples=200, seed=0)
    assert not report.ok and report.counterexample is not None and report.failure is not None
    assert report.failure.startswith("SearchCheckFailure: ")
    assert report.examples >= 1
    config = report.counterexample.config
    # Shrunk: the smallest way to need the dropped action is two actions.
    assert len(config.actions.values) == 2 and len(config.initial_states) == 1
    # The reported instance really fails; the real search passes on it.
    with pytest.raises(SearchCheckFailure):
        check_instance(report.counterexample)
    monkeypatch.undo()
    check_instance(report.counterexample)


def _instance(horizon: int = 200) -> Instance:
    result = synthesise(
        "broccoli/mcc", depth=1, actions=[-1.0, 1.0], grid="count:3",
        initial_states="list:-0.5,0", horizon=horizon,
    )  # fmt: skip
    return Instance(make("broccoli/mcc"), result.config)


def test_monotonicity_failure_is_caught() -> None:
    instance = _instance()
    result = search_pruned(instance.env, instance.config)
    check_monotone(instance, result)
    worst = dataclasses.replace(result, score=-math.inf, goal=False)
    with pytest.raises(SearchCheckFailure, match=r"^monotonicity: the space without action -1\.0 "):
        check_monotone(instance, worst)


def test_nondeterminism_is_caught() -> None:
    instance = _instance()
    result = search_pruned(instance.env, instance.config)
    check_deterministic(instance, result)
    check_deterministic(
        instance, dataclasses.replace(result, stats=dataclasses.replace(result.stats, seconds=99.0))
    )
    moved = dataclasses.replace(result, score=math.nextafter(result.score, math.inf))
    with pytest.raises(
        SearchCheckFailure, match=exactly("determinism: two pruned runs differ: score")
    ):
        check_deterministic(instance, moved)


@pytest.mark.parametrize(("examples", "seed"), [(0, 0), (True, 0), (1, 1.5)])
def test_arguments_are_validated(examples: object, seed: object) -> None:
    with pytest.raises(
        SpecError, match=r"^(examples must be an integer >= 1|seed must be an integer), got "
    ):
        check_search(examples=examples, seed=seed)  # type: ignore[arg-type]


def test_command(
    user_result: Result,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    assert main(["verify", "search", "--examples", "5", "--seed", "2"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("5 examples, seed 2, drawn over every environment: ")
    assert (
        "not checked here: sharded == unsharded (needs worker processes; the test suite checks it)"
    ) in out
    assert out.endswith("all passed\n")
    user_result.write(tmp_path)
    assert (
        main(["verify", "search", "--config", str(tmp_path / "result.json"), "--examples", "5"])
        == 0
    )
    assert f"cut down from {tmp_path / 'result.json'} (broccoli/mcc)" in capsys.readouterr().out
    monkeypatch.setattr(search_checks, "search_pruned", _drop_last_action(search_pruned))
    assert main(["verify", "search", "--examples", "100"]) == 1
    out = capsys.readouterr().out
    assert "\nFAILED: SearchCheckFailure: " in out and "counterexample (shrunk in " in out
    assert "Instance(env=" in out


def test_command_refuses_bad_arguments(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main(["verify", "search", "--examples", "0"])
    assert exit_info.value.code == 2
    assert "argument --examples: must be an integer >= 1, got '0'" in capsys.readouterr().err
    missing = tmp_path / "missing.json"
    assert main(["verify", "search", "--config", str(missing)]) == 2
    assert f"--config: result {str(missing)!r} cannot be read" in capsys.readouterr().err
    (tmp_path / "tree.json").write_text('{"format": "romanesco.tree/1"}')
    assert main(["verify", "search", "--config", str(tmp_path / "tree.json")]) == 2
    assert "$.format: expected 'romanesco.result/1', got 'romanesco.tree/1'" in (
        capsys.readouterr().err
    )


@pytest.mark.slow
def test_a_hundred_examples_pass(capsys: pytest.CaptureFixture[str]) -> None:
    # romanesco verify search at its default, 100 examples over every environment and
    # depth 3 (500 took ten minutes of CI; the rules' own property tests are in tests/search).
    assert main(["verify", "search"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("100 examples, seed 0, ") and out.endswith("all passed\n")
