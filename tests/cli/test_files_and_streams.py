"""Output files, result folders and standard output under faults, as a user meets them.

Every case runs the command in a subprocess: a full stdout (``/dev/full``),
a closed one, a file-size limit (``ulimit -f``, set with ``setrlimit`` in
the child), a FIFO or a symbolic link as ``-o``, an edited or mixed result
folder. Each must end in one line naming the file or stream, the right exit
code, no traceback and no partial or mixed output.
"""

from __future__ import annotations

import json
import os
import resource
import socket
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest

from romanesco._atomic import MANIFEST, check_member, read_manifest, write_folder
from romanesco.cli._out import folder_problem
from romanesco.errors import MixedFolderError
from romanesco.tree import Leaf, TreeDocument, read_tree

SMALL = ["--env", "broccoli/mcc", "--depth", "1", "--actions", "uniform:2", "--quiet"]


def _run(
    *args: str,
    stdout: int | None = subprocess.PIPE,
    preexec_fn: Callable[[], None] | None = None,
) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "romanesco", *args],
        stdout=stdout,
        stderr=subprocess.PIPE,
        text=True,
        timeout=900,
        preexec_fn=preexec_fn,
    )


def _one_line(stderr: str, start: str) -> None:
    assert "Traceback" not in stderr
    assert stderr.startswith(start) and stderr.count("\n") == 1, stderr


@pytest.fixture(scope="module")
def result_folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("result") / "out"
    done = _run("synth", *SMALL, "--no-verify", "--out", str(out))
    assert done.returncode == 0, done.stderr
    return out


def _copy(folder: Path, tmp_path: Path) -> Path:
    copy = tmp_path / folder.name
    copy.mkdir()
    for path in folder.iterdir():
        (copy / path.name).write_bytes(path.read_bytes())
    return copy


def _full_stdout() -> int:
    return os.open("/dev/full", os.O_WRONLY)


# --- standard output ---------------------------------------------------------------------


@pytest.mark.parametrize("command", ["envs", "envs --json", "export TREE --to python"])
def test_a_full_stdout_is_one_line_and_exit_2(command: str, result_folder: Path) -> None:
    args = command.replace("TREE", str(result_folder / "tree.json")).split()
    descriptor = _full_stdout()
    try:
        done = _run(*args, stdout=descriptor)
    finally:
        os.close(descriptor)
    assert done.returncode == 2
    _one_line(
        done.stderr,
        f"romanesco {args[0]}: error: stdout cannot be written: No space left on device",
    )


def test_synth_with_a_full_stdout_keeps_its_result_and_says_so(tmp_path: Path) -> None:
    out = tmp_path / "out"
    descriptor = _full_stdout()
    try:
        done = _run("synth", *SMALL, "--no-verify", "--out", str(out), stdout=descriptor)
    finally:
        os.close(descriptor)
    assert done.returncode == 2
    _one_line(
        done.stderr,
        "romanesco synth: error: stdout cannot be written: No space left on device; wrote "
        f"{out / 'result.json'} and {out / 'tree.json'}, not self-checked",
    )
    assert set(read_manifest(out)) == {"result.json", "tree.json"}


@pytest.mark.parametrize("command", ["envs", "export TREE --to python", "synth"])
def test_a_closed_stdout_is_refused_before_any_work(command: str, result_folder: Path) -> None:
    args = command.replace("TREE", str(result_folder / "tree.json")).split()
    done = _run(*args, stdout=None, preexec_fn=lambda: os.close(1))
    assert done.returncode == 2
    _one_line(done.stderr, f"romanesco {args[0]}: error: stdout is closed: ")


# --- file-size limits ----------------------------------------------------------------------


def _file_size_limit(size: int) -> Callable[[], None]:
    return lambda: resource.setrlimit(resource.RLIMIT_FSIZE, (size, size))


def test_synth_under_a_file_size_limit_writes_nothing_and_says_the_result_is_lost(
    tmp_path: Path, result_folder: Path
) -> None:
    # An earlier run's folder: the new run must not leave its tree beside the old result.
    out = _copy(result_folder, tmp_path)
    done = _run(
        "synth", *SMALL, "--depth", "2", "--no-verify", "--out", str(out),
        preexec_fn=_file_size_limit(1000),
    )  # fmt: skip
    assert done.returncode == 1
    _one_line(
        done.stderr,
        f"romanesco synth: error: --out {str(out)!r} cannot be written (File too large); "
        "the result is lost: nothing written",
    )
    left = {path.name for path in out.iterdir()}
    assert not left & {"result.json", "tree.json", MANIFEST}, left


