"""The Broccoli search for optimal decision-tree policies.

Its front door is :func:`romanesco.synthesise`; here are its parts.

Examples
--------
>>> from romanesco.search import resolve_config, search_pruned
>>> env, config = resolve_config("broccoli/mcc", depth=1, actions="uniform:2",
...                             grid="count:3", initial_states="list:-0.5,0")
>>> result = search_pruned(env, config)
>>> result.goal, result.proven_optimal
(True, True)
"""

from romanesco.search._actions import (
    ACTION_SPECS,
    ActionSet,
    geo_progression_actions,
    geo_recession_actions,
    parse_parameters,
)
from romanesco.search._api import resolve_config
from romanesco.search._checkpoint import CHECKPOINT_NAME, Checkpoint, CheckpointWriter
from romanesco.search._ctrl_c import catching_ctrl_c, raise_if_pressed
from romanesco.search._grid import PredicateGrid
from romanesco.search._kernel import better
from romanesco.search._parallel import AUTO_MIN_TREES, EXECUTORS, ShardPool
from romanesco.search._result import RESULT_FORMAT, Result, SearchConfig, SearchStats
from romanesco.search._rollout import Evaluation, aggregate, evaluate
from romanesco.search._search import (
    STRATEGIES,
    Progress,
    ProgressCallback,
    SearchInterrupted,
    search_naive,
    search_pruned,
    uses_lazy,
)
from romanesco.search._space import SearchSpace, Shape, shapes

__all__ = [
    "ACTION_SPECS",
    "AUTO_MIN_TREES",
    "CHECKPOINT_NAME",
    "EXECUTORS",
    "RESULT_FORMAT",
    "STRATEGIES",
    "ActionSet",
    "Checkpoint",
    "CheckpointWriter",
    "Evaluation",
    "PredicateGrid",
    "Progress",
    "ProgressCallback",
    "Result",
    "SearchConfig",
    "SearchInterrupted",
    "SearchSpace",
    "SearchStats",
    "Shape",
    "ShardPool",
    "aggregate",
    "better",
    "catching_ctrl_c",
    "evaluate",
    "geo_progression_actions",
    "geo_recession_actions",
    "parse_parameters",
    "raise_if_pressed",
    "resolve_config",
    "search_naive",
    "search_pruned",
    "shapes",
    "uses_lazy",
]
