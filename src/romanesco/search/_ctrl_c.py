"""Ctrl-C during a search, never lost: :mod:`romanesco._ctrl_c`, named where the search uses it.

It lives in the root package so that the command line can enter it
around a whole command without importing the search.
"""

from romanesco._ctrl_c import catching_ctrl_c, deferring_ctrl_c, raise_if_pressed

__all__ = ["catching_ctrl_c", "deferring_ctrl_c", "raise_if_pressed"]
