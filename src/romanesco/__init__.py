"""romanesco: provably optimal decision-tree policies for continuous control.

The package finds optimal decision trees with the Broccoli search, and
exports them as code that is proved to compute exactly the tree's function.
Importing it registers the gymnasium versions of the environments gymnasium
does not have (``romanesco/CartPoleContinuous-v1``, ``romanesco/broccoli-*-v0``),
once gymnasium is imported. Importing it loads nothing heavy: the search,
its compiled kernels and the rest come with their first use.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from romanesco._after_import import after_import
from romanesco.errors import RomanescoError, SpecError, TreeFormatError

if TYPE_CHECKING:
    from romanesco._version import __version__
    from romanesco.discretise import SynthesisOptions, synthesise
    from romanesco.policy import TreePolicy
    from romanesco.search import Result

__all__ = [
    "Result",
    "RomanescoError",
    "SpecError",
    "SynthesisOptions",
    "TreeFormatError",
    "TreePolicy",
    "__version__",
    "synthesise",
]

# Names imported on first use: attribute -> the module that defines it.
_LAZY = {
    "__version__": "romanesco._version",  # importlib.metadata is slow to import
    "synthesise": "romanesco.discretise",
    "SynthesisOptions": "romanesco.discretise",
    "Result": "romanesco.search",
    # Its users come from the RL stack; others need not pay for it.
    "TreePolicy": "romanesco.policy",
}
_SUBPACKAGES = ("discretise", "distil", "envs", "experiments", "exporters", "search", "teacher",
                "tree", "verify")  # fmt: skip


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
    elif name in _SUBPACKAGES:
        value = importlib.import_module(f"romanesco.{name}")
    else:
        raise AttributeError(f"module 'romanesco' has no attribute {name!r}")
    globals()[name] = value
    return value


def _register_gymnasium() -> None:
    # The module registers the IDs when it is imported (if gymnasium was first imported
    # by that very module, it is imported already, and registers at its end).
    importlib.import_module("romanesco.envs._gym_register")


after_import("gymnasium", _register_gymnasium)
