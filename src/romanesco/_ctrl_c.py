"""Ctrl-C during a search, never lost.

Python raises :class:`KeyboardInterrupt` wherever the main thread happens
to be when SIGINT arrives. Some places swallow it: numba compiles through
llvmlite's ctypes callbacks, and an exception raised in a ctypes callback
is printed and dropped ("Exception ignored on calling ctypes callback
function"), so a Ctrl-C during a kernel's compilation would be lost and
the search would run to its end. Within :func:`catching_ctrl_c` a SIGINT
still raises :class:`KeyboardInterrupt` at once, and is also remembered:
:func:`raise_if_pressed`, which the search loops call between chunks of
work (:meth:`romanesco.search._tracker.Tracker.tick`), raises it again if
it was swallowed; the "Exception ignored" report Python prints for such
a swallowed :class:`KeyboardInterrupt` (an unraisable exception) is not
printed, since it is not lost. Within :func:`deferring_ctrl_c` a SIGINT is only
remembered, for code that must not be cut short (starting processes).

The command line runs every command within :func:`catching_ctrl_c` (a
nested one changes nothing), so a Ctrl-C swallowed while a command loads
its kernels, before any search loop runs, is remembered too: ``synth``
asks :func:`raise_if_pressed` once its kernels are loaded and again
before it writes anything, and every command that returns after a
swallowed Ctrl-C exits 130 all the same.
"""

from __future__ import annotations

import signal
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType

__all__ = ["catching_ctrl_c", "deferring_ctrl_c", "raise_if_pressed"]

# Whether a SIGINT arrived within the innermost catching_ctrl_c (signals are per process).
_pressed = False
# Whether a SIGINT is only to be remembered now (deferring_ctrl_c).
_deferred = False


def _handle(signum: int, frame: FrameType | None) -> None:
    global _pressed
    _pressed = True
    if not _deferred:
        raise KeyboardInterrupt


@contextmanager
def catching_ctrl_c() -> Iterator[None]:
    """Remember a SIGINT while the block runs (in the main thread, under Python's default handler).

    Elsewhere (another thread, or a program with a SIGINT handler of its
    own) it changes nothing.
    """
    global _pressed
    if (
        threading.current_thread() is not threading.main_thread()
        or signal.getsignal(signal.SIGINT) is not signal.default_int_handler
    ):
        yield
        return
    _pressed = False
    signal.signal(signal.SIGINT, _handle)
    before = sys.unraisablehook

    def _report(unraisable: sys.UnraisableHookArgs) -> None:
        # A KeyboardInterrupt swallowed in a callback is remembered in _pressed, not lost.
        if not isinstance(unraisable.exc_value, KeyboardInterrupt):
            before(unraisable)

    sys.unraisablehook = _report
    try:
        yield
    finally:
        sys.unraisablehook = before
        signal.signal(signal.SIGINT, signal.default_int_handler)
        _pressed = False


def raise_if_pressed() -> None:
    """Raise :class:`KeyboardInterrupt` if a SIGINT arrived (and was swallowed) since the start."""
    if _pressed:
        raise KeyboardInterrupt


@contextmanager
def deferring_ctrl_c() -> Iterator[None]:
    """Only remember a SIGINT while the block runs; raise it at the block's end.

    Within :func:`catching_ctrl_c` only: elsewhere SIGINT is not ours to defer.
    """
    global _deferred
    before = _deferred
    _deferred = True
    try:
        yield
    finally:
        _deferred = before
    raise_if_pressed()
