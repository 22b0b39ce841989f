"""Atomic file writes: a reader sees the old file or the new one, never a partial one.

And atomic folders: the files of one result written as a unit, with a
manifest every reader checks (:func:`write_folder`).
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Mapping
from pathlib import Path

from romanesco.errors import MixedFolderError

__all__ = [
    "FOLDER_FORMAT",
    "MANIFEST",
    "check_member",
    "read_manifest",
    "write_bytes_atomic",
    "write_folder",
    "write_text_atomic",
]


def write_bytes_atomic(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file in the same directory.

    The temporary file replaces ``path`` in one step; a failed write leaves
    no temporary file behind and the old ``path`` untouched.
    """
    target = Path(path)
    temporary = target.with_name(f".{target.name}.{os.urandom(8).hex()}.tmp")
    # os.open with mode 0o666 lets the umask decide the permissions, as a plain open would.
    descriptor = os.open(temporary, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
    try:
        with os.fdopen(descriptor, "wb") as stream:
            stream.write(data)
            stream.flush()
            # Without fsync a crash after the rename could leave an empty file at path.
            os.fsync(stream.fileno())
        os.replace(temporary, target)
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise


def write_text_atomic(path: str | os.PathLike[str], text: str) -> None:
    """:func:`write_bytes_atomic` for UTF-8 text."""
    write_bytes_atomic(path, text.encode("utf-8"))


#: The file a result folder lists its files in, with the digest of each.
MANIFEST = "manifest.json"
#: The format tag of the manifest.
FOLDER_FORMAT = "romanesco.folder/1"


def _digest(data: bytes) -> str:
    return "sha256:" + hashlib.sha256(data).hexdigest()


def write_folder(
    folder: str | os.PathLike[str], files: Mapping[str, bytes], *, adding: bool = False
) -> None:
    """Write ``files`` (name -> bytes) into ``folder`` as one unit, then its manifest.

    A result folder's files describe one search (``result.json`` and its
    ``tree.json``; ``trace.json`` and ``verify-report.json`` of its
    self-check); a reader must never see one run's tree beside another's
    result. The folder holds a manifest (:data:`MANIFEST`): each file's name
    and SHA-256 digest, written last; every reader of a file the manifest
    lists checks the file against it (:func:`check_member`). The steps:

    1. the old manifest goes, and with it every file it listed (those of
       ``files`` too): from here on the folder holds no file of the old run;
    2. each file is written atomically (:func:`write_bytes_atomic`);
    3. the manifest is written atomically, listing them.

    A failure or a crash anywhere leaves only files of this run (those
    written before a failure are removed again, so a failed write leaves
    none); a file edited afterwards no longer matches the manifest, and its
    readers refuse it. ``adding`` keeps the files the manifest lists (each
    checked first) and adds ``files`` to them: the self-check's files join
    its result's.

    Why a manifest rather than staging the files in a temporary folder and
    renaming it over the old one: the folder is the user's ``--out``, held
    by the run's lock (on the folder itself, :mod:`romanesco.cli._out`),
    and may hold files that are not the result's (a checkpoint, the user's
    own). Renaming a new folder into its place would drop the lock while
    the run still holds the folder, lose those files, and need the parent
    to be writable; a manifest keeps the folder and its layout.
    """
    path = Path(folder)
    kept = read_manifest(path) if adding else {}
    for name in kept:
        check_member(path / name)
    old = {} if adding else _manifest_or_empty(path)
    (path / MANIFEST).unlink(missing_ok=True)
    for name in (*old, *files):
        if name not in kept:
            (path / name).unlink(missing_ok=True)
    written: list[Path] = []
    try:
        for name, data in files.items():
            write_bytes_atomic(path / name, data)
            written.append(path / name)
        listing = {**kept, **{name: _digest(data) for name, data in files.items()}}
        document = {"format": FOLDER_FORMAT, "files": dict(sorted(listing.items()))}
        write_text_atomic(path / MANIFEST, json.dumps(document, indent=2) + "\n")
    except BaseException:
        for written_path in written:
            written_path.unlink(missing_ok=True)
        raise


def _manifest_or_empty(folder: Path) -> dict[str, str]:
    try:
        return read_manifest(folder)
    except MixedFolderError:
        return {}


def read_manifest(folder: str | os.PathLike[str]) -> dict[str, str]:
    """The files ``folder``'s manifest lists (name -> digest); {} when it has none."""
    path = Path(folder) / MANIFEST
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        return {}
    except (OSError, UnicodeDecodeError) as error:
        raise MixedFolderError(f"{str(path)!r} cannot be read: {error}") from None
    try:
        document = json.loads(text)
    except json.JSONDecodeError as error:
        raise MixedFolderError(f"{str(path)!r} is not JSON: {error}") from None
    files = document.get("files") if isinstance(document, dict) else None
    if (
        not isinstance(document, dict)
        or document.get("format") != FOLDER_FORMAT
        or not isinstance(files, dict)
        or not all(isinstance(k, str) and isinstance(v, str) for k, v in files.items())
        or not all(k == Path(k).name and k != MANIFEST for k in files)
    ):
        raise MixedFolderError(f"{str(path)!r} is not a {FOLDER_FORMAT} manifest")
    return files


def check_member(path: str | os.PathLike[str], data: bytes | None = None) -> None:
    """Refuse ``path`` if its folder's manifest lists it with another digest (or it is gone).

    ``data`` is the file's bytes when the caller has read them already. A
    file the manifest does not list, or in a folder with no manifest, is a
    file on its own: nothing to check.
    """
    target = Path(path)
    listing = read_manifest(target.parent)
    if target.name not in listing:
        return
    manifest = target.parent / MANIFEST
    try:
        content = target.read_bytes() if data is None else data
    except FileNotFoundError:
        raise MixedFolderError(
            f"{str(target)!r} is missing, but {str(manifest)!r} lists it: the folder was "
            "not completely written or a file was removed; run the command that wrote it again"
        ) from None
    if _digest(content) != listing[target.name]:
        raise MixedFolderError(
            f"{str(target)!r} is not the file {str(manifest)!r} lists (its digest differs): "
            "it was changed or replaced after the folder was written, so it may not belong "
            "with the folder's other files; run the command that wrote it again, or copy the "
            "file out of the folder to use it on its own"
        )
