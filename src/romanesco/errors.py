"""The exceptions romanesco raises.

Every error is a :class:`RomanescoError`; the subclasses say which boundary
refused the input. Messages name the parameter, what was expected and what
arrived, for example ``depth must be >= 0, got -1``.
"""

from __future__ import annotations

__all__ = ["ExportError", "RomanescoError", "SpecError", "TreeFormatError"]


class RomanescoError(Exception):
    """Root of every exception romanesco raises on purpose."""


class SpecError(RomanescoError, ValueError):
    """A specification string or argument is malformed or out of range.

    Raised for environment IDs, initial-state specs, grids, action sets and
    other user-supplied parameters. The command line turns it into exit code 2.
    """


class TreeFormatError(RomanescoError, ValueError):
    """A tree document is not valid ``romanesco.tree/1``.

    The message starts with the JSON path of the offending node, for example
    ``$.root.le.threshold: must be a finite number, got NaN``.
    """


class ExportError(RomanescoError, ValueError):
    """A tree cannot be exported faithfully, or an artifact cannot be read back.

    Raised when a target cannot represent the tree exactly (an action outside
    the fixed-point range, say) and when an export reader meets text outside
    the subset the exporters write. The message names the value and where it
    is, for example ``line 12: unsupported statement 'while'``.
    """
