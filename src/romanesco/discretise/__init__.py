"""Action discretisers: the ways to choose the actions a search may put in the leaves.

A spec names a discretiser with optional parameters, ``name`` or
``name:key=value,...``; the static kinds also take the positional forms
``uniform:5``, ``geo-progression:9`` and ``list:-1,0,1``. ``cheap-trees`` is
the paper's Algorithm 1: it runs searches to choose the actions.

Examples
--------
>>> from romanesco.envs import make
>>> resolve_discretiser("geo-progression:5").action_set(make("broccoli/mcc").spec).values
(-1.0, -0.5, 0.0, 0.5, 1.0)
"""

from romanesco.discretise._api import synthesise
from romanesco.discretise._cheap_trees import CheapTrees
from romanesco.discretise._registry import (
    DISCRETISERS,
    StaticDiscretiser,
    geo_progression_actions,
    geo_recession_actions,
    parse_parameters,
    resolve_discretiser,
)

__all__ = [
    "DISCRETISERS",
    "CheapTrees",
    "StaticDiscretiser",
    "geo_progression_actions",
    "geo_recession_actions",
    "parse_parameters",
    "resolve_discretiser",
    "synthesise",
]
