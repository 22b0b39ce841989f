"""The search's pruning rules by name, and the hooks that switch them, for their verifiers.

Every pruning rule must be proved equal to the naive search
(``romanesco verify search``, :mod:`romanesco.verify.search_checks`). The
verifier names the rules by these bit flags (``rules=`` of a search) and
drives the lazy search with a chosen set of its own rules.

Examples
--------
>>> from romanesco.search import rules
>>> rules.ALL_RULES == rules.TRACE_JUMPS | rules.REDUNDANT_LEAVES | rules.RETURN_BOUNDS | (
...     rules.UNVISITED_LEAVES | rules.SHARED_PREFIXES)
True
"""

from romanesco.search._lazy import ALL_RULES as LAZY_ALL_RULES
from romanesco.search._lazy import BOUNDS as LAZY_BOUNDS
from romanesco.search._lazy import LazyProblem, lazy_rules
from romanesco.search._lazy import search as search_lazy
from romanesco.search._rules import (
    ALL_RULES,
    REDUNDANT_LEAVES,
    RETURN_BOUNDS,
    SHARED_PREFIXES,
    TRACE_JUMPS,
    UNVISITED_LEAVES,
)

__all__ = [
    "ALL_RULES",
    "LAZY_ALL_RULES",
    "LAZY_BOUNDS",
    "REDUNDANT_LEAVES",
    "RETURN_BOUNDS",
    "SHARED_PREFIXES",
    "TRACE_JUMPS",
    "UNVISITED_LEAVES",
    "LazyProblem",
    "lazy_rules",
    "search_lazy",
]
