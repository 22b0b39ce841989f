"""``romanesco synth --incumbent TREE``: the same result, and clear refusals."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from romanesco.cli import main
from romanesco.tree import Leaf, Split, TreeDocument, write_tree

SMALL = [
    "synth", "--env", "broccoli/mcc", "--depth", "2", "--actions", "uniform:3",
    "--grid", "count:3", "--initial-states", "list:-0.5,0;-0.4,0", "--horizon", "300",
    "--quiet", "--no-verify", "--json", "--workers", "1",
]  # fmt: skip
FEATURES = ("position", "velocity")


def _run(tmp_path: Path, name: str, *extra: str) -> dict[str, object]:
    assert main([*SMALL, "--out", str(tmp_path / name), *extra]) == 0
    data = json.loads((tmp_path / name / "result.json").read_text())
    assert isinstance(data, dict)
    return data


def test_same_tree_and_score_with_the_depth_one_optimum(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    plain = _run(tmp_path, "plain")
    assert main([*SMALL, "--depth", "1", "--out", str(tmp_path / "one")]) == 0
    seeded = _run(tmp_path, "seeded", "--incumbent", str(tmp_path / "one" / "tree.json"))
    capsys.readouterr()
    assert (seeded["tree"], seeded["score"], seeded["returns"]) == (
        plain["tree"], plain["score"], plain["returns"],
    )  # fmt: skip
    assert seeded["config"] == plain["config"]


@pytest.mark.parametrize(
    ("document", "message"),
    [
        (TreeDocument(Split(1, 0.01, Leaf(1.0), Leaf(-1.0)), FEATURES),
         "--incumbent split 0 (preorder) has threshold 0.01 on feature 1, which is not in "
         "the grid count:3"),
        (TreeDocument(Leaf(0.25), FEATURES),
         "--incumbent leaf 0 (left to right) has action 0.25, which is not in the action set"),
        (TreeDocument(Leaf(0.0), ("x", "v")),
         "reads features ['x', 'v'], but broccoli/mcc has ['position', 'velocity']"),
    ],
)  # fmt: skip
def test_trees_outside_the_space_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], document: TreeDocument, message: str
) -> None:
    path = tmp_path / "tree.json"
    write_tree(document, path)
    assert main([*SMALL, "--out", str(tmp_path / "out"), "--incumbent", str(path)]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not (tmp_path / "out" / "result.json").exists()


def test_bad_files_and_combinations_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = ["--out", str(tmp_path / "out")]
    assert main([*SMALL, *out, "--incumbent", str(tmp_path / "missing.json")]) == 2
    assert "--incumbent" in capsys.readouterr().err
    (tmp_path / "bad.json").write_text("{")
    assert main([*SMALL, *out, "--incumbent", str(tmp_path / "bad.json")]) == 2
    assert "expected JSON text" in capsys.readouterr().err
    write_tree(TreeDocument(Leaf(0.0), FEATURES), tmp_path / "leaf.json")
    assert (
        main([*SMALL, *out, "--strategy", "oracle", "--incumbent", str(tmp_path / "leaf.json")])
        == 2
    )
    assert (
        "--incumbent works with a single pruned search, not strategy 'oracle'"
        in capsys.readouterr().err
    )
    assert not (tmp_path / "out").exists()