def test_a_self_check_that_cannot_write_leaves_the_earlier_folder_whole(
    tmp_path: Path, result_folder: Path
) -> None:
    out = _copy(result_folder, tmp_path)
    before = {path.name: path.read_bytes() for path in out.iterdir()}
    done = _run(
        "synth", *SMALL, "--depth", "2", "--out", str(out), preexec_fn=_file_size_limit(1000)
    )
    assert done.returncode == 1
    assert "Traceback" not in done.stderr
    assert done.stderr.endswith(
        "romanesco synth: error: the self-check cannot write a file (File too large); the "
        "result is lost: nothing written\n"
    )
    assert {path.name: path.read_bytes() for path in out.iterdir()} == before
    assert folder_problem(out / "result.json") is None


def test_distil_under_a_file_size_limit_writes_nothing(tmp_path: Path) -> None:
    pytest.importorskip("sklearn")
    out = tmp_path / "out"
    # A run without the limit first: the kernels it loads are cached (a cache that cannot
    # be written is another message).
    args = ["distil", "--env", "Pendulum-v1", "--depth", "1", "--rounds", "0", "--episodes"]
    warm = _run(*args, "1", "--validation", "1", "--out", str(tmp_path / "warm"), "--quiet")
    assert warm.returncode == 0, warm.stderr
    done = _run(
        "distil", "--env", "Pendulum-v1", "--depth", "1", "--rounds", "0", "--episodes", "1",
        "--validation", "1", "--out", str(out), "--quiet", preexec_fn=_file_size_limit(100),
    )  # fmt: skip
    assert done.returncode == 1
    _one_line(
        done.stderr,
        f"romanesco distil: error: --out {str(out)!r} cannot be written (File too large); "
        "the distilled tree is lost: nothing written",
    )
    assert not out.exists()


# --- -o: what it may replace ----------------------------------------------------------------


def test_export_refuses_a_fifo_and_leaves_it_one(tmp_path: Path, result_folder: Path) -> None:
    fifo = tmp_path / "policy.py"
    os.mkfifo(fifo)
    done = _run("export", str(result_folder / "tree.json"), "--to", "python", "-o", str(fifo))
    assert done.returncode == 2
    _one_line(
        done.stderr,
        f"romanesco export: error: -o must be a regular file or a new path, got the FIFO "
        f"{str(fifo)!r}",
    )
    assert fifo.is_fifo()


def test_replay_refuses_a_socket(tmp_path: Path, result_folder: Path) -> None:
    path = tmp_path / "s"
    with socket.socket(socket.AF_UNIX) as server:
        server.bind(str(path))
        done = _run("replay", str(result_folder / "result.json"), "-o", str(path))
    assert done.returncode == 2
    _one_line(done.stderr, "romanesco replay: error: -o must be a regular file or a new path, ")
    assert "got the socket" in done.stderr


def test_export_refuses_a_symbolic_link_and_leaves_link_and_target(
    tmp_path: Path, result_folder: Path
) -> None:
    target = tmp_path / "real.h"
    target.write_text("mine\n")
    link = tmp_path / "link.h"
    link.symlink_to(target)
    done = _run("export", str(result_folder / "tree.json"), "--to", "c", "-o", str(link))
    assert done.returncode == 2
    _one_line(
        done.stderr,
        f"romanesco export: error: -o {str(link)!r} is a symbolic link (to {str(target)!r}): "
        "give the path of the file itself, or a new path",
    )
    assert link.is_symlink() and target.read_text() == "mine\n"


def test_out_on_a_dangling_link_says_so(tmp_path: Path) -> None:
    link = tmp_path / "out"
    link.symlink_to(tmp_path / "gone")
    done = _run("synth", *SMALL, "--out", str(link))
    assert done.returncode == 2
    _one_line(
        done.stderr,
        f"romanesco synth: error: --out {str(link)!r} is a symbolic link to "
        f"{str(tmp_path / 'gone')!r}, which does not exist: create that folder, or choose "
        "another --out",
    )


# --- a result folder is one unit -------------------------------------------------------------


def _other_tree(folder: Path) -> None:
    document = read_tree(folder / "tree.json")
    (folder / "tree.json").write_text(
        json.dumps(TreeDocument(Leaf(1.0), document.features).to_json()) + "\n"
    )


