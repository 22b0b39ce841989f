"""Checkpoints of a running search: ``romanesco.checkpoint/1`` JSON.

A checkpoint records a prefix of the canonical order that the search has
finished, up to the end of a block: the position right after it, the first
best tree in it, and the stats of the trees rolled out in it. A search resumed from it searches the
rest and merges, so it returns the same tree as an uninterrupted run. The
config's digest ties a checkpoint to its search.

Examples
--------
>>> from romanesco.search import resolve_config
>>> _, config = resolve_config("broccoli/mcc", depth=1, actions="uniform:2",
...                            grid="count:2", initial_states="list:-0.5,0")
>>> c = Checkpoint.start(config)
>>> Checkpoint.from_json(c.to_json()) == c
True
"""

from __future__ import annotations

import hashlib
import json
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from romanesco._atomic import write_text_atomic
from romanesco._documents import (
    AnyOf,
    Array,
    Boolean,
    Document,
    HexFloat,
    Integer,
    Null,
    Object,
    Reader,
    Text,
    check_format,
    load,
)
from romanesco._version import __version__
from romanesco.errors import CheckpointFormatError, SpecError
from romanesco.search._problem import Found, Position
from romanesco.search._progress import CHECKPOINT_NAME
from romanesco.search._result import CONFIG_SCHEMA, STATS_SCHEMA, SearchConfig

__all__ = [
    "CHECKPOINT_FORMAT",
    "CHECKPOINT_NAME",
    "Checkpoint",
    "CheckpointWriter",
    "config_digest",
]

CHECKPOINT_FORMAT = "romanesco.checkpoint/1"
_COUNT = Integer(minimum=0)
_BLOCK_KEY = Array(Array(Integer()), min_items=3, max_items=3)

#: The shape of ``romanesco.checkpoint/1`` (see :mod:`romanesco._documents`).
CHECKPOINT_DOCUMENT = Document(
    CHECKPOINT_FORMAT,
    Object(
        {
            "format": Text((CHECKPOINT_FORMAT,)),
            "version": Text(non_empty=True),
            "config_digest": Text(),
            "config": CONFIG_SCHEMA,
            "next": Object(
                {
                    "block": _COUNT,
                    "code": _COUNT,
                    "block_key": AnyOf((_BLOCK_KEY, Null()), "a list of 3 lists or null"),
                }
            ),
            "best": AnyOf(
                (
                    Object(
                        {
                            "goal": Boolean(),
                            "score": HexFloat(),
                            "block": _COUNT,
                            "codes": Array(_COUNT),
                        }
                    ),
                    Null(),
                ),
                "the best tree so far, or null",
            ),
            "stats": STATS_SCHEMA,
        }
    ),
    "A finished prefix of a running search, written to OUT/checkpoint so that an "
    "interrupted search can resume: the search's config and its SHA-256 (config_digest, "
    "of the config's JSON with sorted keys), the position in the canonical order right "
    "after the prefix (next), the first best tree in it (its score as a float.hex() "
    "string, its block and codes) and the stats of the trees rolled out in it.",
)


