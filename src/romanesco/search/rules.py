"""The search's pruning rules by name, and the hooks that switch them, for their verifiers.

Every pruning rule must be proved equal to the naive search
(``romanesco verify search``, :mod:`romanesco.verify.search_checks`). The
verifier names the rules by these bit flags (``rules=`` of a search) and
runs the lazy search (whose rules come from the same config bits) directly.

Examples
--------
>>> from romanesco.search import rules
>>> rules.ALL_RULES == rules.TRACE_JUMPS | rules.REDUNDANT_LEAVES | rules.RETURN_BOUNDS | (
...     rules.UNVISITED_LEAVES | rules.SHARED_PREFIXES | rules.LATER_TIES | rules.BEST_POSSIBLE)
True
"""

from romanesco.search._lazy import LazyProblem
from romanesco.search._lazy import search as lazy_search
from romanesco.search._rules import (
    ALL_RULES,
    BEST_POSSIBLE,
    LATER_TIES,
    REDUNDANT_LEAVES,
    RETURN_BOUNDS,
    SHARED_PREFIXES,
    TRACE_JUMPS,
    UNVISITED_LEAVES,
)

__all__ = [
    "ALL_RULES",
    "BEST_POSSIBLE",
    "LATER_TIES",
    "REDUNDANT_LEAVES",
    "RETURN_BOUNDS",
    "SHARED_PREFIXES",
    "TRACE_JUMPS",
    "UNVISITED_LEAVES",
    "LazyProblem",
    "lazy_search",
]
