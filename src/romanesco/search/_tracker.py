"""What a running search has finished: progress reports and checkpoints.

The :class:`Tracker` holds the finished prefix of the canonical order (the
position after it, its first best tree, its stats), whether the search runs
in this process or sharded, and turns it into progress reports and
checkpoints.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

from romanesco.errors import SpecError
from romanesco.search._checkpoint import Checkpoint, CheckpointWriter
from romanesco.search._ctrl_c import raise_if_pressed
from romanesco.search._problem import Found, Position, Problem, UnitResult, merge
from romanesco.search._progress import Progress, ProgressCallback

__all__ = ["Prefix", "Progress", "ProgressCallback", "Tracker"]


@dataclass(frozen=True, slots=True)
class Prefix:
    """The finished prefix of the canonical order: where it ends, its first best tree, stats."""

    position: Position
    found: Found | None
    trees: int
    rollouts: int
    steps: int


class Tracker:
    """The finished prefix of a search, with its progress reports and checkpoints.

    ``resume`` starts from a checkpoint's prefix: its position, best tree,
    stats and seconds.
    """

    def __init__(
        self,
        problem: Problem,
        progress: ProgressCallback | None,
        writer: CheckpointWriter | None,
        resume: Checkpoint | None,
    ) -> None:
        self.problem = problem
        self.progress = progress
        self.writer = writer
        self.size = problem.size()
        start = resume if resume is not None else Checkpoint.start(problem.config)
        if resume is not None:
            _require_same_enumeration(problem, resume)
        self.prefix = Prefix(start.position, start.found, start.trees, start.rollouts, start.steps)
        # What a checkpoint records: the prefix up to the end of its last finished block.
        self.whole_blocks = self.prefix
        self.seconds_before = start.seconds
        self.started = time.perf_counter()

    def seconds(self) -> float:
        """Wall seconds of this run and of the runs before it (a resumed search)."""
        return self.seconds_before + time.perf_counter() - self.started

    def advance(self, prefix: Prefix) -> None:
        """The finished prefix is now ``prefix`` (one assignment: Ctrl-C cannot split it)."""
        self.prefix = prefix
        position = prefix.position
        blocks = self.problem.blocks
        if position.block == len(blocks) or position.code == blocks[position.block].n_codes:
            self.whole_blocks = prefix

    def add(self, unit_end: Position, result: UnitResult) -> None:
        """Append the unit that starts where the prefix ends."""
        p = self.prefix
        self.advance(
            Prefix(
                unit_end,
                merge(p.found, result.found),
                p.trees + result.trees,
                p.rollouts + result.rollouts,
                p.steps + result.steps,
            )
        )

    def tick(self, extra_trees: int = 0, extra_best: Found | None = None) -> None:
        """Report progress and write a checkpoint if one is due.

        ``extra_trees`` and ``extra_best`` count work past the prefix (done
        by other shards), for the report only. Raises KeyboardInterrupt if
        a Ctrl-C was swallowed since the last tick (:mod:`._ctrl_c`).
        """
        raise_if_pressed()
        if self.progress is not None:
            prefix = self.prefix
            best = merge(prefix.found, extra_best)
            self.progress(
                Progress(
                    prefix.trees + extra_trees,
                    self.size,
                    None if best is None else best.score,
                    self.seconds(),
                )
            )
        if self.writer is not None and self.writer.due():
            self.checkpoint()

    def checkpoint(self) -> None:
        """Write a checkpoint now (if checkpoints are on): the prefix of whole blocks.

        A block's last codes are searched again on resume, so that a
        resumed search starts each block as an uninterrupted one does (with
        fresh :meth:`Problem.new_block_state`) and rolls out the same trees.
        """
        if self.writer is None:
            return
        p = self.whole_blocks
        blocks = self.problem.blocks
        key = None
        if p.position.block < len(blocks):
            block = blocks[p.position.block]
            key = (block.shape.le, block.shape.gt, block.features)
        checkpoint = Checkpoint(
            self.problem.config, p.position, key, p.found,
            p.trees, p.rollouts, p.steps, self.seconds(),
        )  # fmt: skip
        self.writer.write(checkpoint)


def _require_same_enumeration(problem: Problem, checkpoint: Checkpoint) -> None:
    """SpecError unless the checkpoint's position and best tree name the same blocks here."""
    blocks = problem.blocks
    position = checkpoint.position
    if position.block < len(blocks):
        block = blocks[position.block]
        key = (block.shape.le, block.shape.gt, block.features)
        matches = checkpoint.block_key == key and 0 <= position.code <= block.n_codes
    else:
        matches = checkpoint.block_key is None and position == Position(len(blocks), 0)
    found = checkpoint.found
    if found is not None:
        matches = matches and (
            found.block < len(blocks) and len(found.codes) == 1 + blocks[found.block].shape.size
        )
    if not matches:
        raise SpecError(
            "resume: the checkpoint's position does not fit this version's enumeration "
            f"of the search space (block {position.block}, code {position.code})"
        )