def config_digest(config: SearchConfig) -> str:
    """SHA-256 of the config's canonical JSON (floats by their exact repr)."""
    text = json.dumps(config.to_json(), sort_keys=True, allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


@dataclass(frozen=True, slots=True)
class Checkpoint:
    """A finished prefix of a search: up to ``position``, its best tree and stats.

    ``block_key`` is the shape and features of the block at ``position``
    (None past the last block), so a checkpoint from a different
    enumeration is refused rather than misread.
    """

    config: SearchConfig
    position: Position
    block_key: tuple[tuple[int, ...], tuple[int, ...], tuple[int, ...]] | None
    found: Found | None
    trees: int
    rollouts: int
    steps: int
    seconds: float

    @classmethod
    def start(cls, config: SearchConfig) -> Checkpoint:
        """The checkpoint of a search that has not started."""
        return cls(config, Position(0, 0), None, None, 0, 0, 0, 0.0)

    def to_json(self) -> dict[str, Any]:
        found = self.found
        return {
            "format": CHECKPOINT_FORMAT,
            "version": __version__,
            "config_digest": config_digest(self.config),
            "config": self.config.to_json(),
            "next": {
                "block": self.position.block,
                "code": self.position.code,
                "block_key": None if self.block_key is None else [list(k) for k in self.block_key],
            },
            "best": None
            if found is None
            else {
                "goal": found.goal,
                # float.hex: exact bits, NaN and infinities included.
                "score": found.score.hex(),
                "block": found.block,
                "codes": list(found.codes),
            },
            "stats": {
                "trees_considered": self.trees,
                "rollouts": self.rollouts,
                "env_steps": self.steps,
                "seconds": self.seconds,
            },
        }

    @classmethod
    def from_json(cls, data: Any, *, name: str = "checkpoint") -> Checkpoint:
        """Read :meth:`to_json`'s output strictly; ``name`` starts every message.

        Raises
        ------
        CheckpointFormatError
            Naming the JSON path of the first bad value, or the config digest
            that does not match.
        """
        reader = Reader(CheckpointFormatError, name)
        check_format(reader, data, CHECKPOINT_FORMAT)
        document = reader.check(CHECKPOINT_DOCUMENT.root, data)
        config = SearchConfig.from_json(document["config"], reader, "$.config")
        if config_digest(config) != document["config_digest"]:
            raise reader.expected(
                "$.config_digest", "the digest of its config", "another (the file was edited)"
            )
        following = document["next"]
        key = following["block_key"]
        best = document["best"]
        stats = document["stats"]
        return cls(
            config=config,
            position=Position(following["block"], following["code"]),
            block_key=None if key is None else (tuple(key[0]), tuple(key[1]), tuple(key[2])),
            found=None
            if best is None
            else Found(
                best["goal"], float.fromhex(best["score"]), best["block"], tuple(best["codes"])
            ),
            trees=stats["trees_considered"],
            rollouts=stats["rollouts"],
            steps=stats["env_steps"],
            seconds=float(stats["seconds"]),
        )

    @classmethod
    def read(cls, out_dir: str | os.PathLike[str]) -> Checkpoint:
        """The checkpoint in ``out_dir``; SpecError naming the path if there is none."""
        path = Path(out_dir) / CHECKPOINT_NAME
        if not path.exists():
            raise SpecError(f"resume: no checkpoint at {str(path)!r}")
        reader, data = load(path, CHECKPOINT_FORMAT, CheckpointFormatError, "resume: checkpoint")
        return cls.from_json(data, name=reader.name)

    def require_config(self, config: SearchConfig) -> None:
        """SpecError unless ``config`` is the search this checkpoint belongs to."""
        if config_digest(config) == config_digest(self.config):
            return
        mine, theirs = self.config.to_json(), config.to_json()
        differ = [key for key in mine if mine[key] != theirs.get(key)]
        raise SpecError(
            "resume: the checkpoint belongs to a different search (it differs in "
            f"{', '.join(differ)}); run with the same settings as the interrupted search"
        )


class CheckpointWriter:
    """Writes ``OUT/checkpoint`` atomically, at most every ``every`` seconds.

    ``every`` of 0 writes on every offer (for tests); None never writes on
    a timer, only when forced (on Ctrl-C).
    """

    def __init__(self, out_dir: str | os.PathLike[str], every: float | None) -> None:
        if every is not None and (not isinstance(every, int | float) or not every >= 0):
            raise SpecError(f"checkpoint_every must be a number of seconds >= 0, got {every!r}")
        self.path = Path(out_dir) / CHECKPOINT_NAME
        self.every = every
        self.last = time.perf_counter()
        self.written = 0

    def due(self) -> bool:
        """Whether a checkpoint is due now."""
        return self.every is not None and time.perf_counter() - self.last >= self.every

    def write(self, checkpoint: Checkpoint) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        write_text_atomic(self.path, json.dumps(checkpoint.to_json(), indent=2) + "\n")
        self.last = time.perf_counter()
        self.written += 1
