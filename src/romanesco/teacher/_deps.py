"""The optional ``teacher`` extra: torch and stable-baselines3, imported only when needed."""

from __future__ import annotations

import importlib
from collections.abc import Iterator
from contextlib import contextmanager
from types import ModuleType

from romanesco.errors import MissingExtraError

__all__ = ["MissingExtraError", "one_torch_thread", "require"]


def require(module: str) -> ModuleType:
    """Import ``module`` (``torch``, ``stable_baselines3``, ``cvxpy``) or name the extra to add."""
    try:
        return importlib.import_module(module)
    except ImportError as error:
        raise MissingExtraError(
            f"{module} is needed for teachers and is not installed ({error}); install the "
            "teacher extra: pip install -c constraints.txt 'romanesco[teacher]'"
        ) from None


@contextmanager
def one_torch_thread() -> Iterator[None]:
    """Run torch on one thread inside the block, then restore the thread count.

    The teachers' networks are small: extra threads gain little, and on a
    shared machine their spin-waiting made a 300-step training ~10x slower.
    One thread also gives the same arithmetic whatever the machine's cores.
    """
    torch = require("torch")
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(threads)
