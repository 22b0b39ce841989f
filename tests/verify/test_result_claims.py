"""``verify result`` and ``verify replay`` against documents that contradict themselves.

Each class of tampered document is written to a file and checked through the
command line: it must be refused with one line, ``refuted:`` or ``cannot
check:``, naming the JSON path, exit 1 and no traceback. The honest documents
they start from pass.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from romanesco import synthesise
from romanesco.cli import main
from romanesco.search import Result
from romanesco.verify import trace_of_result
from romanesco.verify.trace import canonical_bytes

SETTINGS: dict[str, Any] = {
    "depth": 1, "actions": "uniform:3", "grid": "count:3", "initial_states": "list:-0.5,0;-0.4,0",
    "horizon": 300,
}  # fmt: skip

Change = Callable[[dict[str, Any]], None]


@pytest.fixture(scope="module")
def result() -> Result:
    return synthesise("broccoli/mcc", **SETTINGS)


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str]:
    code = main(list(argv))
    captured = capsys.readouterr()
    assert "Traceback" not in captured.out + captured.err
    return code, captured.out + captured.err


def write(path: Path, document: dict[str, Any], *, digest: bool = False) -> Path:
    if digest:  # a forger who recomputes the trace's digest
        body = {key: value for key, value in document.items() if key != "digest"}
        document["digest"] = hashlib.sha256(canonical_bytes(body)).hexdigest()
    path.write_text(json.dumps(document))
    return path


def edited(result: Result, change: Change) -> dict[str, Any]:
    document = json.loads(result.dumps())
    change(document)
    return document


def refusals(out: str) -> list[str]:
    return [line for line in out.splitlines() if line.startswith(("refuted:", "cannot check:"))]


def test_the_honest_result_and_its_trace_pass(
    result: Result, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    result_path = write(tmp_path / "result.json", json.loads(result.dumps()))
    trace_path = tmp_path / "trace.json"
    trace_of_result(result).write(trace_path)
    code, out = run(capsys, "verify", "result", str(result_path), "--trace", str(trace_path))
    assert (code, refusals(out)) == (0, [])
    assert run(capsys, "verify", "replay", str(trace_path))[0] == 0


def leaf_paths(node: dict[str, Any], path: str = "root") -> list[tuple[str, dict[str, Any]]]:
    if "action" in node:
        return [(path, node)]
    return leaf_paths(node["le"], f"{path}.le") + leaf_paths(node["gt"], f"{path}.gt")


def _first_leaf(document: dict[str, Any]) -> tuple[str, dict[str, Any]]:
    return leaf_paths(document["tree"]["root"])[0]


def _action_not_in_set(document: dict[str, Any]) -> None:
    _first_leaf(document)[1]["action"] = 0.5


def _negative_zero_action(document: dict[str, Any]) -> None:
    # uniform:3 on broccoli/mcc is -1, 0, 1: -0.0 is not 0.0.
    document["config"]["actions"]["values"] = [-1.0, 0.0, 1.0]
    _first_leaf(document)[1]["action"] = -0.0


def _threshold_off_grid(document: dict[str, Any]) -> None:
    document["tree"]["root"]["threshold"] = document["tree"]["root"]["threshold"] + 1e-9


def _too_many_splits(document: dict[str, Any]) -> None:
    document["config"]["max_nodes"] = 0


@pytest.mark.parametrize(
    ("change", "line"),
    [
        (_action_not_in_set, "refuted: $.tree.root.le.action: action 0.5 is not in the action set"),
        (_negative_zero_action, "refuted: $.tree.root.le.action: action -0.0 is not in the action"),
        (_threshold_off_grid, "refuted: $.tree.root.threshold: threshold "),
        (_too_many_splits, "refuted: $.tree.root: size 1 exceeds the max_nodes 0"),
        (
            lambda d: d["config"]["grid"].update(spec="count:4"),
            "refuted: $.config.grid: the spec 'count:4' gives other values than the document",
        ),
        (
            lambda d: d["config"]["actions"].update(spec="uniform:2"),
            "refuted: $.config.actions: the spec 'uniform:2' gives other values",
        ),
        (
            lambda d: d["config"]["initial_states"].update(spec="list:-0.5,0;-0.3,0"),
            "refuted: $.config.initial_states: the spec 'list:-0.5,0;-0.3,0' gives other values",
        ),
        (
            lambda d: d["config"]["initial_states"].update(spec="list:-0.5,-0.0;-0.4,0"),
            "refuted: $.config.initial_states: the spec 'list:-0.5,-0.0;-0.4,0' gives other",
        ),
        (lambda d: d.update(version="forged"), "refuted: $.version: 'forged' is not a romanesco"),
        (lambda d: d.update(version="99.0.0"), "refuted: $.version: '99.0.0' is later than"),
        (
            lambda d: d["config"].update(rules=[]) or d["config"].update(rules=["later-ties"] * 2),
            "cannot check: result ",
        ),
        (
            lambda d: d["config"].update(rules=["no-such-rule"]),
            "$.config.rules[0]: expected one of 'trace-jumps'",
        ),
        (
            lambda d: d.update(discretiser={"spec": "critic:k=2", "chosen": [0.25, 0.5]}),
            "refuted: $.discretiser.chosen: not the config's actions",
        ),
        (lambda d: d.update(discretiser={"spec": "x"}), "refuted: $.discretiser: not the record"),
        (lambda d: d["stats"].update(rollouts=-1), "$.stats.rollouts: expected an integer >= 0"),
        (lambda d: d.update(extra=1), "$: expected only the keys format, version, env, config"),
    ],
    ids=[
        "action",
        "negative zero",
        "threshold",
        "max_nodes",
        "grid spec",
        "actions spec",
        "states spec",
        "states spec -0.0",
        "version",
        "later version",
        "repeated rules",
        "unknown rule",
        "critic record",
        "unknown record",
        "stats",
        "unknown key",
    ],
)
def test_a_self_contradicting_result_is_refused_in_one_line(
    result: Result, tmp_path: Path, capsys: pytest.CaptureFixture[str], change: Change, line: str
) -> None:
    path = write(tmp_path / "result.json", edited(result, change))
    code, out = run(capsys, "verify", "result", str(path))
    assert code == 1
    assert any(line in refusal for refusal in refusals(out)), out


def test_a_repeated_key_is_refused_not_resolved(
    result: Result, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    text = result.dumps().replace('"horizon": 300,', '"horizon": 300, "horizon": 301,', 1)
    path = tmp_path / "result.json"
    path.write_text(text)
    code, out = run(capsys, "verify", "result", str(path))
    assert code == 1
    assert refusals(out) == [
        f"cannot check: result {str(path)!r}: $.config: expected each key once, got 'horizon' twice"
    ]


def test_the_trace_of_another_search_is_refused_by_its_config_digest(
    result: Result, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # The same tree and rollout, but the trace says it is of a search with another grid spec.
    trace = json.loads(trace_of_result(result).dumps())
    trace["config"]["source"]["config"]["grid"]["spec"] = None
    trace_path = write(tmp_path / "trace.json", trace, digest=True)
    result_path = write(tmp_path / "result.json", json.loads(result.dumps()))
    code, out = run(capsys, "verify", "result", str(result_path), "--trace", str(trace_path))
    assert code == 1
    assert refusals(out)[0].startswith(
        "refuted: $.config.source.config (trace): another search's config (sha256 "
    )


def test_forged_steps_are_replayed_and_refused_by_verify_result(
    result: Result, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    trace = json.loads(trace_of_result(result).dumps())
    step = trace["episodes"][0]["steps"][2]
    step["state"][1] = (float.fromhex(step["state"][1]) * 2).hex()
    trace_path = write(tmp_path / "trace.json", trace, digest=True)
    result_path = write(tmp_path / "result.json", json.loads(result.dumps()))
    code, out = run(capsys, "verify", "result", str(result_path), "--trace", str(trace_path))
    assert code == 1
    [refusal] = refusals(out)
    assert refusal.startswith(
        "refuted: $.episodes (trace): the recorded steps are not the tree's: "
        "episode 0 at step 2: state[1] is "
    )


def test_a_negative_zero_initial_state_in_the_trace_is_not_the_results(
    result: Result, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    trace = json.loads(trace_of_result(result).dumps())
    assert trace["config"]["initial_states"][0][1] == "0x0.0p+0"
    trace["config"]["initial_states"][0][1] = "-0x0.0p+0"
    trace_path = write(tmp_path / "trace.json", trace, digest=True)
    result_path = write(tmp_path / "result.json", json.loads(result.dumps()))
    code, out = run(capsys, "verify", "result", str(result_path), "--trace", str(trace_path))
    assert code == 1
    assert refusals(out) == ["refuted: $.config.initial_states (trace): not the result's"]


def _swap_features(trace: dict[str, Any]) -> None:
    features = trace["config"]["tree"]["features"]
    features.reverse()


@pytest.mark.parametrize(
    ("change", "line"),
    [
        (
            _swap_features,
            "$.config.tree.features: velocity, position, not broccoli/mcc's position, velocity",
        ),
        (
            lambda t: t["config"].update(colour="red"),
            "$.config: expected only the keys env, tree, initial_states, horizon, source, "
            "got the key 'colour'",
        ),
        (
            lambda t: t["config"]["source"].update(format="romanesco.result/9"),
            "$.config.source.format: expected 'romanesco.result/1', got 'romanesco.result/9'",
        ),
        (
            lambda t: t["config"]["source"]["config"].update(seed=1),
            "$.config.source.config: expected only the keys env, grid",
        ),
    ],
    ids=["swapped feature names", "unknown key", "source format", "unknown source key"],
)
def test_verify_replay_refuses_a_consistently_signed_edit(
    result: Result, tmp_path: Path, capsys: pytest.CaptureFixture[str], change: Change, line: str
) -> None:
    trace = json.loads(trace_of_result(result).dumps())
    change(trace)
    path = write(tmp_path / "trace.json", trace, digest=True)
    code, out = run(capsys, "verify", "replay", str(path), "--only", "ir")
    assert code == 1
    assert line in out


def test_verify_replay_refuses_a_repeated_key(
    result: Result, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # A first-wins reader would see the first tree; the digest covers the last.
    text = trace_of_result(result).dumps()
    tree = json.dumps(json.loads(text)["config"]["tree"])
    text = text.replace('"config": {', '"config": {"tree": ' + tree + ", ", 1)
    path = tmp_path / "trace.json"
    path.write_text(text)
    code, out = run(capsys, "verify", "replay", str(path))
    assert code == 1
    assert out == (
        f"cannot check: trace {str(path)!r}: $.config: expected each key once, got 'tree' twice\n"
    )


@pytest.fixture(scope="module")
def worse(result: Result) -> dict[str, Any]:
    """A depth-0 result's tree and returns, claimed optimal in the depth-1 space."""
    leaf = synthesise("broccoli/mcc", **{**SETTINGS, "depth": 0})
    document = json.loads(result.dumps())
    honest = json.loads(leaf.dumps())
    for key in ("tree", "score", "goal", "returns", "reached_goal"):
        document[key] = honest[key]
    return document


