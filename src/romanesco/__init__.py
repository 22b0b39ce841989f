"""romanesco: provably optimal decision-tree policies for continuous control.

The package finds optimal decision trees with the Broccoli search, and
exports them as code that is proved to compute exactly the tree's function.
Importing it registers the gymnasium versions of the environments gymnasium
does not have (``romanesco/CartPoleContinuous-v1``, ``romanesco/broccoli-*-v0``).
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("romanesco")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0+unknown"

from romanesco.discretise import synthesise
from romanesco.envs import register_gymnasium
from romanesco.errors import RomanescoError, SpecError, TreeFormatError
from romanesco.search import Result

register_gymnasium()

__all__ = [
    "Result",
    "RomanescoError",
    "SpecError",
    "TreeFormatError",
    "TreePolicy",
    "__version__",
    "synthesise",
]


def __getattr__(name: str) -> object:
    # TreePolicy is loaded on first use: its users come from the RL stack, others need not pay.
    if name == "TreePolicy":
        from romanesco.policy import TreePolicy

        return TreePolicy
    raise AttributeError(f"module 'romanesco' has no attribute {name!r}")
