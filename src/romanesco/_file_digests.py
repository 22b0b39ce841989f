"""Digests of files (BLAKE2b, 256 bits), remembered across processes by what ``stat`` says of them.

Every process that loads a compiled kernel names the kernel's cache folder
by a digest of the sources it was compiled from, and checks the kernel's
extension against its manifest (:mod:`romanesco._compiled`): hashing a
dozen sources and the 750 kB extension took about 20 ms of each fresh
``romanesco synth`` here, a tenth of what it spends beyond Python's and
numpy's start.

A file whose size, modification time, change time, inode and device are
those it had when it was hashed holds the same bytes. Python's bytecode
cache trusts less (the modification time and the size). Writing to a
file, renaming another onto it, ``touch`` and ``os.utime`` all set its
change time to the present, and no call a user can make sets it back; only
a change under the file system (a failing disk) goes unseen, as it does
for the bytecode cache.

Time stamps are coarse (a kernel tick, a few ms): a file written twice in
one tick can keep its times. So a digest is remembered only for a file
whose change time was at least :data:`SETTLED_NS` old when it was hashed
(git's rule for "racy" index entries); a younger file is hashed again by
the next process.

The hash is hashlib's BLAKE2b (``hashlib.blake2b`` is ``_blake2.blake2b``),
taken from its own module: importing hashlib loads OpenSSL, 7 of its 8 ms
here, for a process that hashes a few kB.

The store is a small JSON file (at most :data:`LIMIT` files, the least
recently hashed dropped first), written atomically when something new was
hashed. One that is missing, unreadable or malformed is an empty store;
one that cannot be written costs the next process its hashing, nothing
else.

Examples
--------
>>> import tempfile
>>> folder = Path(tempfile.mkdtemp())
>>> (folder / "a.txt").write_text("romanesco")
9
>>> digests = FileDigests(folder / "digests.json")
>>> digests.digest(folder / "a.txt")[:16]
'cb5a6be4a984e69e'
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

from romanesco._atomic import write_text_atomic

try:
    from _blake2 import blake2b
except ImportError:  # an interpreter built without it: hashlib's, from OpenSSL
    from hashlib import blake2b

__all__ = ["FORMAT", "LIMIT", "SETTLED_NS", "FileDigests", "digest_of"]

#: The store's format tag.
FORMAT = "romanesco.file-digests/1"
#: Files remembered at most.
LIMIT = 512
#: How old a file's change time must be for its digest to be remembered (2 s).
SETTLED_NS = 2_000_000_000


class FileDigests:
    """Digests of files, remembered in the JSON file ``store`` by their ``stat``."""

    def __init__(self, store: Path, limit: int = LIMIT) -> None:
        self.store = store
        self.limit = limit
        self.files = _read(store)
        self.changed = False

    def digest(self, path: Path) -> str:
        """The :func:`digest_of` the file at ``path`` (OSError if it cannot be read)."""
        name = os.path.abspath(path)
        status = os.stat(name)
        stamp = [
            status.st_size,
            status.st_mtime_ns,
            status.st_ctime_ns,
            status.st_ino,
            status.st_dev,
        ]
        entry = self.files.get(name)
        if entry is not None and entry[:5] == stamp:
            return str(entry[5])
        with open(name, "rb") as file:
            digest = digest_of(file.read())
        if time.time_ns() - status.st_ctime_ns >= SETTLED_NS:
            # The newest last (dropped last).
            self.files.pop(name, None)
            self.files[name] = [*stamp, digest]
            self.changed = True
        elif entry is not None:
            del self.files[name]
            self.changed = True
        return digest

    def save(self) -> None:
        """Write the store if a digest was added or dropped (quietly not, if it cannot be)."""
        if not self.changed:
            return
        kept = dict(list(self.files.items())[-self.limit :])
        text = json.dumps({"format": FORMAT, "files": kept}, separators=(",", ":"))
        try:
            write_text_atomic(self.store, text + "\n")
        except OSError:
            return
        self.files = kept
        self.changed = False


def digest_of(data: bytes) -> str:
    """The BLAKE2b digest of ``data``, 256 bits, in hex.

    >>> digest_of(b"romanesco")[:16]
    'cb5a6be4a984e69e'
    """
    return blake2b(data, digest_size=32).hexdigest()


def _read(store: Path) -> dict[str, list[int | str]]:
    """The store's entries that have the right shape; none if it is unreadable."""
    try:
        document = json.loads(store.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError):
        return {}
    if not isinstance(document, dict) or document.get("format") != FORMAT:
        return {}
    files = document.get("files")
    if not isinstance(files, dict):
        return {}
    return {
        name: entry
        for name, entry in files.items()
        if isinstance(entry, list)
        and len(entry) == 6
        and all(isinstance(value, int) and not isinstance(value, bool) for value in entry[:5])
        and isinstance(entry[5], str)
        and len(entry[5]) == 64
    }
