"""The search kernel: roll out one block of trees, skipping identical traces.

One call handles one shape with fixed split features, for a range of leaf
action assignments, and walks the threshold combinations of each in
canonical order (root split outermost, thresholds ascending). Written once
as plain Python and marked ``register_jitable``: compiled by numba with the
environment's compiled kernels for the built-in environments, run as written
for any other environment.

Trace-based pruning (Broccoli's rule, in the canonical ``<=`` form). While a
tree is rolled out, each split ``j`` records ``m[j]``, the smallest feature
value seen on its ``gt`` side, accumulated over every rollout made since its
threshold last changed (so over all threshold combinations of the splits
below it in the enumeration). Every threshold ``t'`` with
``t_j < t' < m[j]`` sends each of those observations to the same side as
``t_j`` did, so by induction over the steps each of those rollouts repeats
exactly; the enumeration jumps to the first threshold ``>= m[j]``. A split
whose ``gt`` side no observation reached (``m[j] = inf``: never reached, or
always satisfied) has no further threshold that changes anything. The
skipped trees tie with a tree rolled out before them in canonical order, so
the first best tree found is the same as the naive search's.

Redundant leaves. A split whose two children are leaves with the same action
acts everywhere as that leaf alone; the tree without the split has fewer
predicates, so it ranks above and comes before in canonical order. With
pruning on, such action assignments are skipped.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from numba import njit
from numba.extending import register_jitable

__all__ = ["better", "search_block", "search_block_compiled"]

# incumbent[] slots
HAVE_BEST, BEST_GOAL, BEST_SCORE = 0, 1, 2
# stats[] slots
TREES, ROLLOUTS, STEPS = 0, 1, 2


@register_jitable
def better(goal: bool, score: float, best_goal: bool, best_score: float) -> bool:
    """The total order's strict "better", before size and position: goal, then score.

    A NaN score is worse than any number.
    """
    if goal != best_goal:
        return goal
    if math.isnan(best_score):
        return not math.isnan(score)
    return score > best_score


@register_jitable
def _has_redundant_split(le: np.ndarray, gt: np.ndarray, leaf_actions: np.ndarray) -> bool:
    """Whether some split has two leaf children with the same action."""
    for j in range(le.shape[0]):
        if le[j] < 0 and gt[j] < 0 and leaf_actions[-le[j] - 1] == leaf_actions[-gt[j] - 1]:
            return True
    return False


def search_block(
    step_one: Callable[..., tuple[float, bool]],
    observe_one: Callable[..., None],
    start_one: Callable[..., tuple[float, bool]],
    params: Any,
    initial_states: np.ndarray,
    horizon: int,
    goal_env: bool,
    mean: bool,
    le: np.ndarray,
    gt: np.ndarray,
    features: np.ndarray,
    grid_values: np.ndarray,
    grid_sizes: np.ndarray,
    action_values: np.ndarray,
    code_start: int,
    code_stop: int,
    prune: bool,
    incumbent: np.ndarray,
    best_codes: np.ndarray,
    stats: np.ndarray,
    recorded: np.ndarray,
) -> bool:
    """Search the trees of one block; update the incumbent in place.

    Leaf action assignments are the integers ``code_start .. code_stop - 1``
    in base ``len(action_values)``, leaf 0 the most significant digit.
    ``incumbent`` holds ``(have_best, best_goal, best_score)``; on
    improvement ``best_codes`` gets ``(code, threshold index per split)``.
    ``stats`` accumulates trees rolled out, rollouts and environment steps.
    If ``recorded`` has rows, row ``n`` receives ``(goal, score)`` of the
    ``n``-th tree rolled out (the tests of the pruning rules read them).
    Returns whether the incumbent improved.
    """
    k = le.shape[0]
    n_leaves = k + 1
    n_actions = action_values.shape[0]
    n_initial = initial_states.shape[0]
    state = np.empty(initial_states.shape[1])
    following = np.empty(initial_states.shape[1])
    obs = np.empty(grid_values.shape[0])
    leaf_actions = np.empty(n_leaves)
    index = np.zeros(k, dtype=np.int64)
    seen = np.empty(k)
    thresholds = np.empty(k)
    improved = False
    for code in range(code_start, code_stop):
        rest = code
        for leaf in range(n_leaves - 1, -1, -1):
            leaf_actions[leaf] = action_values[rest % n_actions]
            rest //= n_actions
        if prune and _has_redundant_split(le, gt, leaf_actions):
            continue
        for j in range(k):
            index[j] = 0
            seen[j] = np.inf
        while True:
            for j in range(k):
                thresholds[j] = grid_values[features[j], index[j]]
            total = 0.0
            worst = np.inf
            all_goal = True
            for i in range(n_initial):
                state[:] = initial_states[i]
                ret, done = start_one(state, params)
                steps = 0
                while not done and steps < horizon:
                    observe_one(state, params, obs)
                    node = 0 if k > 0 else -1
                    while node >= 0:
                        value = obs[features[node]]
                        if value <= thresholds[node]:
                            node = le[node]
                        else:
                            if value < seen[node]:
                                seen[node] = value
                            node = gt[node]
                    reward, done = step_one(state, leaf_actions[-node - 1], params, following)
                    ret += reward
                    state, following = following, state
                    steps += 1
                stats[STEPS] += steps
                if not done:
                    all_goal = False
                total += ret
                if not math.isnan(worst) and (math.isnan(ret) or ret < worst):
                    worst = ret
            score = total / n_initial if mean else worst
            goal = all_goal and goal_env
            if recorded.shape[0] > 0:
                recorded[stats[TREES], 0] = 1.0 if goal else 0.0
                recorded[stats[TREES], 1] = score
            stats[ROLLOUTS] += n_initial
            stats[TREES] += 1
            if incumbent[HAVE_BEST] == 0.0 or better(
                goal, score, incumbent[BEST_GOAL] != 0.0, incumbent[BEST_SCORE]
            ):
                incumbent[HAVE_BEST] = 1.0
                incumbent[BEST_GOAL] = 1.0 if goal else 0.0
                incumbent[BEST_SCORE] = score
                best_codes[0] = code
                for j in range(k):
                    best_codes[1 + j] = index[j]
                improved = True
            # Advance the threshold odometer, innermost split first.
            j = k - 1
            while j >= 0:
                size = grid_sizes[features[j]]
                if not prune:
                    step_to = index[j] + 1
                elif seen[j] == np.inf:
                    step_to = size
                else:
                    step_to = max(
                        index[j] + 1,
                        np.searchsorted(grid_values[features[j], :size], seen[j]),
                    )
                seen[j] = np.inf
                if step_to < size:
                    index[j] = step_to
                    break
                index[j] = 0
                j -= 1
            if j < 0:
                break
    return improved


# Not cached on disk, like the batch drivers in romanesco.envs._kernel: the
# cache index of a function taking compiled kernels as arguments breaks once
# it holds the kernels of an environment not loaded in the process.
search_block_compiled = njit(search_block)
