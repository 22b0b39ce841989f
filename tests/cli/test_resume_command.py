"""``romanesco synth --checkpoint-every`` and ``--resume``: a killed search continues exactly."""

from __future__ import annotations

import functools
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from romanesco.cli import main
from romanesco.search import Result, resolve_config, search_pruned

# About 5 s in one process on a quiet machine (after compiling), so that the search is still
# running when the test kills it after its first checkpoint, on a loaded machine too.
SEARCH = [
    "--env", "broccoli/mcc", "--depth", "2", "--actions", "uniform:9",
    "--grid", "increment:0.1,0.014", "--initial-states", "list:-0.5,0",
]  # fmt: skip


def _kill_after_a_checkpoint(out: Path, workers: str) -> dict[str, object]:
    """Start ``romanesco synth``, SIGKILL it once it has checkpointed some trees; the checkpoint."""
    command = [
        sys.executable, "-m", "romanesco", "synth", *SEARCH, "--workers", workers,
        "--out", str(out), "--checkpoint-every", "0.2", "--quiet", "--no-verify",
    ]  # fmt: skip
    checkpoint = out / "checkpoint"
    with subprocess.Popen(command, stderr=subprocess.PIPE, text=True) as process:
        deadline = time.monotonic() + 240
        data: dict[str, object] = {}
        while time.monotonic() < deadline and process.poll() is None:
            if checkpoint.exists():
                data = json.loads(checkpoint.read_text())
                if data["stats"]["trees_considered"] > 0:  # type: ignore[index]
                    break
            time.sleep(0.02)
        assert process.poll() is None, f"synth ended before it was killed: {process.stderr}"
        process.send_signal(signal.SIGKILL)
        process.wait(timeout=30)
    assert not (out / "result.json").exists()
    return data


@functools.cache
def _uninterrupted() -> Result:
    """SEARCH run to its end in this process (once for both cases)."""
    env, config = resolve_config(
        "broccoli/mcc", depth=2, actions="uniform:9", grid="increment:0.1,0.014",
        initial_states="list:-0.5,0",
    )  # fmt: skip
    return search_pruned(env, config)


@pytest.mark.slow
@pytest.mark.parametrize(("workers", "resume_workers"), [("1", "1"), ("2", "1")])
def test_a_killed_search_resumes_to_the_uninterrupted_result(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], workers: str, resume_workers: str
) -> None:
    out = tmp_path / "out"
    killed = _kill_after_a_checkpoint(out, workers)
    assert killed["format"] == "romanesco.checkpoint/1"
    code = main(["synth", *SEARCH, "--workers", resume_workers, "--resume", str(out), "--quiet",
                 "--json", "--no-verify"])  # fmt: skip
    assert code == 0, capsys.readouterr().err
    resumed = json.loads(capsys.readouterr().out)
    assert not (out / "checkpoint").exists()  # done: the result replaces it
    whole = _uninterrupted()
    assert resumed["tree"] == whole.tree.to_json()
    assert resumed["score"] == whole.score and resumed["goal"] == whole.goal
    assert resumed["proven_optimal"] is True
    stats = resumed["stats"]
    assert stats["trees_considered"] > killed["stats"]["trees_considered"]  # type: ignore[index]
    if workers == resume_workers == "1":
        # Unsharded runs from a checkpoint at a block's end roll out the same trees in all.
        assert (stats["trees_considered"], stats["rollouts"], stats["env_steps"]) == (
            whole.stats.trees_considered, whole.stats.rollouts, whole.stats.env_steps,
        )  # fmt: skip


SMALL = [
    "--env", "broccoli/mcc", "--depth", "1", "--actions", "uniform:2", "--grid", "count:3",
    "--initial-states", "list:-0.5,0", "--quiet", "--no-verify",
]  # fmt: skip


