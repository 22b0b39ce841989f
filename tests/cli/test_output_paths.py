"""Output paths checked before the work starts; one run per output folder; no stale files."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

import romanesco
from romanesco.cli import main
from romanesco.cli._out import lock_directory, lock_output_file
from romanesco.search import Checkpoint, CheckpointWriter, SearchInterrupted, resolve_config

SMALL = [
    "synth", "--env", "broccoli/mcc", "--depth", "1", "--actions", "uniform:2",
    "--grid", "count:3", "--initial-states", "list:-0.5,0", "--quiet",
]  # fmt: skip


@pytest.fixture
def no_search(monkeypatch: pytest.MonkeyPatch) -> None:
    """Fail the test if a search starts: the refusal must come first."""

    def refuse(*args: Any, **kwargs: Any) -> None:
        raise AssertionError("the search started")

    monkeypatch.setattr(romanesco, "synthesise", refuse)


def _unwritable(tmp_path: Path) -> dict[str, tuple[str, str]]:
    """Paths that cannot be written, and what the message says of each."""
    (tmp_path / "file").write_text("")
    return {
        "virtual": ("/proc/sys/romanesco-x", "cannot be"),
        "under a file": (str(tmp_path / "file" / "sub"), ""),
    }


@pytest.mark.parametrize("kind", ["virtual", "under a file"])
def test_synth_refuses_an_unwritable_out_before_searching(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], no_search: None, kind: str
) -> None:
    path, _ = _unwritable(tmp_path)[kind]
    assert main([*SMALL, "--out", path]) == 2
    err = capsys.readouterr().err
    assert f"romanesco synth: error: --out {path!r} cannot be" in err


@pytest.mark.parametrize("kind", ["virtual", "under a file"])
@pytest.mark.parametrize(
    ("command", "flag"),
    [
        (["replay", "TREE", "--env", "broccoli/mcc", "-o"], "-o"),
        (["export", "TREE", "--to", "c", "-o"], "-o"),
        (["teacher", "train", "--env", "Pendulum-v1", "-o"], "-o"),
        (["experiment", "exp1", "--quick", "--out"], "--out"),
    ],
)
def test_every_writing_command_refuses_an_unwritable_output_first(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    command: list[str],
    flag: str,
    kind: str,
) -> None:
    tree = tmp_path / "tree.json"
    tree.write_text(
        json.dumps({"format": "romanesco.tree/1", "features": ["position", "velocity"],
                    "root": {"action": 1.0}})
    )  # fmt: skip
    path, _ = _unwritable(tmp_path)[kind]
    if command[0] == "teacher":
        path += ".pt"
    import romanesco.cli._experiment as experiment

    def refuse(*args: Any, **kwargs: Any) -> None:
        raise AssertionError("the experiment started")

    monkeypatch.setattr(experiment, "run_experiment", refuse)
    argv = [str(tree) if part == "TREE" else part for part in command]
    assert main([*argv, path]) == 2
    err = capsys.readouterr().err
    assert f"error: {flag} {path!r} cannot be" in err


def test_a_second_run_into_a_locked_out_is_refused_naming_the_first(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], no_search: None
) -> None:
    out = tmp_path / "out"
    out.mkdir()
    with lock_directory(out, "--out"):
        assert main([*SMALL, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"error: --out {str(out)!r} is in use by another run (pid {os.getpid()}: " in err
    assert "wait for it to end or choose another --out" in err


def test_the_lock_is_released_when_a_run_ends_and_leaves_no_file(tmp_path: Path) -> None:
    out = tmp_path / "out"
    out.mkdir()
    with lock_directory(out, "--out"):
        pass
    with lock_directory(out, "--out"):
        pass
    assert list(out.iterdir()) == []


def test_a_folder_created_for_a_run_that_writes_nothing_is_removed(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    out = tmp_path / "new"
    monkeypatch.setattr(romanesco, "synthesise", _interrupted_at_once)
    assert main([*SMALL, "--out", str(out), "--checkpoint-every", "0"]) == 130
    assert not out.exists()


def _interrupted_at_once(*args: Any, **kwargs: Any) -> None:
    raise SearchInterrupted(None)


def test_a_second_process_is_refused_naming_the_first(tmp_path: Path) -> None:
    out = tmp_path / "out"
    with lock_directory(out, "--out"):
        done = subprocess.run(
            [sys.executable, "-m", "romanesco", *SMALL, "--out", str(out)],
            capture_output=True, text=True, timeout=300, check=False,
        )  # fmt: skip
    assert done.returncode == 2
    assert f"is in use by another run (pid {os.getpid()}: " in done.stderr


def test_a_second_teacher_training_into_one_out_is_refused_naming_the_first(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "teacher.pt"
    train = ["teacher", "train", "--env", "Pendulum-v1", "--timesteps", "1", "-o", str(out)]
    with lock_output_file(out, "-o"):
        assert main(train) == 2
    err = capsys.readouterr().err
    assert f"-o {str(out)!r} is being written by another run (pid {os.getpid()}: " in err
    assert "wait for it to end or choose another -o" in err
    assert list(tmp_path.iterdir()) == []


def test_the_output_file_lock_is_released_and_leaves_no_file(tmp_path: Path) -> None:
    out = tmp_path / "teacher.pt"
    with lock_output_file(out, "--out"):
        assert [p.name for p in tmp_path.iterdir()] == [".teacher.pt.lock"]
    with lock_output_file(out, "--out"):
        pass
    assert list(tmp_path.iterdir()) == []


def test_a_no_verify_rerun_leaves_no_old_trace_or_report(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    out.mkdir()
    (out / "trace.json").write_text("{}")
    (out / "verify-report.json").write_text('{"ok": true}')
    assert main([*SMALL, "--out", str(out), "--no-verify"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["manifest.json", "result.json", "tree.json"]


def _checkpoint_of_another_search(out: Path) -> None:
    _, config = resolve_config(
        "broccoli/mcc", depth=1, actions="uniform:2", grid="count:3",
        initial_states="list:-0.5,0", horizon=199,
    )  # fmt: skip
    CheckpointWriter(out, 0).write(Checkpoint.start(config))


def test_a_checkpoint_of_other_settings_is_kept_unless_forced(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    out.mkdir()
    _checkpoint_of_another_search(out)
    before = (out / "checkpoint").read_text()
    assert main([*SMALL, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert (
        f"--out {str(out)!r} holds the checkpoint of another search (it differs in horizon): "
        f"continue it with --resume {out}, choose another --out, or pass --force to discard it"
    ) in err
    assert (out / "checkpoint").read_text() == before and not (out / "result.json").exists()
    assert main([*SMALL, "--out", str(out), "--force", "--no-verify"]) == 0
    assert not (out / "checkpoint").exists() and (out / "result.json").exists()


def test_an_unreadable_checkpoint_is_not_replaced_either(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], no_search: None
) -> None:
    out = tmp_path / "out"
    out.mkdir()
    (out / "checkpoint").write_text("{")
    assert main([*SMALL, "--out", str(out)]) == 2
    assert "holds the checkpoint of another search (it cannot be read: " in (
        capsys.readouterr().err
    )
    assert (out / "checkpoint").read_text() == "{"
