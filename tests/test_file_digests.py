"""Digests of files remembered by their stat: right for every file, hashed only once it changed."""

from __future__ import annotations

import hashlib
import json
import os
import time
from pathlib import Path

import pytest

from romanesco import _file_digests
from romanesco._file_digests import FORMAT, FileDigests


@pytest.fixture
def hashed(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """The sizes of the files hashed, in order (counts the real hashing)."""
    sizes: list[int] = []
    real = _file_digests.blake2b

    def blake2b(data: bytes, digest_size: int) -> hashlib._Hash:
        sizes.append(len(data))
        return real(data, digest_size=digest_size)

    monkeypatch.setattr(_file_digests, "blake2b", blake2b)
    return sizes


@pytest.fixture
def settled_at_once(monkeypatch: pytest.MonkeyPatch) -> None:
    """Every file counts as settled, however young (the tests write theirs just now)."""
    monkeypatch.setattr(_file_digests, "SETTLED_NS", 0)


def _sha(data: bytes) -> str:
    """hashlib's BLAKE2b-256 (OpenSSL's or CPython's: the same digests)."""
    return hashlib.blake2b(data, digest_size=32).hexdigest()


def test_a_settled_file_is_hashed_once_across_processes(
    tmp_path: Path, hashed: list[int], settled_at_once: None
) -> None:
    file = tmp_path / "kernel.so"
    file.write_bytes(b"\x7fELF" + bytes(1000))
    store = tmp_path / "digests.json"
    first = FileDigests(store)
    assert first.digest(file) == _sha(file.read_bytes())
    first.save()
    # A later process reads the store and trusts it: nothing is hashed.
    later = FileDigests(store)
    assert later.digest(file) == _sha(file.read_bytes())
    assert later.digest(file) == _sha(file.read_bytes())
    assert hashed == [1004]
    document = json.loads(store.read_text())
    assert document["format"] == FORMAT
    assert list(document["files"]) == [os.path.abspath(file)]


@pytest.mark.parametrize(
    "change",
    [
        pytest.param(lambda f: f.write_bytes(b"other bytes"), id="rewritten"),
        pytest.param(lambda f: _renamed_onto(f, b"renamed"), id="renamed-onto"),
        pytest.param(lambda f: f.write_bytes(b""), id="truncated"),
    ],
)  # fmt: skip
def test_a_changed_file_is_hashed_again(
    tmp_path: Path, hashed: list[int], settled_at_once: None, change: object
) -> None:
    file = tmp_path / "kernel.so"
    file.write_bytes(b"\x7fELF" + bytes(1000))
    store = tmp_path / "digests.json"
    digests = FileDigests(store)
    digests.digest(file)
    digests.save()
    change(file)  # type: ignore[operator]
    assert FileDigests(store).digest(file) == _sha(file.read_bytes())
    assert len(hashed) == 2


def _renamed_onto(file: Path, data: bytes) -> None:
    other = file.with_name("other")
    other.write_bytes(data)
    other.replace(file)


def test_a_file_changed_with_its_size_and_modification_time_kept_is_hashed_again(
    tmp_path: Path, hashed: list[int]
) -> None:
    """The change time moves on any write (and on ``os.utime``), and cannot be set back."""
    file = tmp_path / "kernel.so"
    file.write_bytes(b"\x7fELF" + bytes(1000))
    time.sleep(_file_digests.SETTLED_NS / 1e9 + 0.1)  # settled for real, the guard on
    store = tmp_path / "digests.json"
    digests = FileDigests(store)
    digests.digest(file)
    digests.save()
    assert store.exists()
    before = file.stat()
    file.write_bytes(b"\x7fELF" + bytes(999) + b"!")
    os.utime(file, ns=(before.st_atime_ns, before.st_mtime_ns))
    after = file.stat()
    assert (after.st_size, after.st_mtime_ns) == (before.st_size, before.st_mtime_ns)
    assert FileDigests(store).digest(file) == _sha(file.read_bytes())
    assert len(hashed) == 2


def test_a_young_file_is_not_remembered(tmp_path: Path, hashed: list[int]) -> None:
    """Written within the time stamps' granularity, it could change unseen: hash it each time."""
    file = tmp_path / "fresh.so"
    file.write_bytes(b"just built")
    store = tmp_path / "digests.json"
    digests = FileDigests(store)
    assert digests.digest(file) == _sha(b"just built")
    digests.save()
    assert not store.exists()
    assert FileDigests(store).digest(file) == _sha(b"just built")
    assert hashed == [10, 10]


def test_a_file_that_turned_young_again_is_forgotten(
    tmp_path: Path, hashed: list[int], monkeypatch: pytest.MonkeyPatch
) -> None:
    file = tmp_path / "kernel.so"
    file.write_bytes(b"old")
    store = tmp_path / "digests.json"
    monkeypatch.setattr(_file_digests, "SETTLED_NS", 0)
    digests = FileDigests(store)
    digests.digest(file)
    digests.save()
    monkeypatch.setattr(_file_digests, "SETTLED_NS", 10**18)
    file.write_bytes(b"new")
    again = FileDigests(store)
    assert again.digest(file) == _sha(b"new")
    again.save()
    assert json.loads(store.read_text())["files"] == {}


@pytest.mark.parametrize(
    "text",
    [
        "",
        "not json",
        "[]",
        json.dumps({"format": "romanesco.file-digests/0", "files": {}}),
        json.dumps({"format": FORMAT, "files": []}),
        json.dumps({"format": FORMAT, "files": {"x": [1, 2, 3]}}),
        json.dumps({"format": FORMAT, "files": {"x": [True, 1, 1, 1, 1, "0" * 64]}}),
        json.dumps({"format": FORMAT, "files": {"x": [1, 1, 1, 1, 1, "short"]}}),
    ],
    ids=[
        "empty", "garbage", "list", "old-format", "files-list", "short-entry", "bool",
        "short-digest",
    ],
)  # fmt: skip
def test_a_malformed_store_is_an_empty_one(
    tmp_path: Path, text: str, settled_at_once: None
) -> None:
    file = tmp_path / "kernel.so"
    file.write_bytes(b"bytes")
    store = tmp_path / "digests.json"
    store.write_text(text)
    digests = FileDigests(store)
    assert digests.digest(file) == _sha(b"bytes")
    digests.save()
    assert json.loads(store.read_text())["files"][os.path.abspath(file)][5] == _sha(b"bytes")


def test_an_entry_of_another_shape_is_not_trusted(tmp_path: Path, settled_at_once: None) -> None:
    """A store entry with a wrong digest but another stamp (another file, once) is not used."""
    file = tmp_path / "kernel.so"
    file.write_bytes(b"bytes")
    status = file.stat()
    stamp = [status.st_size, status.st_mtime_ns, status.st_ctime_ns + 1, status.st_ino]
    stamp.append(status.st_dev)
    store = tmp_path / "digests.json"
    files = {os.path.abspath(file): [*stamp, "0" * 64]}
    store.write_text(json.dumps({"format": FORMAT, "files": files}))
    assert FileDigests(store).digest(file) == _sha(b"bytes")


def test_an_unwritable_store_costs_nothing_but_the_hashing(
    tmp_path: Path, settled_at_once: None
) -> None:
    file = tmp_path / "kernel.so"
    file.write_bytes(b"bytes")
    store = tmp_path / "missing-folder" / "digests.json"
    digests = FileDigests(store)
    assert digests.digest(file) == _sha(b"bytes")
    digests.save()  # no error, no file, no temporary left
    assert not store.parent.exists()
    assert FileDigests(store).digest(file) == _sha(b"bytes")


def test_a_missing_file_raises_and_is_not_remembered(tmp_path: Path) -> None:
    digests = FileDigests(tmp_path / "digests.json")
    with pytest.raises(FileNotFoundError):
        digests.digest(tmp_path / "absent.so")
    assert not digests.changed


def test_the_store_keeps_the_most_recently_hashed(
    tmp_path: Path, hashed: list[int], settled_at_once: None
) -> None:
    files = []
    for index in range(5):
        files.append(tmp_path / f"{index}.so")
        files[-1].write_bytes(bytes(index + 1))
    store = tmp_path / "digests.json"
    digests = FileDigests(store, limit=3)
    for file in files:
        digests.digest(file)
    digests.digest(files[0])  # remembered: not hashed again, not moved
    digests.save()
    kept = json.loads(store.read_text())["files"]
    assert list(kept) == [os.path.abspath(file) for file in files[2:]]
    assert hashed == [1, 2, 3, 4, 5]
    # The two dropped are hashed again by the next process, the three kept are not.
    later = FileDigests(store, limit=3)
    for file in files:
        assert later.digest(file) == _sha(file.read_bytes())
    assert hashed == [1, 2, 3, 4, 5, 1, 2]
