"""Start states outside the state space, and the same message for every value below a minimum."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import romanesco
from romanesco.cli import main

MCC_TREE = {"format": "romanesco.tree/1", "features": ["position", "velocity"],
            "root": {"action": 1.0}}  # fmt: skip


@pytest.fixture
def tree(tmp_path: Path) -> Path:
    path = tmp_path / "tree.json"
    path.write_text(json.dumps(MCC_TREE))
    return path


@pytest.mark.parametrize(
    ("env", "states", "message"),
    [
        ("broccoli/mcc", "list:99,0", "state 0 has position = 99.0, outside [-1.2, 0.6], "
         "the range broccoli/mcc keeps position in"),
        ("broccoli/mcc", "list:-0.5,0;-0.5,0.8", "state 1 has velocity = 0.8, outside "
         "[-0.7, 0.7]"),
        ("MountainCarContinuous-v0", "list:-0.5,0.08", "state 0 has velocity = 0.08, outside "
         "[-0.07, 0.07], the range MountainCarContinuous-v0 keeps velocity in"),
        ("MountainCarContinuous-v0", "list:-1.3,0", "state 0 has position = -1.3"),
    ],
)  # fmt: skip
def test_replay_refuses_a_state_outside_the_state_space(
    tree: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], env: str, states: str,
    message: str,
) -> None:  # fmt: skip
    out = tmp_path / "trace.json"
    argv = ["replay", str(tree), "--env", env, "--initial-states", states, "-o", str(out)]
    assert main(argv) == 2
    assert f"romanesco replay: error: --initial-states: {message}" in capsys.readouterr().err
    assert not out.exists()


def test_replay_refuses_an_out_of_range_pendulum_speed(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "tree.json"
    path.write_text(
        json.dumps({"format": "romanesco.tree/1", "features": ["theta", "theta_dot"],
                    "root": {"action": 0.0}})
    )  # fmt: skip
    argv = ["replay", str(path), "--env", "broccoli/penc", "--initial-states", "list:3,9"]
    assert main([*argv, "-o", str(tmp_path / "t.json")]) == 2
    assert "state 0 has theta_dot = 9.0, outside [-8.0, 8.0]" in capsys.readouterr().err


def test_a_state_that_ends_at_once_is_warned_about_and_replayed(
    tree: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "trace.json"
    argv = ["replay", str(tree), "--env", "broccoli/mcc", "--initial-states", "list:0.5,0"]
    assert main([*argv, "-o", str(out)]) == 0
    assert capsys.readouterr().err == (
        "romanesco replay: warning: initial state 0 (position = 0.5, velocity = 0.0) ends the "
        "episode before the first action\n"
    )
    assert out.exists()


def test_states_on_the_bounds_are_accepted(
    tree: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["replay", str(tree), "--env", "MountainCarContinuous-v0", "--initial-states"]
    assert main([*argv, "list:-1.2,0.07;0.4,-0.07", "-o", str(tmp_path / "t.json")]) == 0
    assert capsys.readouterr().err == ""


def test_synth_refuses_a_state_outside_the_state_space_before_searching(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(romanesco, "synthesise", None)  # calling it would fail the test
    argv = ["synth", "--env", "broccoli/mcc", "--initial-states", "list:99,0", "--quiet"]
    assert main(argv) == 2
    assert "romanesco synth: error: --initial-states: state 0 has position = 99.0" in (
        capsys.readouterr().err
    )


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["synth", "--workers", "0"], "--workers must be >= 1, got '0'"),
        (["synth", "--workers", "-1"], "--workers must be >= 1, got '-1'"),
        (["synth", "--depth", "-1"], "--depth must be >= 0, got '-1'"),
        (["teacher", "train", "--env", "Pendulum-v1", "--out", "x.pt", "--timesteps", "0"],
         "--timesteps must be >= 1, got '0'"),
        (["teacher", "train", "--env", "Pendulum-v1", "--out", "x.pt", "--timesteps", "-1"],
         "--timesteps must be >= 1, got '-1'"),
    ],
)  # fmt: skip
def test_every_value_below_the_minimum_gets_the_same_message(
    capsys: pytest.CaptureFixture[str], argv: list[str], message: str
) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    assert exit_info.value.code == 2
    assert message in capsys.readouterr().err
