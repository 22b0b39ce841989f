"""``romanesco.result/1`` read strictly, and ``verify result`` re-deriving what a result claims."""

from __future__ import annotations

import copy
import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from romanesco import synthesise
from romanesco.cli import main
from romanesco.errors import ResultFormatError
from romanesco.search import Result
from romanesco.verify import trace_of_result

SETTINGS: dict[str, Any] = {
    "depth": 1, "actions": "uniform:2", "grid": "count:3", "initial_states": "list:-0.5,0;-0.4,0",
}  # fmt: skip


@pytest.fixture(scope="module")
def result() -> Result:
    return synthesise("broccoli/mcc", **SETTINGS)


def _set(*keys: str | int, value: Any) -> Callable[[dict[str, Any]], None]:
    def change(document: dict[str, Any]) -> None:
        target: Any = document
        for key in keys[:-1]:
            target = target[key]
        target[keys[-1]] = value

    return change


def _drop(*keys: str) -> Callable[[dict[str, Any]], None]:
    def change(document: dict[str, Any]) -> None:
        target: Any = document
        for key in keys[:-1]:
            target = target[key]
        del target[keys[-1]]

    return change


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (
            _set("config", "horizon", value=1.5),
            "$.config.horizon: expected an integer >= 0, got 1.5",
        ),
        (
            _set("config", "horizon", value="999"),
            "$.config.horizon: expected an integer >= 0, got '999'",
        ),
        (
            _set("config", "horizon", value=True),
            "$.config.horizon: expected an integer >= 0, got True",
        ),
        (_set("config", "depth", value=-1), "$.config.depth: expected an integer >= 0, got -1"),
        (_set("score", value="nan"), "$.score: expected the min of the returns, "),
        (
            _set("score", value="NaN"),
            "$.score: expected a number, 'nan', 'inf' or '-inf'",
        ),
        (_set("score", value=1.0), "$.score: expected the min of the returns, "),
        (_set("goal", value=False), "$.goal: expected whether every reached_goal is true (True)"),
        (
            _set("returns", value=[1.0]),
            "$.returns: expected one value per initial state (2)",
        ),
        (_set("returns", 0, value="1"), "$.returns[0]: expected a number, 'nan', 'inf' or '-inf'"),
        (_set("reached_goal", 0, value=1), "$.reached_goal[0]: expected true or false, got 1"),
        (_set("env", value="broccoli/penc"), "$.env: expected the config's env 'broccoli/mcc'"),
        (_set("extra", value=1), "$: expected only the keys format, version, "),
        (_set("config", "seed", value=0), "$.config: expected only the keys env, grid, "),
        (_drop("config"), "$: expected the key 'config', got an object without it"),
        (_drop("stats"), "$: expected the key 'stats'"),
        (_drop("config", "grid", "spec"), "$.config.grid: expected the key 'spec'"),
        (_set("config", "grid", "thresholds", 0, 0, value="x"), "$.config.grid.thresholds[0][0]"),
        (_set("config", "actions", "values", value=[1.0, 0.0]), "$.config.actions: actions must"),
        (
            _set("config", "aggregate", value="max"),
            "$.config.aggregate: expected one of 'min', 'mean', got 'max'",
        ),
        (
            _set("config", "initial_states", "states", value=[]),
            "$.config.initial_states.states: expected a non-empty list, got 0 items",
        ),
        (
            _set("stats", "rollouts", value=2.0),
            "$.stats.rollouts: expected an integer >= 0, got 2.0",
        ),
        (_set("tree", "root", value={}), "$.tree.root: expected the key 'action'"),
        (_set("format", value="romanesco.tree/1"), "$.format: expected 'romanesco.result/1'"),
    ],
)
def test_a_bad_result_is_refused_naming_its_json_path(
    result: Result, change: Callable[[dict[str, Any]], None], message: str
) -> None:
    document = json.loads(result.dumps())
    change(document)
    with pytest.raises(ResultFormatError) as raised:
        Result.from_json(document)
    assert str(raised.value).startswith("result: " + message)


def test_a_result_reads_back_equal(result: Result, tmp_path: Path) -> None:
    result.write(tmp_path)
    assert Result.read(tmp_path / "result.json") == result
    assert Result.from_json(json.loads(result.dumps())) == result


def test_a_result_that_is_not_even_an_object_is_refused(tmp_path: Path) -> None:
    with pytest.raises(
        ResultFormatError, match=r"^result: \$: expected a romanesco.result/1 object, got \[\]"
    ):
        Result.from_json([])
    path = tmp_path / "result.json"
    path.write_bytes(b"\xff")
    with pytest.raises(ResultFormatError, match=r": \$: expected UTF-8 text"):
        Result.read(path)


@pytest.mark.parametrize("command", ["replay", "verify result", "verify theorem1"])
def test_commands_refuse_an_edited_result_naming_the_path_and_no_python_text(
    result: Result, tmp_path: Path, capsys: pytest.CaptureFixture[str], command: str
) -> None:
    document = json.loads(result.dumps())
    del document["config"]["horizon"]
    path = tmp_path / "result.json"
    path.write_text(json.dumps(document))
    extra = ["-o", str(tmp_path / "t.json")] if command == "replay" else []
    # Bad input to a command is exit 2; to a check, "cannot check" (exit 1) on its output.
    code = 1 if command == "verify result" else 2
    assert main([*command.split(), str(path), *extra]) == code
    streams = capsys.readouterr()
    err = streams.out if code == 1 else streams.err
    prefix = "cannot check: " if code == 1 else ""
    assert f"{prefix}result {str(path)!r}: $.config: expected the key 'horizon'" in err
    assert "KeyError" not in err and not (tmp_path / "t.json").exists()


def test_verify_result_passes_an_honest_result_and_its_trace(
    result: Result, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    result.write(tmp_path)
    trace_of_result(result).write(tmp_path / "trace.json")
    args = ["verify", "result", str(tmp_path / "result.json")]
    assert main([*args, "--trace", str(tmp_path / "trace.json")]) == 0
    assert "ok: the result's claims hold; " in capsys.readouterr().out


def test_verify_result_refuses_returns_and_score_edited_together(
    result: Result, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    document = json.loads(result.dumps())
    document["returns"] = [r + 1 for r in document["returns"]]
    document["score"] = document["score"] + 1  # consistent with the edited returns
    path = tmp_path / "result.json"
    path.write_text(json.dumps(document))
    assert main(["verify", "result", str(path)]) == 1
    out = capsys.readouterr().out
    assert f"refuted: $.returns[0]: the result says {result.returns[0] + 1!r}, " in out
    assert f"a fresh rollout gives {result.returns[0]!r}" in out
    assert "refuted: $.score: the result says" in out


def test_verify_result_refuses_a_trace_of_another_search(
    result: Result, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    other = synthesise("broccoli/mcc", **{**SETTINGS, "actions": "uniform:3"})
    assert other.tree != result.tree
    result.write(tmp_path)
    trace_of_result(other).write(tmp_path / "trace.json")
    args = ["verify", "result", str(tmp_path / "result.json"), "--trace"]
    assert main([*args, str(tmp_path / "trace.json")]) == 1
    assert "refuted: $.config.source.config (trace): another search's config" in (
        capsys.readouterr().out
    )


def test_a_nan_score_is_kept_when_the_returns_are_nan(result: Result) -> None:
    document = copy.deepcopy(json.loads(result.dumps()))
    document["returns"] = ["nan", document["returns"][1]]
    document["score"] = "nan"
    assert math.isnan(Result.from_json(document).score)
