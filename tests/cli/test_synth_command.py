"""``romanesco synth``."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from romanesco.cli import main

SMALL = [
    "synth", "--env", "broccoli/mcc", "--depth", "1", "--actions", "uniform:2",
    "--grid", "count:3", "--initial-states", "list:-0.5,0",
]  # fmt: skip


def test_writes_result_and_tree(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out"
    assert main([*SMALL, "--out", str(out), "--quiet"]) == 0
    captured = capsys.readouterr()
    assert captured.err == ""
    result = json.loads((out / "result.json").read_text())
    tree = json.loads((out / "tree.json").read_text())
    assert result["format"] == "romanesco.result/1" and tree["format"] == "romanesco.tree/1"
    assert result["tree"] == tree
    assert result["proven_optimal"] is True
    assert f"score {result['score']!r}" in captured.out
    assert "velocity <= " in captured.out  # the tree, with feature names


def test_json_flag_prints_the_result(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main([*SMALL, "--out", str(tmp_path), "--quiet", "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed == json.loads((tmp_path / "result.json").read_text())


def test_progress_goes_to_stderr(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main([*SMALL, "--out", str(tmp_path)]) == 0
    err = capsys.readouterr().err
    assert "trees (of at most" in err and "trees/s" in err and "best" in err


def test_no_prune_rolls_out_every_tree(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main([*SMALL, "--out", str(tmp_path / "a"), "--quiet", "--json", "--no-prune"]) == 0
    unpruned = json.loads(capsys.readouterr().out)
    assert main([*SMALL, "--out", str(tmp_path / "b"), "--quiet", "--json", "--oracle"]) == 0
    oracle = json.loads(capsys.readouterr().out)
    assert unpruned["tree"] == oracle["tree"] and unpruned["score"] == oracle["score"]
    assert unpruned["config"]["prune"] is False
    assert unpruned["stats"]["trees_considered"] == oracle["stats"]["trees_considered"] == 2 + 6 * 4


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--env", "nope"], "--env must be one of MountainCarContinuous-v0, "),
        (["--grid", "count:x"], "--grid values must be numbers, got 'x' in 'count:x'"),
        (["--actions", "uniform:-3"], "--actions uniform:n needs n >= 1, got 'uniform:-3'"),
        (["--initial-states", "list:1"], "--initial-states state 0 in 'list:1': an initial state"),
        (["--initial-states", "seeds:1"], "--initial-states kind must be 'list' or 'gym-seeds'"),
    ],
)
def test_bad_specs_exit_2_naming_the_flag(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], flags: list[str], message: str
) -> None:
    out = tmp_path / "out"
    assert main(["synth", *flags, "--out", str(out), "--quiet"]) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()  # nothing written


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--depth", "x"], "--depth must be a whole number, got 'x'"),
        (["--horizon", "-5"], "--horizon must be >= 0, got '-5'"),
        (["--aggregate", "max"], "argument --aggregate: invalid choice: 'max'"),
    ],
)
def test_bad_flags_exit_2(
    capsys: pytest.CaptureFixture[str], flags: list[str], message: str
) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main(["synth", *flags])
    assert exit_info.value.code == 2
    assert message in capsys.readouterr().err


def test_out_must_not_be_a_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    file = tmp_path / "taken"
    file.write_text("keep me")
    assert main([*SMALL, "--out", str(file), "--quiet"]) == 2
    assert "--out must be a directory" in capsys.readouterr().err
    assert file.read_text() == "keep me"


@pytest.mark.slow
def test_default_demo_runs_on_mountain_car(tmp_path: Path) -> None:
    done = subprocess.run(
        [sys.executable, "-m", "romanesco", "synth"], cwd=tmp_path, capture_output=True,
        text=True, timeout=120, check=False,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    result = json.loads((tmp_path / "romanesco-out" / "result.json").read_text())
    assert result["env"] == "MountainCarContinuous-v0"
    assert result["config"]["initial_states"]["spec"] == "gym-seeds:0-9"
    assert result["proven_optimal"] and result["goal"]
    assert "trees/s" in done.stderr


@pytest.mark.slow
def test_ctrl_c_writes_the_best_tree_so_far_and_exits_130(tmp_path: Path) -> None:
    # 116M trees: sharded over every core (the CLI's default), a search of several seconds.
    out = tmp_path / "out"
    command = [
        sys.executable, "-m", "romanesco", "synth", "--env", "broccoli/mcc",
        "--actions", "uniform:9", "--grid", "increment:0.1,0.014",
        "--initial-states", "list:-0.5,0", "--checkpoint-every", "1", "--out", str(out),
    ]  # fmt: skip
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    with subprocess.Popen(command, stderr=subprocess.PIPE, text=True, env=env) as process:
        assert process.stderr is not None
        # Wait for a progress line that counts trees (the first says "0 trees" at the start).
        lines: list[str] = []
        while not (lines and _trees_counted(lines[-1]) > 0):
            lines.append(process.stderr.readline())
            assert lines[-1], f"synth ended before reporting progress: {lines}"
        process.send_signal(signal.SIGINT)
        rest = process.stderr.read()
        code = process.wait(timeout=60)
    assert code == 130, rest
    assert "interrupted; wrote the best tree so far" in rest
    assert f"continue with --resume {out}" in rest
    result = json.loads((out / "result.json").read_text())
    assert result["proven_optimal"] is False
    assert result["stats"]["trees_considered"] >= _trees_counted(lines[-1])
    assert json.loads((out / "tree.json").read_text()) == result["tree"]
    assert (out / "checkpoint").exists()


def test_ctrl_c_while_a_sharded_search_starts_up_exits_130_cleanly(tmp_path: Path) -> None:
    # The first progress line comes before the worker processes start and the kernel compiles:
    # a Ctrl-C then must still end the search (it was lost in numba's compiler), without a
    # worker's traceback.
    out = tmp_path / "out"
    command = [
        sys.executable, "-m", "romanesco", "synth", "--env", "broccoli/mcc",
        "--actions", "uniform:9", "--grid", "increment:0.1,0.014",
        "--initial-states", "list:-0.5,0", "--out", str(out),
    ]  # fmt: skip
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    with subprocess.Popen(command, stderr=subprocess.PIPE, text=True, env=env) as process:
        assert process.stderr is not None
        lines: list[str] = []
        while not (lines and _trees_counted(lines[-1]) >= 0):
            lines.append(process.stderr.readline())
            assert lines[-1], f"synth ended before reporting progress: {lines}"
        process.send_signal(signal.SIGINT)
        rest = process.stderr.read()
        code = process.wait(timeout=60)
    assert code == 130, rest
    assert "Traceback" not in rest
    if _trees_counted(lines[-1]) == 0 and "before any tree was scored" in rest:
        assert not (out / "result.json").exists()
    else:  # a loaded machine: the Ctrl-C came after the first trees
        assert "interrupted; wrote the best tree so far" in rest
        assert json.loads((out / "result.json").read_text())["proven_optimal"] is False


def _trees_counted(line: str) -> int:
    """The trees a progress line counts, or -1 for another line (a warning, say)."""
    before, trees, _ = line.partition(" trees (of at most")
    if not trees:
        return -1
    return int(before.rsplit(" ", 1)[-1].replace(",", ""))


def test_synth_calls_romanesco_synthesise(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """One front door: the command's search is the library's, with the options it planned."""
    import romanesco
    from romanesco.discretise import Synthesis

    real = romanesco.synthesise
    calls: list[tuple[object, dict[str, object]]] = []

    def spy(env: object, **kwargs: object) -> object:
        calls.append((env, kwargs))
        return real(env, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(romanesco, "synthesise", spy)
    argv = [*SMALL, "--out", str(tmp_path), "--quiet", "--json", "--no-verify"]
    assert main([*argv, "--strategy", "exhaustive", "--aggregate", "mean"]) == 0
    printed = json.loads(capsys.readouterr().out)
    ((planned, kwargs),) = calls
    assert isinstance(planned, Synthesis) and set(kwargs) == {"progress", "stage"}
    options = planned.options
    assert (options.env, options.depth, options.actions, options.grid) == (
        "broccoli/mcc", 1, "uniform:2", "count:3",
    )  # fmt: skip
    assert (options.strategy, options.aggregate, planned.strategy) == ("exhaustive", "mean",
                                                                       "exhaustive")  # fmt: skip
    # What it printed is what the library returned for the same parameters.
    library = real(
        "broccoli/mcc", depth=1, actions="uniform:2", grid="count:3",
        initial_states="list:-0.5,0", strategy="exhaustive", aggregate="mean",
    )  # fmt: skip
    assert printed["tree"] == library.to_json()["tree"]
    assert printed["score"] == library.score and printed["config"]["prune"] is False


@pytest.mark.parametrize(
    ("old", "strategy"), [("--oracle", "oracle"), ("--no-prune", "exhaustive")]
)
def test_the_old_strategy_flags_still_work_and_say_so(
    old: str, strategy: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = [*SMALL, "--quiet", "--json", "--no-verify"]
    assert main([*argv, "--out", str(tmp_path / "old"), old]) == 0
    captured = capsys.readouterr()
    # Beside the JSON on stdout, stderr has the warning and the files written, nothing else.
    warning, wrote = captured.err.splitlines()
    assert warning == f"romanesco synth: warning: {old} is deprecated; use --strategy {strategy}"
    assert wrote.startswith("wrote ")
    assert main([*argv, "--out", str(tmp_path / "new"), "--strategy", strategy]) == 0
    new = capsys.readouterr()
    assert [line.split(" ")[0] for line in new.err.splitlines()] == ["wrote"]
    old_result, new_result = json.loads(captured.out), json.loads(new.out)
    assert old_result["config"] == new_result["config"]
    assert old_result["stats"]["trees_considered"] == new_result["stats"]["trees_considered"]
    # Both spellings, disagreeing, are refused; the help shows only --strategy.
    with pytest.raises(SystemExit) as exited:
        main([*argv, "--out", str(tmp_path / "x"), old, "--strategy", "lazy"])
    assert exited.value.code == 2
    assert f"--strategy asks for --strategy lazy, an earlier flag for --strategy {strategy}" in (
        capsys.readouterr().err
    )
    with pytest.raises(SystemExit):
        main(["synth", "--help"])
    assert old not in capsys.readouterr().out


def test_teacher_train_takes_output_and_its_old_spelling(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``-o``/``--output`` names the one file written, as in export and replay; ``--out`` stays."""
    for flag in ("-o", "--output", "--out"):
        argv = ["teacher", "train", "--env", "Pendulum-v1", flag, str(tmp_path / "t.txt")]
        assert main(argv) == 2
        assert "-o must be a .pt file" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["teacher", "train", "--help"])
    shown = capsys.readouterr().out
    assert "-o FILE, --output FILE" in shown and "--out " not in shown


def test_a_searching_discretiser_on_the_block_kernel_writes_no_checkpoint(tmp_path: Path) -> None:
    """The default checkpoint is a single search's: cheap-trees with --strategy blocks has none."""
    argv = [*SMALL, "--actions", "cheap-trees:n=2,k=2,m=1", "--strategy", "blocks"]
    assert main([*argv, "--out", str(tmp_path), "--quiet", "--no-verify"]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "manifest.json",
        "result.json",
        "tree.json",
    ]
