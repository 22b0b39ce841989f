"""``romanesco verify reach``: the files it writes, its exit codes and its errors."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from romanesco.cli import main
from romanesco.tree import Leaf, Split, TreeDocument, write_tree

FEATURES = ("position", "velocity")
SYNTH_TREE = Split(1, 0.0, Leaf(0.0), Split(0, -0.1200000000000001, Leaf(1.0), Leaf(0.0)))


@pytest.fixture
def tree(tmp_path: Path) -> Path:
    path = tmp_path / "tree.json"
    write_tree(TreeDocument(SYNTH_TREE, FEATURES), path)
    return path


def test_a_proved_box_exits_0_and_writes_json_text_and_png(
    tree: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    code = main(
        [
            "verify",
            "reach",
            str(tree),
            "--env",
            "MountainCarContinuous-v0",
            "--box",
            "-0.5:-0.4999,0:0",
            "--goal",
            "--budget",
            "20",
            "--out",
            str(out),
        ]
    )
    printed = capsys.readouterr().out
    assert code == 0, printed
    assert "proved   100.00000 % of the length" in printed
    data = json.loads((out / "reach.json").read_text(encoding="utf-8"))
    assert data["format"] == "romanesco.reach/1" and data["proved_fraction"] == 1.0
    assert data["box"] == {"lo": [-0.5, 0.0], "hi": [-0.4999, 0.0]}
    for box in data["boxes"]:
        assert set(box) >= {"lo", "hi", "verdict", "counterexample"}
        assert box["verdict"] == "proved" and box["counterexample"] is None
    # Floats are exact: the sub-boxes' bounds tile the box to the last bit.
    assert data["boxes"][0]["lo"][0] == -0.5 and data["boxes"][-1]["hi"][0] == -0.4999
    assert (out / "reach.txt").read_text(encoding="utf-8") in printed
    assert (out / "reach.png").read_bytes().startswith(b"\x89PNG")


def test_a_refuted_box_exits_1_and_prints_the_counterexample(
    tree: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    code = main(
        [
            "verify",
            "reach",
            str(tree),
            "--env",
            "MountainCarContinuous-v0",
            "--box=-0.6:-0.59,0:0",
            "--goal",
            "--horizon",
            "50",
            "--budget",
            "3",
            "--out",
            str(out),
        ]
    )
    printed = capsys.readouterr().out
    assert code == 1
    assert "counterexamples (exact rollouts, replayed):" in printed
    assert "does not reach the goal within 50 actions" in printed
    data = json.loads((out / "reach.json").read_text(encoding="utf-8"))
    refuted = [box for box in data["boxes"] if box["verdict"] == "refuted"]
    assert refuted and all(len(box["counterexample"]) == 2 for box in refuted)
    assert data["proved_fraction"] == 0.0


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (["--env", "Acrobot-v1", "--box", "0:1,0:0", "--goal"], "--env: verify reach supports"),
        (["--env", "Pendulum-v1", "--box", "0:1,0:0", "--goal"], "--goal: Pendulum-v1 has no goal"),
        (
            ["--env", "broccoli/mcc", "--box", "0:1", "--goal"],
            "--box: broccoli/mcc has 2 state variables",
        ),
        (
            ["--env", "broccoli/mcc", "--box", "0;1,0:0", "--goal"],
            "--box: each range must be LO:HI, got '0;1'",
        ),
        (
            ["--env", "broccoli/mcc", "--box", "a:1,0:0", "--goal"],
            "--box: LO and HI must be numbers, got 'a:1'",
        ),
        (
            ["--env", "broccoli/mcc", "--box", "1:0,0:0", "--goal"],
            "--box: each range needs finite LO <= HI, got '1:0'",
        ),
        (
            ["--env", "broccoli/mcc", "--box", "0:0.5,0:0", "--safe", "position >"],
            "--safe: expected a feature name",
        ),
        (
            ["--env", "broccoli/mcc", "--box", "0:1,0:0", "--goal", "--budget", "-3"],
            "--budget must be a number of seconds > 0, got '-3'",
        ),
        (
            ["--env", "broccoli/mcc", "--box", "0:0.5,0:0", "--goal", "--max-boxes", "0"],
            "--max-boxes must be a whole number >= 1, got 0",
        ),
        (
            ["--env", "broccoli/mcc", "--box", "0:1,0:0", "--goal", "--horizon", "x"],
            "--horizon must be a whole number, got 'x'",
        ),
        (
            ["--env", "broccoli/mcc", "--box", "0:1,0:0"],
            "one of the arguments --goal --safe is required",
        ),
    ],
)
def test_bad_input_exits_2_naming_the_parameter_and_writes_nothing(
    tree: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    arguments: list[str],
    message: str,
) -> None:
    out = tmp_path / "out"
    try:
        code = main(["verify", "reach", str(tree), *arguments, "--out", str(out)])
    except SystemExit as exit_:  # argparse's own errors
        code = exit_.code  # type: ignore[assignment]
    assert code == 2
    err = capsys.readouterr().err
    assert message in err and "proving over" not in err
    assert not out.exists()


def test_a_missing_tree_file_is_named(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code = main(
        [
            "verify",
            "reach",
            str(tmp_path / "none.json"),
            "--env",
            "broccoli/mcc",
            "--box",
            "0:1,0:0",
            "--goal",
            "--out",
            str(tmp_path / "out"),
        ]
    )
    assert code == 2 and "none.json" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("box", "message"),
    [
        ("-inf:0,0:0", "--box: each range needs finite LO <= HI, got '-inf:0'"),
        ("-0.5:inf,0:0", "--box: each range needs finite LO <= HI, got '-0.5:inf'"),
        ("-NaN:0,0:0", "--box: each range needs finite LO <= HI"),
        ("5:6,0:0", "--box: position must lie in [-1.2, 0.6] for MountainCarContinuous-v0"),
        ("-0.5:-0.4,0:0.08", "--box: velocity must lie in [-0.07, 0.07]"),
        ("-1.3:-1.2,0:0", "got -1.3:-1.2"),
    ],
)
@pytest.mark.parametrize("joined", [False, True])
def test_negative_infinite_and_out_of_range_boxes_are_refused_with_exit_2(
    tree: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    box: str,
    message: str,
    joined: bool,
) -> None:
    out = tmp_path / "out"
    given = [f"--box={box}"] if joined else ["--box", box]
    code = main(
        [
            "verify",
            "reach",
            str(tree),
            "--env",
            "MountainCarContinuous-v0",
            *given,
            "--goal",
            "--out",
            str(out),
        ]
    )
    assert code == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not out.exists()


def test_a_box_outside_the_observed_range_is_warned_about_and_verified(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    tree = tmp_path / "cartpole.json"
    features = ("cart_position", "cart_velocity", "pole_angle", "pole_angular_velocity")
    write_tree(TreeDocument(Split(3, 0.0, Leaf(-1.0), Leaf(1.0)), features), tree)
    out = tmp_path / "out"
    code = main(
        [
            "verify",
            "reach",
            str(tree),
            "--env",
            "CartPoleContinuous-v1",
            "--box",
            "5:5,0:0,0:0,0:0",
            "--safe",
            "x >= -10",
            "--horizon",
            "3",
            "--out",
            str(out),
        ]
    )
    captured = capsys.readouterr()
    assert "warning: --box: x = 5.0:5.0 leaves [-2.4, 2.4]" in captured.err
    # Verified as given: x = 5 terminates (fails) at the first step.
    assert code == 1 and "terminates (fails) at step 1" in captured.out
    assert json.loads((out / "reach.json").read_text(encoding="utf-8"))["refuted_fraction"] == 1.0


@pytest.mark.parametrize(("signal_number", "code"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_ctrl_c_and_sigterm_exit_130_and_143_writing_the_partial_report(
    tree: Path, tmp_path: Path, signal_number: int, code: int
) -> None:
    out = tmp_path / "out"
    command = [sys.executable, "-m", "romanesco", "verify", "reach", str(tree)]
    command += ["--env", "MountainCarContinuous-v0", "--box", "-0.6:-0.4,0:0", "--goal"]
    command += ["--budget", "600", "--out", str(out)]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert process.stderr is not None
        # The first line says the proof is under way: interrupt it there.
        first = process.stderr.readline()
        assert "proving over" in first
        time.sleep(1.0)
        process.send_signal(signal_number)
        _, rest = process.communicate(timeout=300)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == code, rest
    assert "Traceback" not in rest and "interrupted" in rest
    data = json.loads((out / "reach.json").read_text(encoding="utf-8"))
    assert data["interrupted"] is True
    assert abs(sum(box["fraction"] for box in data["boxes"]) - 1.0) < 1e-12
    assert any(box["reason"] == "interrupted" for box in data["boxes"])


CARTPOLE_TREE = Path(__file__).parents[2] / "bench/results/reach/trees/CartPoleContinuous-v1.json"
CARTPOLE = ["--env", "CartPoleContinuous-v1", "--box=" + ",".join(["-0.05:0.05"] * 4)]
CARTPOLE += ["--safe", "x >= -2.4 and x <= 2.4"]
MC_BOX = ["--env", "MountainCarContinuous-v0", "--box=-0.5:-0.4,0:0", "--goal"]
# Arguments that keep the proof in one phase for many seconds, entered soon.
PHASES = {
    # The whole start box of the mountain car: its sets are pushed for seconds.
    "affine sets": ["--env", "MountainCarContinuous-v0", "--box=-0.6:-0.4,0:0", "--goal"],
    # A tree that never pushes: the sets fail at the horizon; then 90,000 float64
    # starts are rolled out for 3000 steps each.
    "exhaustion": [
        "--env",
        "MountainCarContinuous-v0",
        "--box=-0.6:-0.59999999999,0:0",
        "--goal",
        "--horizon",
        "3000",
    ],
    # A fine grid: its cells' boxes take long to build.
    "building cells": [*CARTPOLE, "--cells", "14", "--horizon", "500"],
    # A coarse grid pushed for a very long horizon.
    "pushing cells": [*CARTPOLE, "--cells", "9", "--horizon", "100000"],
}


def _tree_for(phase: str, tmp_path: Path) -> Path:
    if "cells" in phase:
        return CARTPOLE_TREE
    path = tmp_path / "tree.json"
    root = Leaf(0.0) if phase == "exhaustion" else SYNTH_TREE
    write_tree(TreeDocument(root, FEATURES), path)
    return path


@pytest.mark.parametrize("phase", list(PHASES))
@pytest.mark.parametrize(("signal_number", "code"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_in_each_phase_writes_what_is_decided_and_exits_130_or_143(
    tmp_path: Path, phase: str, signal_number: int, code: int
) -> None:
    out = tmp_path / "out"
    command = [
        sys.executable,
        "-m",
        "romanesco",
        "verify",
        "reach",
        str(_tree_for(phase, tmp_path)),
    ]
    command += [*PHASES[phase], "--budget", "900", "--progress", "0.2", "--out", str(out)]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    seen = []
    try:
        assert process.stderr is not None
        # Progress lines name the phase: signal the run once it is in the one wanted.
        for line in process.stderr:
            seen.append(line)
            if f"| {phase} |" in line:
                break
        else:
            pytest.fail(f"the run ended before {phase}: {''.join(seen)}")
        process.send_signal(signal_number)
        printed, rest = process.communicate(timeout=600)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == code, rest
    assert "Traceback" not in rest
    assert "interrupted; the boxes not decided are unknown" in rest
    # With stderr not a terminal, the last progress line is the final one.
    finals = [line for line in rest.splitlines() if "| interrupted |" in line]
    assert len(finals) == 1 and "open 0 %" in finals[0]
    data = json.loads((out / "reach.json").read_text(encoding="utf-8"))
    assert data["interrupted"] is True
    assert abs(sum(box["fraction"] for box in data["boxes"]) - 1.0) < 1e-12
    assert any(box["reason"] == "interrupted" for box in data["boxes"])
    assert (out / "reach.txt").read_text(encoding="utf-8") in printed
    assert (out / "reach.png").read_bytes().startswith(b"\x89PNG")


def test_progress_lines_give_the_shares_phase_and_clock_and_a_final_line(
    tree: Path, tmp_path: Path
) -> None:
    command = [sys.executable, "-m", "romanesco", "verify", "reach", str(tree)]
    command += ["--env", "MountainCarContinuous-v0", "--box=-0.5:-0.4999,0:0", "--goal"]
    command += ["--budget", "60", "--progress", "0.5", "--out", str(tmp_path / "out")]
    done = subprocess.run(command, capture_output=True, text=True, timeout=600, check=False)
    assert done.returncode == 0, done.stderr
    lines = [line for line in done.stderr.splitlines() if " s of the budget left" in line]
    assert lines, done.stderr
    assert lines[-1].startswith("romanesco verify reach: proved 100 %, refuted 0 %, unknown 0 %")
    assert "| done |" in lines[-1] and lines[-1] == done.stderr.splitlines()[-1]
    for line in lines:
        assert " s elapsed, " in line and "open" in line


def test_out_is_checked_and_locked_before_any_work(tree: Path, tmp_path: Path) -> None:
    base = [sys.executable, "-m", "romanesco", "verify", "reach", str(tree)]
    base += ["--env", "MountainCarContinuous-v0", "--box=-0.6:-0.4,0:0", "--goal"]
    # A file where the folder should be: refused at once, nothing proved.
    afile = tmp_path / "a-file"
    afile.write_text("keep\n", encoding="utf-8")
    done = subprocess.run(
        [*base, "--out", str(afile)], capture_output=True, text=True, timeout=300, check=False
    )
    assert done.returncode == 2 and "--out must be a directory" in done.stderr
    assert "proving over" not in done.stderr and afile.read_text(encoding="utf-8") == "keep\n"
    # A second run into the folder a run holds is refused, naming the first.
    out = tmp_path / "out"
    first = subprocess.Popen(
        [*base, "--budget", "900", "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert first.stderr is not None
        assert "proving over" in first.stderr.readline()
        second = subprocess.run(
            [*base, "--budget", "5", "--out", str(out)],
            capture_output=True,
            text=True,
            timeout=300,
            check=False,
        )
        assert second.returncode == 2, second.stderr
        assert "is in use by another run (pid" in second.stderr
        assert "proving over" not in second.stderr
    finally:
        first.send_signal(signal.SIGINT)
        first.communicate(timeout=300)
    assert first.returncode == 130
    assert json.loads((out / "reach.json").read_text(encoding="utf-8"))["interrupted"] is True


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (
            [*MC_BOX, "--exhaust", "1000000000000000"],
            "--exhaust 1000000000000000 rolls out up to",
        ),
        ([*CARTPOLE, "--cells", "30"], "--cells 30: the cells' first grid over the box needs"),
    ],
)
def test_work_the_memory_cannot_hold_is_refused_up_front_naming_the_flag(
    tree: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    arguments: list[str],
    message: str,
) -> None:
    path = CARTPOLE_TREE if "--cells" in arguments else tree
    out = tmp_path / "out"
    code = main(["verify", "reach", str(path), *arguments, "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and message in err and "lower " in err, err
    assert "proving over" not in err and not out.exists()