@pytest.mark.parametrize(
    "command",
    [
        "verify result OUT/result.json",
        "verify exports OUT/tree.json --to python --no-differential",
        "verify property OUT/tree.json --assert action<=1",
    ],
)
def test_every_verify_command_fails_a_folder_whose_tree_was_edited(
    tmp_path: Path, result_folder: Path, command: str
) -> None:
    out = _copy(result_folder, tmp_path)
    _other_tree(out)
    done = _run(*command.replace("OUT", str(out)).split())
    assert done.returncode == 1
    assert done.stdout.startswith(
        f"FAILED: the result folder is not one unit: {str(out / 'tree.json')!r} is not the file "
        f"{str(out / MANIFEST)!r} lists (its digest differs)"
    )
    assert "Traceback" not in done.stderr


def test_without_a_manifest_the_tree_is_compared_with_the_result(
    tmp_path: Path, result_folder: Path
) -> None:
    out = _copy(result_folder, tmp_path)
    (out / MANIFEST).unlink()
    _other_tree(out)
    done = _run("verify", "result", str(out / "result.json"))
    assert done.returncode == 1
    assert done.stdout == (
        f"FAILED: the result folder is not one unit: {str(out / 'tree.json')!r} is not the tree "
        f"of {str(out / 'result.json')!r}: the folder mixes two runs or one of them was edited\n"
    )


def test_export_refuses_a_tree_its_folder_does_not_list(
    tmp_path: Path, result_folder: Path
) -> None:
    out = _copy(result_folder, tmp_path)
    _other_tree(out)
    done = _run("export", str(out / "tree.json"), "--to", "python")
    assert done.returncode == 2 and done.stdout == ""
    _one_line(done.stderr, f"romanesco export: error: {str(out / 'tree.json')!r} is not the file ")


def test_an_honest_folder_passes_and_is_listed_whole(result_folder: Path) -> None:
    assert set(read_manifest(result_folder)) == {"result.json", "tree.json"}
    done = _run("verify", "result", str(result_folder / "result.json"))
    assert done.returncode == 0, done.stdout + done.stderr


def test_a_failed_folder_write_leaves_no_file_of_either_run(tmp_path: Path) -> None:
    folder = tmp_path / "out"
    folder.mkdir()
    write_folder(folder, {"tree.json": b"old tree\n", "result.json": b"old result\n"})
    (folder / "mine.txt").write_text("the user's own\n")
    # The second file of the new run cannot be written (its folder does not exist).
    with pytest.raises(FileNotFoundError):
        write_folder(folder, {"tree.json": b"new tree\n", "missing/result.json": b"new\n"})
    assert sorted(path.name for path in folder.iterdir()) == ["mine.txt"]


def test_a_member_removed_after_the_write_is_named(tmp_path: Path) -> None:
    folder = tmp_path / "out"
    folder.mkdir()
    write_folder(folder, {"tree.json": b"{}\n", "result.json": b"{}\n"})
    (folder / "result.json").unlink()
    with pytest.raises(MixedFolderError, match=r"result\.json' is missing, but"):
        check_member(folder / "result.json")


# --- messages ---------------------------------------------------------------------------------


def test_an_empty_initial_states_spec_is_refused_as_an_empty_grid_is(tmp_path: Path) -> None:
    for flag in ("--initial-states", "--grid"):
        done = _run("synth", *SMALL, flag, "", "--out", str(tmp_path / "out"))
        assert done.returncode == 2
        _one_line(done.stderr, f"romanesco synth: error: {flag} ")
        assert "''" in done.stderr
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    ("given", "missing", "what"), [("a.pt", "a.json", "record"), ("a.json", "a.pt", "weights")]
)
def test_a_teacher_without_its_partner_names_both_files(
    tmp_path: Path, given: str, missing: str, what: str
) -> None:
    pytest.importorskip("torch")
    (tmp_path / given).write_text("garbage\n")
    done = _run(
        "distil", "--env", "Pendulum-v1", "--depth", "1", "--teacher", str(tmp_path / given),
        "--out", str(tmp_path / "out"),
    )  # fmt: skip
    assert done.returncode == 2
    _one_line(
        done.stderr,
        f"romanesco distil: error: --teacher {str(tmp_path / given)!r} must be a saved teacher, "
        "a weights file (.pt) with its record (.json) beside it (romanesco teacher train writes "
        f"both); its {what} {str(tmp_path / missing)!r} is missing",
    )
