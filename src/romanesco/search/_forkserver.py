"""What the fork server of the worker processes loads once, so that no worker pays it.

romanesco with the search. A worker forked from the server then only loads
its environment's kernels from the disk cache (:mod:`romanesco._compiled`):
their ahead-of-time extensions, which need no numba. With those turned off
(``ROMANESCO_AOT=0``) the server also sets up numba's compiler, by
compiling one trivial function (its target context, LLVM and their
imports: seconds on a busy machine), so that the workers skip that too.
The server forks from no thread but its own, so the fork is safe.
"""

import romanesco.search._parallel  # noqa: F401  (what every worker runs)
from romanesco import _compiled

if not _compiled.aot_enabled():
    from numba import njit

    @njit
    def _ready() -> int:
        return 0

    _ready()
