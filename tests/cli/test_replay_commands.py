"""``romanesco replay``, ``romanesco verify replay`` and synth's self-check: exit codes, files."""

from __future__ import annotations

import functools
import hashlib
import json
import math
from pathlib import Path
from typing import Any

import pytest

from romanesco import synthesise
from romanesco.cli import main
from romanesco.search import Result
from romanesco.tree import Split, TreeDocument
from romanesco.verify import read_trace, record_trace, trace_of_result
from romanesco.verify import replay as replay_module
from romanesco.verify.trace import canonical_bytes

SMALL = [
    "synth", "--env", "broccoli/mcc", "--depth", "1", "--actions", "uniform:2",
    "--grid", "count:3", "--initial-states", "list:-0.5,0", "--quiet",
]  # fmt: skip


@functools.cache
def small_result() -> Result:
    return synthesise(
        "broccoli/mcc", depth=1, actions="uniform:2", grid="count:3",
        initial_states="list:-0.5,0;-0.45,0", horizon=300,
    )  # fmt: skip


@pytest.fixture
def result_file(tmp_path: Path) -> Path:
    small_result().write(tmp_path / "search")
    return tmp_path / "search" / "result.json"


@pytest.fixture
def tree_file(result_file: Path) -> Path:
    return result_file.parent / "tree.json"


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    try:
        code = main(list(argv))
    except SystemExit as exit_info:  # argparse's own usage errors
        code = int(exit_info.code or 0)
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def forge(path: Path, change: Any, *, recompute: bool) -> None:
    document = json.loads(path.read_text())
    change(document)
    if recompute:
        body = {key: value for key, value in document.items() if key != "digest"}
        document["digest"] = hashlib.sha256(canonical_bytes(body)).hexdigest()
    path.write_text(json.dumps(document))


