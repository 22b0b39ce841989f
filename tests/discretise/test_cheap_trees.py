"""cheap-trees: Algorithm 1, its Theorem 1 certificate and the reduction figures."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

import romanesco
from romanesco.cli import main
from romanesco.discretise import CheapTrees, resolve_discretiser, synthesise
from romanesco.errors import ResultFormatError, SpecError
from romanesco.search import Progress, Result, SearchInterrupted, resolve_config
from romanesco.tree import Leaf, Node, TreeDocument
from romanesco.verify import check_theorem1

from ..tree.strategies import exactly

SETTINGS: dict[str, Any] = dict(
    depth=1, grid="count:3", initial_states="list:-0.5,0;-0.4,0", horizon=300
)
SPEC = "cheap-trees:n=4,k=3,m=2,seed=1"


@pytest.fixture(scope="module")
def result() -> Result:
    return synthesise("broccoli/mcc", actions=SPEC, **SETTINGS)


def test_the_defaults_are_the_papers() -> None:
    assert resolve_discretiser("cheap-trees") == CheapTrees("cheap-trees", n=6, k=8, m=3, seed=0)


def test_samples_draw_half_positive_half_negative_actions() -> None:
    cheap = CheapTrees("cheap-trees:n=5,k=4", n=5, k=4)
    samples = cheap.sample_actions(-2.0, 1.0)
    assert len(samples) == 4
    for actions in samples:
        assert len([a for a in actions if 0 <= a <= 1]) == 3
        assert len([a for a in actions if -2 <= a < 0]) == 2
    assert cheap.sample_actions(-2.0, 1.0) == samples  # the seed fixes the draws
    assert CheapTrees("cheap-trees", n=5, k=4, seed=1).sample_actions(-2.0, 1.0) != samples
    rounded = CheapTrees("cheap-trees", n=5, k=4, round=1).sample_actions(-2.0, 1.0)
    assert all(round(a, 1) == a for actions in rounded for a in actions)


def test_the_record_holds_every_sample_and_the_seed(result: Result) -> None:
    record = result.discretiser
    assert record is not None
    assert record["spec"] == SPEC and record["seed"] == 1
    drawn = CheapTrees.parse(SPEC, SPEC.partition(":")[2]).sample_actions(-1.0, 1.0)
    assert [s["actions"] for s in record["samples"]] == drawn
    for sample in record["samples"]:
        alone = synthesise("broccoli/mcc", actions=sample["actions"], **SETTINGS)
        assert sample["tree"] == alone.tree.to_json()
        assert (sample["score"], sample["goal"]) == (alone.score, alone.goal)


def test_the_top_trees_are_the_best_and_give_the_final_actions(result: Result) -> None:
    record = result.discretiser
    assert record is not None
    samples = record["samples"]
    order = sorted(range(3), key=lambda i: (not samples[i]["goal"], -samples[i]["score"], i))
    assert record["top"] == order[:2]
    union = {
        node.action
        for i in record["top"]
        for node in _tree(samples[i]).nodes()
        if isinstance(node, Leaf)
    }
    assert result.config.actions.values == tuple(sorted(union))
    assert result.config.actions.spec == "list:" + ",".join(repr(a) for a in sorted(union))


def test_the_certificate_holds_and_the_verifier_accepts_it(result: Result, tmp_path: Path) -> None:
    record = result.discretiser
    assert record is not None
    best = max(s["score"] for s in record["samples"])
    assert record["certificate"] == {
        "best_sample_score": best,
        "final_score": result.score,
        "precondition_holds": True,
        "holds": True,
    }
    assert result.score >= best
    check = check_theorem1(result, record)
    assert check.ok and check.precondition_holds and check.problems == ()
    path, _ = result.write(tmp_path)
    assert main(["verify", "theorem1", str(path)]) == 0


def test_the_reduction_figures(result: Result) -> None:
    record = result.discretiser
    assert record is not None
    unique = {a for s in record["samples"] for a in s["actions"]}
    final = len(result.config.actions.values)
    assert record["reduction"] == {
        "unique_sampled_actions": len(unique),
        "final_actions": final,
        "reduction": 1.0 - final / len(unique),
    }
    assert len(unique) == 12 and final <= 4  # 3 samples of 4 distinct draws; 2 depth-1 trees


def test_a_fixed_seed_gives_the_same_result(result: Result) -> None:
    again = synthesise("broccoli/mcc", actions=SPEC, **SETTINGS)
    assert again.tree == result.tree and again.score == result.score
    assert json.dumps(again.discretiser) == json.dumps(result.discretiser)
    other = synthesise("broccoli/mcc", actions=SPEC.replace("seed=1", "seed=2"), **SETTINGS)
    assert other.discretiser is not None and result.discretiser is not None
    assert other.discretiser["samples"][0]["actions"] != result.discretiser["samples"][0]["actions"]


def test_the_record_round_trips_through_the_result_json(result: Result) -> None:
    back = Result.from_json(json.loads(result.dumps()))
    assert back == result
    plain = synthesise("broccoli/mcc", actions="uniform:2", **SETTINGS)
    assert "discretiser" not in plain.to_json()
    assert Result.from_json(plain.to_json()).discretiser is None
    with pytest.raises(
        ResultFormatError, match=exactly("result: $.discretiser: expected an object, got [1]")
    ):
        Result.from_json({**plain.to_json(), "discretiser": [1]})


def test_cheaper_samples_with_a_smaller_depth() -> None:
    result = synthesise(
        "broccoli/mcc", actions="cheap-trees:n=4,k=2,m=1,seed=0,depth=0", **SETTINGS
    )
    record = result.discretiser
    assert record is not None
    assert all(isinstance(_tree(s), Leaf) for s in record["samples"])
    assert record["certificate"]["holds"] and record["certificate"]["precondition_holds"]
    assert check_theorem1(result, record).ok


def test_the_reference_search_finds_the_same_record(result: Result) -> None:
    naive = synthesise("broccoli/mcc", actions=SPEC, naive=True, **SETTINGS)
    assert naive.tree == result.tree and naive.score == result.score
    assert naive.discretiser is not None and result.discretiser is not None
    assert naive.discretiser["samples"] == result.discretiser["samples"]
    assert naive.stats.trees_considered > result.stats.trees_considered  # it did not prune


@pytest.mark.parametrize("stop_at", ["sample 2/3", "final"])
def test_ctrl_c_in_a_sample_leaves_no_result_and_in_the_final_search_the_best_so_far(
    stop_at: str,
) -> None:
    env, config = resolve_config("broccoli/mcc", actions=[1.0], **{**SETTINGS, "grid": "count:9"})
    stages: list[str] = []

    def interrupt(progress: Progress) -> None:
        if stages[-1] == stop_at:
            raise KeyboardInterrupt

    cheap = resolve_discretiser(SPEC)
    assert isinstance(cheap, CheapTrees)
    with pytest.raises(SearchInterrupted) as caught:
        cheap.run(env, config, progress=interrupt, stage=stages.append)
    if stop_at == "final":
        assert caught.value.result is not None
        assert not caught.value.result.proven_optimal
        assert caught.value.result.discretiser is None
        assert caught.value.reason is None
    else:
        assert caught.value.result is None
        assert caught.value.reason == (
            "interrupted in sample search 2 of 3, before the final search; "
            "cheap-trees has no tree to report"
        )


def test_sample_shapes_larger_than_the_search_are_refused() -> None:
    with pytest.raises(
        SpecError,
        match=exactly(
            "actions cheap-trees parameter depth must be <= the search depth (1), got 2 "
            "in 'cheap-trees:depth=2'"
        ),
    ):
        synthesise("broccoli/mcc", actions="cheap-trees:depth=2", **SETTINGS)


def test_the_package_synthesise_takes_every_discretiser() -> None:
    assert romanesco.synthesise is synthesise
    result = romanesco.synthesise("broccoli/mcc", actions="geo-recession:4", **SETTINGS)
    assert result.config.actions.values == (-1.0, -0.5, 0.5, 1.0)
    assert result.config.actions.spec == "geo-recession:4"
    plain = romanesco.synthesise("broccoli/mcc", actions=[-1.0, 1.0], **SETTINGS)
    same = synthesise("broccoli/mcc", actions=[-1.0, 1.0], **SETTINGS)
    assert (plain.config, plain.tree, plain.score) == (same.config, same.tree, same.score)


def test_the_command_runs_cheap_trees(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    argv = [
        "synth", "--env", "broccoli/mcc", "--depth", "1", "--grid", "count:3",
        "--initial-states", "list:-0.5,0;-0.4,0", "--horizon", "300",
        "--actions", SPEC, "--out", str(tmp_path), "--no-verify", "--quiet",
    ]  # fmt: skip
    assert main(argv) == 0
    written = json.loads((tmp_path / "result.json").read_text())
    assert written["discretiser"]["spec"] == SPEC
    assert written["discretiser"]["certificate"]["holds"] is True
    capsys.readouterr()
    assert main(["verify", "theorem1", str(tmp_path / "result.json")]) == 0


def test_the_progress_bar_names_each_search(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = [
        "synth", "--env", "broccoli/mcc", "--depth", "1", "--grid", "count:3",
        "--initial-states", "list:-0.5,0;-0.4,0", "--horizon", "300",
        "--actions", SPEC, "--out", str(tmp_path), "--no-verify",
    ]  # fmt: skip
    assert main(argv) == 0
    stages = [line.partition("  [")[0] for line in capsys.readouterr().err.splitlines()]
    assert stages == ["sample 1/3", "sample 2/3", "sample 3/3", "final"]


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        (
            "cheap-trees:m=9",
            "--actions cheap-trees parameter m must be <= k (8), got 9 in 'cheap-trees:m=9'",
        ),
        ("geo-recession:-1", "--actions geo-recession:n needs n >= 1, got 'geo-recession:-1'"),
        (
            "cheap-trees:depth=2",
            "--actions cheap-trees parameter depth must be <= the search depth (1), got 2 "
            "in 'cheap-trees:depth=2'",
        ),
    ],
)
def test_the_command_refuses_bad_specs_with_exit_2(
    spec: str, message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["synth", "--env", "broccoli/mcc", "--depth", "1", "--actions", spec]
    assert main([*argv, "--out", str(tmp_path), "--quiet"]) == 2
    assert capsys.readouterr().err == f"romanesco synth: error: {message}\n"


def _tree(sample: dict[str, Any]) -> Node:
    return TreeDocument.from_json(sample["tree"]).root


def test_the_command_says_a_sample_search_was_interrupted(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    def interrupted(*args: object, **kwargs: object) -> Result:
        raise SearchInterrupted(None)  # as a search does on Ctrl-C before scoring a tree

    monkeypatch.setattr("romanesco.discretise._api.search_pruned", interrupted)
    argv = [
        "synth", "--env", "broccoli/mcc", "--depth", "1", "--grid", "count:3",
        "--initial-states", "list:-0.5,0", "--horizon", "300",
        "--actions", SPEC, "--out", str(tmp_path / "out"), "--no-verify", "--quiet",
    ]  # fmt: skip
    assert main(argv) == 130
    assert capsys.readouterr().err == (
        "romanesco synth: interrupted in sample search 1 of 3, before the final search; "
        "cheap-trees has no tree to report\n"
    )
    assert not (tmp_path / "out").exists()
