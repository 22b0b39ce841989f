"""Action discretisers: the ways to choose the actions a search may put in the leaves.

A spec names a discretiser with optional parameters, ``name`` or
``name:key=value,...``; the static kinds also take the positional forms
``uniform:5``, ``geo-progression:9`` and ``list:-1,0,1``. ``cheap-trees`` is
the paper's Algorithm 1: it runs searches to choose the actions. ``td3``
(the paper's teacher method) and ``critic`` (the k actions a teacher's
critic values most) learn from a TD3 teacher (the ``teacher`` extra).

Examples
--------
>>> from romanesco.envs import make
>>> resolve_discretiser("geo-progression:5").action_set(make("broccoli/mcc").spec).values
(-1.0, -0.5, 0.0, 0.5, 1.0)
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from romanesco._lazy_names import lazy_names

if TYPE_CHECKING:
    from romanesco.discretise._api import (
        STRATEGIES,
        Synthesis,
        SynthesisOptions,
        plan,
        synthesise,
    )
    from romanesco.discretise._cheap_trees import (
        CheapTrees,
    )
    from romanesco.discretise._critic import (
        CriticActions,
        FacilityChoice,
        facility_location,
    )
    from romanesco.discretise._registry import (
        DISCRETISERS,
        Discretiser,
        SearchingDiscretiser,
        StaticDiscretiser,
        actions_for,
        resolve_discretiser,
    )
    from romanesco.discretise._td3 import (
        TD3Sets,
        dedupe,
        draw_representative_sets,
    )
    from romanesco.search import geo_progression_actions, geo_recession_actions, parse_parameters

__all__ = [
    "DISCRETISERS",
    "STRATEGIES",
    "CheapTrees",
    "CriticActions",
    "Discretiser",
    "FacilityChoice",
    "SearchingDiscretiser",
    "StaticDiscretiser",
    "Synthesis",
    "SynthesisOptions",
    "TD3Sets",
    "actions_for",
    "dedupe",
    "draw_representative_sets",
    "facility_location",
    "geo_progression_actions",
    "geo_recession_actions",
    "parse_parameters",
    "plan",
    "resolve_discretiser",
    "synthesise",
]

# Each name's module, imported when the name is first asked for: a static action set
# needs none of the searching discretisers (romanesco._lazy_names).
_WHERE = {
    "STRATEGIES": "_api",
    "Synthesis": "_api",
    "SynthesisOptions": "_api",
    "plan": "_api",
    "synthesise": "_api",
    "CheapTrees": "_cheap_trees",
    "CriticActions": "_critic",
    "FacilityChoice": "_critic",
    "facility_location": "_critic",
    "DISCRETISERS": "_registry",
    "Discretiser": "_registry",
    "SearchingDiscretiser": "_registry",
    "StaticDiscretiser": "_registry",
    "actions_for": "_registry",
    "resolve_discretiser": "_registry",
    "TD3Sets": "_td3",
    "dedupe": "_td3",
    "draw_representative_sets": "_td3",
    "geo_progression_actions": "romanesco.search",
    "geo_recession_actions": "romanesco.search",
    "parse_parameters": "romanesco.search",
}
__getattr__, __dir__ = lazy_names(__name__, globals(), _WHERE)
