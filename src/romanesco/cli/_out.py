"""Output paths checked before the work starts, and output folders one run owns at a time.

A command that writes finds out whether it can before it searches, trains
or experiments: :func:`prepare_directory` creates ``--out`` and writes a
probe file in it, :func:`check_output_file` does the same beside ``-o``.
:func:`lock_directory` holds an advisory lock on the folder for the run,
so a second run into the same folder is refused, naming the first; the
operating system releases the lock when the process ends, however it ends.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import secrets
import time
from collections.abc import Iterator
from pathlib import Path

from romanesco.errors import SpecError
from romanesco.search import Checkpoint, SearchConfig

__all__ = [
    "LOCK_NAME",
    "check_checkpoint",
    "check_output_file",
    "lock_directory",
    "prepare_directory",
    "remove_stale",
]

#: The lock file in a locked output folder (left behind, empty of meaning once unlocked).
LOCK_NAME = ".romanesco.lock"


def prepare_directory(path: Path, flag: str) -> None:
    """Create ``path`` (and its parents) and check that a file can be written in it.

    Raises :class:`SpecError` naming ``flag`` and the path otherwise (a path
    under a file, a read-only or virtual file system).
    """
    if path.exists() and not path.is_dir():
        raise SpecError(f"{flag} must be a directory, got the file {str(path)!r}")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        raise SpecError(
            f"{flag} {str(path)!r} cannot be created: a part of the path is a file"
        ) from None
    except OSError as error:
        raise SpecError(f"{flag} {str(path)!r} cannot be created: {error.strerror}") from None
    _probe(path, flag, str(path))


def check_output_file(path: Path, flag: str) -> None:
    """Check that ``path`` can be written (its folder exists and takes a new file)."""
    if path.is_dir():
        raise SpecError(f"{flag} must be a file, got the directory {str(path)!r}")
    if not path.parent.is_dir():
        problem = "no such directory" if not path.parent.exists() else "its parent is a file"
        raise SpecError(f"{flag} {str(path)!r} cannot be written: {problem}")
    _probe(path.parent, flag, str(path))


def _probe(directory: Path, flag: str, shown: str) -> None:
    probe = directory / f".romanesco-probe.{secrets.token_hex(8)}"
    try:
        probe.write_bytes(b"")
    except OSError as error:
        raise SpecError(f"{flag} {shown!r} cannot be written: {error.strerror}") from None
    probe.unlink(missing_ok=True)


@contextlib.contextmanager
def lock_directory(path: Path, flag: str, command: str) -> Iterator[None]:
    """Hold the folder's lock while the block runs; SpecError naming the holder if taken."""
    lock = path / LOCK_NAME
    descriptor = os.open(lock, os.O_RDWR | os.O_CREAT, 0o666)
    try:
        try:
            fcntl.flock(descriptor, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(descriptor, 200, 0).decode("utf-8", "replace").strip()
            raise SpecError(
                f"{flag} {str(path)!r} is in use by another run ({holder or 'unknown'}): "
                f"wait for it to end or choose another {flag}"
            ) from None
        started = time.strftime("%Y-%m-%d %H:%M:%S")
        os.ftruncate(descriptor, 0)
        os.pwrite(
            descriptor, f"romanesco {command}, pid {os.getpid()}, since {started}".encode(), 0
        )
        yield
    finally:
        # Closing releases the lock.
        os.close(descriptor)


def remove_stale(path: Path, names: tuple[str, ...]) -> None:
    """Remove files a run writes that an earlier run left, so old and new never sit together."""
    for name in names:
        (path / name).unlink(missing_ok=True)


def check_checkpoint(path: Path, name: str, config: SearchConfig, *, force: bool) -> None:
    """Refuse to overwrite the checkpoint of another search in ``path`` unless ``force``.

    A checkpoint of this very search is left for the run to replace; one
    that cannot be read is treated as another search's.
    """
    if force or not (path / name).exists():
        return
    try:
        theirs = Checkpoint.read(path).config.to_json()
    except SpecError as error:
        why = f"it cannot be read: {str(error).removeprefix('resume: ')}"
    else:
        mine = config.to_json()
        differ = [key for key in mine if mine[key] != theirs.get(key)]
        if not differ:
            return
        why = f"it differs in {', '.join(differ)}"
    raise SpecError(
        f"--out {str(path)!r} holds the checkpoint of another search ({why}): continue it "
        f"with --resume {path}, choose another --out, or pass --force to discard it"
    )