def test_replay_of_a_result_writes_its_trace(
    result_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    output = tmp_path / "trace.json"
    code, out, err = run(capsys, "replay", str(result_file), "-o", str(output))
    assert (code, err) == (0, "")
    trace = read_trace(output)
    assert trace == trace_of_result(small_result())
    assert f"sha256 {trace.digest}" in out
    assert "broccoli/mcc, 2 episodes" in out
    assert [episode.final_return for episode in trace.episodes] == list(small_result().returns)


def test_replay_of_a_bare_tree_takes_the_environments_defaults(
    tree_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    output = tmp_path / "trace.json"
    code, _, err = run(capsys, "replay", str(tree_file), "--env", "broccoli/mcc", "-o", str(output))
    assert (code, err) == (0, "")
    trace = read_trace(output)
    assert trace.config.horizon == 999 and trace.config.source is None
    assert trace.config.initial_states == ((-0.5, 0.0),)
    code, _, _ = run(
        capsys, "replay", str(tree_file), "--env", "broccoli/mcc", "--horizon", "7",
        "--initial-states", "list:-0.3,0;-0.6,0.01", "-o", str(output),
    )  # fmt: skip
    assert code == 0
    trace = read_trace(output)
    assert trace.config.initial_states == ((-0.3, 0.0), (-0.6, 0.01))
    assert [len(episode.steps) for episode in trace.episodes] == [7, 7]


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        ([], "--env is required to replay the bare tree"),
        (["--env", "nope"], "--env must be one of MountainCarContinuous-v0"),
        (["--env", "Pendulum-v1"], "tree features must be those of Pendulum-v1"),
        (["--env", "broccoli/mcc", "--initial-states", "list:1"], "--initial-states state 0"),
        (["--env", "broccoli/mcc", "--horizon", "-3"], "--horizon must be >= 0, got '-3'"),
    ],
)
def test_replay_refuses_bad_flags_without_writing(
    flags: list[str], message: str, tree_file: Path, tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:  # fmt: skip
    output = tmp_path / "trace.json"
    code, out, err = run(capsys, "replay", str(tree_file), *flags, "-o", str(output))
    assert (code, out) == (2, "")
    assert message in err
    assert not output.exists()


@pytest.mark.parametrize("flag", [["--env", "broccoli/mcc"], ["--horizon", "3"]])
def test_a_result_supplies_its_own_config(
    flag: list[str], result_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, _, err = run(capsys, "replay", str(result_file), *flag, "-o", str(tmp_path / "t.json"))
    assert code == 2
    assert f"{flag[0]} applies only to a bare tree: the result" in err


def test_replay_names_an_unreadable_input_and_a_missing_directory(
    tmp_path: Path, tree_file: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    missing = tmp_path / "missing.json"
    code, _, err = run(capsys, "replay", str(missing), "--env", "broccoli/mcc", "-o", "t.json")
    assert code == 2 and f"TREE_OR_RESULT {str(missing)!r} cannot be read" in err
    broken = tmp_path / "broken.json"
    broken.write_text("{")
    code, _, err = run(capsys, "replay", str(broken), "--env", "broccoli/mcc", "-o", "t.json")
    assert code == 2 and "': $: expected JSON text, got a syntax error" in err
    nowhere = tmp_path / "no" / "t.json"
    code, _, err = run(
        capsys, "replay", str(tree_file), "--env", "broccoli/mcc", "-o", str(nowhere)
    )
    assert code == 2 and "no such directory" in err


def test_an_existing_output_survives_a_failed_replay(
    tree_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    output = tmp_path / "trace.json"
    output.write_text("old")
    assert run(capsys, "replay", str(tree_file), "--env", "nope", "-o", str(output))[0] == 2
    assert output.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["search", "trace.json"]


@pytest.fixture
def trace_file(tmp_path: Path) -> Path:
    path = tmp_path / "trace.json"
    trace_of_result(small_result()).write(path)
    return path


def test_verify_replay_passes_a_true_trace(
    trace_file: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, out, err = run(capsys, "verify", "replay", str(trace_file))
    assert (code, err) == (0, "")
    lines = out.splitlines()
    assert lines[0].split() == ["implementation", "result", "how"]
    assert [line.split()[:2] for line in lines[1:]] == [
        ["ir", "ok"], ["python", "ok"], ["c", "ok"], ["gymnasium", "not"], ["result", "ok"]
    ]  # fmt: skip
    assert "not applicable  broccoli/mcc has no gymnasium counterpart" in out


def test_verify_replay_refuses_a_tampered_trace(
    trace_file: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    recorded = json.loads(trace_file.read_text())["digest"]

    def change(document: dict[str, Any]) -> None:
        step = document["episodes"][0]["steps"][3]
        step["reward"] = math.nextafter(float.fromhex(step["reward"]), 0.0).hex()

    forge(trace_file, change, recompute=False)
    code, out, err = run(capsys, "verify", "replay", str(trace_file))
    assert (code, err) == (1, "")
    assert f"refuted: trace {str(trace_file)!r} was altered: its digest says sha256 {recorded}" in (
        out
    )
    assert "its contents hash to sha256 " in out


def test_verify_replay_catches_a_consistent_forgery(
    trace_file: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    steps = json.loads(trace_file.read_text())["episodes"][1]["steps"]
    original = steps[9]["reward"]
    forged = math.nextafter(float.fromhex(original), 0.0).hex()
    forge(
        trace_file,
        lambda document: document["episodes"][1]["steps"][9].update(reward=forged),
        recompute=True,
    )
    code, out, err = run(capsys, "verify", "replay", str(trace_file))
    assert (code, err) == (1, "")
    for name in ("ir", "python", "c"):
        assert f"{name:<14}  diverged at step 9 (episode 1)  reward" in out
        assert (
            f"{name}: diverged: episode 1 at step 9: reward is {original} in the replay, "
            f"{forged} in the trace"
        ) in out


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("{", "': $: expected JSON text, got a syntax error"),
        ('{"format": "romanesco.result/1"}', "$.format: expected 'romanesco.trace/1'"),
    ],
)
def test_verify_replay_refuses_a_file_that_is_not_a_trace(
    text: str, message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "t.json"
    path.write_text(text)
    code, out, err = run(capsys, "verify", "replay", str(path))
    assert (code, err) == (1, "")
    assert out.startswith(f"cannot check: trace {str(path)!r}: ") and message in out


def test_verify_replay_runs_only_the_implementations_asked(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    document = TreeDocument(small_result().tree.root, small_result().tree.features)
    path = tmp_path / "t.json"
    record_trace(document, "broccoli/mcc", [(-0.5, 0.0)], 20).write(path)
    code, out, _ = run(capsys, "verify", "replay", str(path), "--only", "c", "--compiler", "clang")
    assert code == 0
    assert [line.split()[:2] for line in out.splitlines()[1:]] == [["c", "ok"]]
    assert "clang -O2" in out


# --- synth checks its own output --------------------------------------------


def test_synth_writes_the_verify_report(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out"
    code, printed, err = run(capsys, *SMALL, "--out", str(out))
    assert (code, err) == (0, "")
    report = json.loads((out / "verify-report.json").read_text())
    assert report["format"] == "romanesco.verify-report/1" and report["ok"] is True
    assert [check["target"] for check in report["exports"]] == ["python", "c (double)"]
    assert all(check["proof"]["ok"] and check["differential"]["ok"] for check in report["exports"])
    statuses = {r["implementation"]: r["status"] for r in report["replay"]["results"]}
    assert statuses == {
        "ir": "ok", "python": "ok", "c": "ok", "gymnasium": "not applicable", "result": "ok"
    }  # fmt: skip
    trace = read_trace(out / "trace.json")
    assert report["replay"]["trace_digest"] == trace.digest
    assert trace == trace_of_result(Result.read(out / "result.json"))
    assert "self-check all passed" in printed
    assert "export c (double): proved equal to the tree, runs agree" in printed
    assert "replay bit-identical in ir, python, c, the search's returns" in printed


def test_synth_no_verify_skips_the_checks(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    code, printed, _ = run(capsys, *SMALL, "--out", str(out), "--no-verify")
    assert code == 0
    assert sorted(p.name for p in out.iterdir()) == ["manifest.json", "result.json", "tree.json"]
    assert "self-check" not in printed


def test_synth_json_keeps_stdout_for_the_result(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, printed, err = run(capsys, *SMALL, "--out", str(tmp_path), "--json")
    assert code == 0
    assert json.loads(printed)["format"] == "romanesco.result/1"
    assert "self-check all passed" in err


def test_synth_exits_1_when_its_output_fails_a_check(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    # A C export that decides the opposite way must fail the replay, not pass quietly.
    real_export = replay_module.export

    def wrong_c(document: TreeDocument, to: str, **options: Any) -> Any:
        if to == "c":
            root = document.root
            assert isinstance(root, Split)
            swapped = Split(root.feature, root.threshold, root.gt, root.le)
            document = TreeDocument(swapped, document.features)
        return real_export(document, to, **options)

    monkeypatch.setattr(replay_module, "export", wrong_c)
    out = tmp_path / "out"
    code, printed, _ = run(capsys, *SMALL, "--out", str(out))
    assert code == 1
    assert (out / "result.json").exists() and (out / "tree.json").exists()
    report = json.loads((out / "verify-report.json").read_text())
    assert report["ok"] is False
    (c,) = [r for r in report["replay"]["results"] if r["implementation"] == "c"]
    assert c["status"] == "diverged" and c["divergence"]["field"] == "action"
    assert "self-check FAILED" in printed and "replay c: DIVERGED: episode 0" in printed
