"""``romanesco export`` and ``romanesco verify exports``: exit codes, messages, atomic files."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from romanesco.cli import main
from romanesco.exporters import export
from romanesco.tree import Leaf, Split, TreeDocument, write_tree

from ..exporters.strategies import golden_document


@pytest.fixture
def tree_file(tmp_path: Path) -> Path:
    path = tmp_path / "tree.json"
    write_tree(golden_document(), path)
    return path


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    try:
        code = main(list(argv))
    except SystemExit as exit_info:  # argparse's own usage errors
        code = int(exit_info.code or 0)
    captured = capsys.readouterr()
    return code, captured.out, captured.err


@pytest.mark.parametrize(
    "target", ["python", "c", "smtlib", "smtlib-fp", "smtlib-rules", "rules", "dot"]
)
def test_export_prints_the_exporters_text(
    target: str, tree_file: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, out, err = run(capsys, "export", str(tree_file), "--to", target)
    assert (code, err) == (0, "")
    assert out == export(golden_document(), target)


def test_export_writes_the_file_and_png_needs_it(
    tree_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    header = tmp_path / "steer.h"
    code, out, _ = run(
        capsys, "export", str(tree_file), "--to", "c", "--c-type", "float", "--name", "steer",
        "-o", str(header),
    )  # fmt: skip
    assert (code, out) == (0, "")
    assert header.read_text() == export(golden_document(), "c", c_type="float", name="steer")
    code, _, err = run(capsys, "export", str(tree_file), "--to", "png")
    assert code == 2 and "--to png writes binary data: give -o FILE" in err
    picture = tmp_path / "tree.png"
    assert run(capsys, "export", str(tree_file), "--to", "png", "-o", str(picture))[0] == 0
    assert picture.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (["--to", "java"], "argument --to: invalid choice: 'java'"),
        (["--to", "c", "--c-type", "fixed:Q8.8"], "argument --c-type: c_type must be"),
        (["--to", "c", "--c-type", "half"], "got 'half'"),
        (
            ["--to", "c", "--name", "9lives"],
            "argument --name: name must be a C and Python identifier",
        ),
        (["--to", "python", "--name", "while"], "got 'while'"),
        (["--to", "python", "--c-type", "float"], "--c-type applies only to the C targets"),
        (["--to", "c", "--c-compare", "int"], "argument --c-compare: invalid choice: 'int'"),
        (
            ["--to", "c", "--c-type", "fixed:Q16.16", "--c-compare", "bits"],
            "--c-compare bits applies to the double and float variants",
        ),
        (["--to", "dot", "--c-compare", "bits"], "--c-compare applies only to the C targets"),
    ],
)
def test_export_usage_errors_name_the_flag_and_value(
    arguments: list[str], message: str, tree_file: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, out, err = run(capsys, "export", str(tree_file), *arguments)
    assert (code, out) == (2, "")
    assert message in err


def test_export_of_a_missing_or_bad_tree_is_exit_two(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, _, err = run(capsys, "export", str(tmp_path / "none.json"), "--to", "c")
    assert code == 2 and "TREE" in err and "none.json" in err and "No such file" in err
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "romanesco.tree/1", "features": ["x"], "root": {"action": NaN}}')
    code, _, err = run(capsys, "export", str(bad), "--to", "c")
    assert code == 2 and "$.root.action: expected a finite number, got nan" in err


def test_a_failed_export_leaves_no_file_at_all(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    tree = tmp_path / "big.json"
    write_tree(TreeDocument(Split(0, 0.0, Leaf(1.0), Leaf(1e9)), ("x",)), tree)
    output = tmp_path / "out" / "policy.h"
    output.parent.mkdir()
    code, _, err = run(
        capsys, "export", str(tree), "--to", "c", "--c-type", "fixed:Q16.16", "-o", str(output)
    )
    assert code == 2 and "got 1000000000.0" in err
    assert list(output.parent.iterdir()) == []
    code, _, err = run(capsys, "export", str(tree), "--to", "c", "-o", str(tmp_path / "no" / "p.h"))
    assert code == 2 and "-o" in err and "no such directory" in err


def test_a_write_that_fails_midway_keeps_the_old_file_and_no_partial_one(
    tree_file: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    output = tmp_path / "out"
    output.mkdir()
    target = output / "policy.py"
    target.write_text("old\n")

    def fail(descriptor: int) -> None:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "fsync", fail)
    code, _, err = run(capsys, "export", str(tree_file), "--to", "python", "-o", str(target))
    assert code == 2 and "No space left on device" in err and "-o" in err
    assert target.read_text() == "old\n"
    assert sorted(path.name for path in output.iterdir()) == ["policy.py"]


def test_verify_exports_passes_on_every_target(
    tree_file: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, out, err = run(capsys, "verify", "exports", str(tree_file))
    assert (code, err) == (0, "")
    lines = out.splitlines()
    assert lines[0].split() == ["target", "proof", "differential", "run"]
    labels = [line.split("  ")[0] for line in lines[1:]]
    assert labels == [
        "python", "c (double)", "c (double, bits)", "c (float)", "c (float, bits)",
        "c (fixed:Q16.16)", "smtlib", "smtlib-fp", "smtlib-rules", "rules", "dot",
    ]  # fmt: skip
    assert all("proved" in line and " ok (" in line for line in lines[1:])
    assert "gcc, clang" in lines[2]


def test_verify_an_edited_artifact_fails_with_the_counterexample(
    tree_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    edited = tmp_path / "policy.h"
    header = str(export(golden_document(), "c", c_type="float"))
    edited.write_text(header.replace("obs[1] <= 0x1.999998p-4f", "obs[1] <= 0x1.99999ap-4f"))
    code, out, err = run(
        capsys, "verify", "exports", str(tree_file), "--to", "c", "--c-type", "float",
        "--artifact", str(edited),
    )  # fmt: skip
    assert (code, err) == (1, "")
    assert "c (float)  FAILED: refuted" in out
    assert "counterexample: obs = [" in out and "0.10000000149011612" in out
    assert "the artifact gives" in out and "the tree" in out
    edited.write_text(header)
    code, out, _ = run(
        capsys, "verify", "exports", str(tree_file), "--to", "c", "--c-type", "float",
        "--artifact", str(edited),
    )  # fmt: skip
    assert code == 0 and "proved" in out


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (["--to", "png"], "argument --to: invalid choice: 'png'"),
        (["--c-type", "fixed:Q8.8"], "argument --c-type: c_type must be"),
        (["--artifact", "x.h"], "--artifact needs exactly one --to TARGET, got none"),
        (["--artifact", "x.h", "--to", "c", "python"], "got ['c', 'python']"),
        (
            ["--artifact", "x.h", "--to", "rules", "--c-type", "float"],
            "--c-type and --c-compare apply only to --to c",
        ),
        (["--to", "python", "--c-type", "float"], "--c-type and --c-compare apply only to --to c"),
        (["--to", "c", "--c-compare", "ieee"], "argument --c-compare: invalid choice: 'ieee'"),
        (
            ["--to", "c", "--c-type", "fixed:Q16.16", "--c-compare", "bits"],
            "--c-compare bits applies to double and float",
        ),
        (["--artifact", "missing.h", "--to", "c"], "--artifact 'missing.h' cannot be read"),
    ],
)
def test_verify_usage_errors_are_exit_two(
    arguments: list[str], message: str, tree_file: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, _, err = run(capsys, "verify", "exports", str(tree_file), *arguments)
    assert code == 2
    assert message in err


def test_verify_exports_checks_what_it_can_when_a_variant_cannot_hold_the_tree(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # 40000 is beyond Q16.16: that variant is reported, every other target is still checked.
    path = tmp_path / "tree.json"
    write_tree(TreeDocument(Split(0, 0.5, Leaf(1.0), Leaf(40000.0)), ("x",)), path)
    code, out, err = run(capsys, "verify", "exports", str(path), "--no-differential")
    assert (code, err) == (0, "")
    rows = {line.split("  ")[0]: line for line in out.splitlines()[1:]}
    assert "not checked: action must lie in the fixed:Q16.16 range" in rows["c (fixed:Q16.16)"]
    assert len(rows) == 11
    assert all("proved" in row for label, row in rows.items() if label != "c (fixed:Q16.16)")
    code, _, err = run(
        capsys, "verify", "exports", str(path), "--to", "c", "--c-type", "fixed:Q16.16"
    )
    assert code == 2 and "cannot be exported to any requested target" in err


def test_fixed_point_proof_ignores_a_leaf_no_input_reaches(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # 1e6 * 2^16 is beyond int32: every Q16.16 input goes le, and 1e10 needs no Q16.16 value.
    path = tmp_path / "tree.json"
    write_tree(TreeDocument(Split(0, 1e6, Leaf(1.0), Leaf(1e10)), ("x",)), path)
    code, out, err = run(
        capsys, "verify", "exports", str(path), "--to", "c", "--c-type", "fixed:Q16.16"
    )
    assert (code, err) == (0, ""), out
    assert "proved" in out and " ok (" in out


def test_verify_needs_a_check_name(capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run(capsys, "verify")
    assert code == 2 and "CHECK" in err


def test_the_installed_command_runs(tree_file: Path) -> None:
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "romanesco",
            "verify",
            "exports",
            str(tree_file),
            "--to",
            "rules",
            "dot",
        ],
        capture_output=True,
        text=True,
    )
    assert result.returncode == 0, result.stderr
    assert "rules" in result.stdout and "dot" in result.stdout
