"""SIGTERM handled as Ctrl-C is, so that every command ends cleanly on either.

A SIGTERM (``kill``, ``timeout``, a job scheduler) is passed to whatever
handles SIGINT at that moment: a search then stops as on Ctrl-C, writing
its best tree and checkpoint, and the command exits with 143 instead of
130. Without this, SIGTERM killed the process on the spot: no result, no
checkpoint, and the worker processes' semaphores reported as leaked.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType

__all__ = ["EXIT_TERMINATED", "handling_sigterm", "interrupted_code"]

EXIT_TERMINATED = 143  # 128 + SIGTERM, as a shell reports a process that SIGTERM ended
_EXIT_INTERRUPTED = 130  # 128 + SIGINT

_terminated = False


def _on_sigterm(signum: int, frame: FrameType | None) -> None:
    global _terminated
    _terminated = True
    handler = signal.getsignal(signal.SIGINT)
    if callable(handler):
        # The search's own handler remembers the interruption as well as raising it.
        handler(signal.SIGINT, frame)
    else:
        raise KeyboardInterrupt


@contextmanager
def handling_sigterm() -> Iterator[None]:
    """Within the block (in the main thread), SIGTERM acts as SIGINT does."""
    global _terminated
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    _terminated = False
    previous = signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def interrupted_code() -> int:
    """143 if a SIGTERM interrupted the command, else 130 (Ctrl-C)."""
    return EXIT_TERMINATED if _terminated else _EXIT_INTERRUPTED
