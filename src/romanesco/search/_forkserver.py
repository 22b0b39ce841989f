"""What the fork server of the worker processes loads once, so that no worker pays it.

romanesco with the search, and numba's compiler set up by compiling one
trivial function (its target context, LLVM and their imports: seconds on a
busy machine). A worker forked from the server then only loads its
environment's kernels from the disk cache (:mod:`romanesco._compiled`).
The server forks from no thread but its own, so the fork is safe.
"""

from numba import njit

import romanesco.search._parallel  # noqa: F401  (what every worker runs)


@njit
def _ready() -> int:
    return 0


_ready()