def test_verify_result_search_refuses_a_worse_tree_claimed_optimal(
    result: Result, worse: dict[str, Any], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert worse["score"] < result.score
    path = write(tmp_path / "result.json", worse)
    # Without --search every other claim holds: the leaf lies in the space and scores so.
    assert run(capsys, "verify", "result", str(path))[0] == 0
    code, out = run(capsys, "verify", "result", str(path), "--search")
    assert code == 1
    assert refusals(out) == [
        f"refuted: $.proven_optimal: the space's optimum scores {result.score!r} "
        f"(goal {result.goal}); the result's tree scores {worse['score']!r} (goal False)"
    ]
    honest = write(tmp_path / "honest.json", json.loads(result.dumps()))
    code, out = run(capsys, "verify", "result", str(honest), "--search")
    assert (code, refusals(out)) == (0, [])
    assert "it scores the space's optimum" in out


def test_verify_result_search_says_what_its_budget_left_unchecked(
    worse: dict[str, Any], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = write(tmp_path / "result.json", worse)
    code, out = run(capsys, "verify", "result", str(path), "--search-budget", "0")
    assert code == 0
    assert "not checked: optimality: the search took longer than the budget (0.0 s)" in out


def _paths(value: Any, path: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    found = [path]
    if isinstance(value, dict):
        for key, item in value.items():
            found += _paths(item, (*path, key))
    if isinstance(value, list):
        for index, item in enumerate(value):
            found += _paths(item, (*path, index))
    return found


ODD = [None, True, -1, 10**400, 1e308, "x", "nan", [], {}, -0.0, 0.5, [1.0], {"a": 1}]


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_no_edit_of_a_result_ends_in_a_traceback(
    result: Result, tmp_path_factory: pytest.TempPathFactory, data: st.DataObject
) -> None:
    document = json.loads(result.dumps())
    where = data.draw(st.sampled_from(_paths(document)[1:]))
    target = document
    for key in where[:-1]:
        target = target[key]
    target[where[-1]] = data.draw(st.sampled_from(ODD))
    path = tmp_path_factory.mktemp("edit") / "result.json"
    path.write_text(json.dumps(document))
    code = main(["verify", "result", str(path)])
    assert code in (0, 1)
