"""The optional ``teacher`` extra: torch and stable-baselines3, imported only when needed."""

from __future__ import annotations

import importlib
from types import ModuleType

from romanesco.errors import RomanescoError

__all__ = ["MissingExtraError", "require"]


class MissingExtraError(RomanescoError, ImportError):
    """An optional dependency of romanesco is not installed; the message names the extra."""


def require(module: str) -> ModuleType:
    """Import ``module`` (``torch``, ``stable_baselines3``, ``cvxpy``) or name the extra to add."""
    try:
        return importlib.import_module(module)
    except ImportError as error:
        raise MissingExtraError(
            f"{module} is needed for teachers and is not installed ({error}); install the "
            "teacher extra: pip install -c constraints.txt 'romanesco[teacher]'"
        ) from None