def test_ctrl_c_leaves_a_checkpoint_to_resume(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    from romanesco.cli import _synth

    class CtrlCAtFirstReport(_synth.ProgressBar):
        def __call__(self, progress: object) -> None:
            raise KeyboardInterrupt

    monkeypatch.setattr(_synth, "ProgressBar", CtrlCAtFirstReport)
    out = tmp_path / "out"
    # The block kernel's checkpoints (the lazy search, synth's default here, keeps none).
    flags = [a for a in SMALL if a != "--quiet"] + ["--strategy", "blocks"]
    assert main(["synth", *flags, "--out", str(out)]) == 130
    assert f"continue with --resume {out}" in capsys.readouterr().err
    assert json.loads((out / "checkpoint").read_text())["format"] == "romanesco.checkpoint/1"
    monkeypatch.undo()
    assert main(["synth", *SMALL, "--resume", str(out), "--json", "--checkpoint-every", "0"]) == 0
    resumed = json.loads(capsys.readouterr().out)
    assert not (out / "checkpoint").exists()  # the result replaces it, checkpoints on or off
    assert main(["synth", *SMALL, "--out", str(tmp_path / "whole"), "--json",
                 "--strategy", "blocks"]) == 0  # fmt: skip
    whole = json.loads(capsys.readouterr().out)
    assert resumed["tree"] == whole["tree"] and resumed["score"] == whole["score"]
    assert resumed["stats"]["trees_considered"] == whole["stats"]["trees_considered"]


def test_resume_refuses_a_checkpoint_of_other_settings(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    assert main(["synth", *SMALL, "--out", str(out), "--checkpoint-every", "0"]) == 0
    assert main(["synth", *SMALL, "--resume", str(out)]) == 2
    assert "--resume: no checkpoint at" in capsys.readouterr().err
    # A checkpoint of the same search with another horizon.
    env, config = resolve_config(
        "broccoli/mcc", depth=1, actions="uniform:2", grid="count:3",
        initial_states="list:-0.5,0", horizon=50,
    )  # fmt: skip
    from romanesco.search import CheckpointWriter

    search_pruned(env, config, checkpoint=CheckpointWriter(out, 0))
    before = (out / "checkpoint").read_text()
    assert main(["synth", *SMALL, "--resume", str(out)]) == 2
    err = capsys.readouterr().err
    assert "--resume: the checkpoint belongs to a different search (it differs in horizon)" in err
    assert (out / "checkpoint").read_text() == before  # left alone
    assert main(["synth", *SMALL, "--resume", str(out), "--out", str(tmp_path / "x")]) == 2
    assert "--out must be the --resume directory or absent" in capsys.readouterr().err
    assert main(["synth", *SMALL, "--resume", str(out), "--strategy", "oracle"]) == 2
    assert (
        "--resume works with a single pruned search, not strategy 'oracle'"
        in capsys.readouterr().err
    )
    cheap = ["--actions", "cheap-trees:n=2,k=2,m=1"]
    assert main(["synth", *SMALL, *cheap, "--resume", str(out)]) == 2
    assert (
        "--resume works with a single pruned search, not the searching discretiser "
        "'cheap-trees:n=2,k=2,m=1'"
    ) in capsys.readouterr().err


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--workers", "0"], "--workers must be >= 1, got '0'"),
        (["--workers", "two"], "--workers must be a whole number, got 'two'"),
        (["--checkpoint-every", "-1"], "--checkpoint-every must be >= 0, got '-1'"),
        (["--checkpoint-every", "soon"], "--checkpoint-every must be a number, got 'soon'"),
        (["--executor", "dask"], "argument --executor: invalid choice: 'dask'"),
    ],
)
def test_bad_shard_flags_exit_2(
    capsys: pytest.CaptureFixture[str], flags: list[str], message: str
) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main(["synth", *flags])
    assert exit_info.value.code == 2
    assert message in capsys.readouterr().err


def test_workers_flag_gives_the_same_result(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    results = []
    for workers in ("1", "2"):
        # The block kernel, which alone shards (the lazy search runs in one process).
        assert main(["synth", *SMALL, "--workers", workers, "--out", str(tmp_path / workers),
                     "--json", "--strategy", "blocks"]) == 0  # fmt: skip
        results.append(json.loads(capsys.readouterr().out))
    assert results[0]["tree"] == results[1]["tree"] and results[0]["score"] == results[1]["score"]
    assert results[0]["stats"]["trees_considered"] == results[1]["stats"]["trees_considered"]
    assert os.listdir(tmp_path / "2") == os.listdir(tmp_path / "1")  # no checkpoint left behind
