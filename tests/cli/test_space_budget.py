"""The space's size and memory computed from the specs; what cannot fit is refused first."""

from __future__ import annotations

from typing import Any

import pytest

from romanesco import _budget
from romanesco.cli import _synth, main
from romanesco.discretise import resolve_discretiser
from romanesco.envs import make
from romanesco.search import resolve_config
from romanesco.search._problem import Problem


@pytest.mark.parametrize(
    ("env", "grid", "actions", "depth", "max_nodes"),
    [
        ("broccoli/mcc", "count:9", "uniform:3", 2, None),
        ("broccoli/mcc", "count:3,0", "uniform:2", 3, 5),
        ("broccoli/mcc", "increment:0.3,0.02", "list:-1,1", 2, 2),
        ("broccoli/mcc", "list:-0.5,0.1;", "geo-progression:3", 3, None),
        ("broccoli/penc", "count:2", "uniform:2", 3, None),
        ("broccoli/mcc", "count:0", "uniform:4", 3, None),
    ],
)
def test_the_estimate_counts_what_the_search_lists(
    env: str, grid: str, actions: str, depth: int, max_nodes: int | None
) -> None:
    action_set = resolve_discretiser(actions).action_set(make(env).spec)  # type: ignore[union-attr]
    environment, config = resolve_config(
        env, grid=grid, actions=action_set, depth=depth, max_nodes=max_nodes
    )
    problem = Problem(environment, config)
    budget = _budget.estimate(
        environment.spec,
        grid=grid,
        actions=_budget.action_count(actions),
        depth=depth,
        max_nodes=max_nodes,
    )
    assert budget is not None and not budget.at_least
    # An increment's count is an upper bound: thresholds that coincide are kept once.
    exact = not grid.startswith("increment:")
    assert budget.trees == problem.size() if exact else budget.trees >= problem.size()
    assert budget.blocks == len(problem.blocks)
    assert budget.shapes == len(problem.space.shapes)
    assert budget.actions == len(config.actions.values)
    assert all(
        counted == len(built) if exact else counted >= len(built)
        for counted, built in zip(budget.thresholds, config.grid.thresholds, strict=True)
    )


@pytest.fixture
def nothing_built(monkeypatch: pytest.MonkeyPatch) -> None:
    """Fail the test if the grid or action set is built: the refusal must come first."""

    def refuse(*args: Any, **kwargs: Any) -> None:
        raise AssertionError("resolve_config ran")

    monkeypatch.setattr(_synth, "resolve_config", refuse)


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (
            ["--grid", "increment:1e-12,1e-12"],
            "--grid 'increment:1e-12,1e-12' gives 1,799,999,999,999, 140,000,000,000 thresholds "
            "per feature, about 233 TB of memory; ",
        ),
        (
            ["--actions", "uniform:100000000000"],
            "--actions 'uniform:100000000000' gives 100,000,000,000 actions, about 12 TB of memory",
        ),
        (
            ["--depth", "50"],
            "--depth 50 gives at least 4.95e+35 tree shapes and at least 7.79e+54 blocks to list",
        ),
        (["--depth", "6"], "--depth 6 gives 210,066,388,901 tree shapes and "),
    ],
)
def test_a_space_that_cannot_fit_is_refused_naming_the_flag(
    capsys: pytest.CaptureFixture[str], nothing_built: None, flags: list[str], message: str
) -> None:
    assert main(["synth", "--env", "broccoli/mcc", *flags, "--quiet"]) == 2
    err = capsys.readouterr().err
    assert f"romanesco synth: error: {message}" in err
    assert "is available: " in err


def test_the_refusal_follows_the_memory_available(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, nothing_built: None
) -> None:
    monkeypatch.setattr(_budget, "available_memory", lambda: 10_000)
    assert main(["synth", "--env", "broccoli/mcc", "--actions", "uniform:100", "--quiet"]) == 2
    assert (
        "--actions 'uniform:100' gives 100 actions, about 12 kB of memory; 10 kB is available: "
        "choose fewer --actions"
    ) in capsys.readouterr().err


def test_the_size_is_shown_before_the_search(
    capsys: pytest.CaptureFixture[str], nothing_built: None
) -> None:
    with pytest.raises(AssertionError, match="resolve_config ran"):
        main(["synth", "--env", "broccoli/mcc", "--depth", "3", "--actions", "uniform:5"])
    budget = _budget.estimate(
        make("broccoli/mcc").spec, grid="count:9", actions=5, depth=3, max_nodes=None
    )
    assert budget is not None
    assert capsys.readouterr().err == budget.describe() + "\n"
    assert budget.describe().startswith("search space: 249,956,403,606,455 trees (26 shapes, 723 ")
