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

Return bounds (new). ``bound`` holds ``(have, goal, score)``, the result of
some tree (from this process or another, possibly later in canonical
order); the kernel compares against the better of it and its own
incumbent. A tree may only be abandoned when its result is provably
*strictly* worse than that bound in the total order (goal first, then the
score, NaN worst), so a tree that ties it is rolled out to the end and the
first-best tie-breaking is untouched; an abandoned tree cannot be the
answer, whose result is at least the bound. ``reward_bounds`` holds
``(R, T)``, the environment's declared upper bounds on the reward of a step
that does not terminate and of one that does, maximised over the action
set (so every tree of the block shares them). With the worst-case
aggregation the tree's score is at most each rollout's return, with the
mean only its goal flag is bounded by each rollout. For a rollout with
return ``ret`` and ``m >= 1`` steps left, float addition is monotone in each
argument, so

- if ``R <= 0``: a rollout that never terminates ends with at most ``ret``,
  one that terminates with at most ``fl(ret + T)`` (dropping the
  non-positive rewards before the last only raises the rounded sum);
- if ``R > 0``: with ``G_0 = ret``, ``G_j = fl(G_{j-1} + R)`` (increasing),
  at most ``G_m`` or ``fl(G_{m-1} + T)``, bounded above in closed form with
  a relative slack of ``2^-50`` per step (:func:`_sum_bound`); an infinite
  ``ret`` is not bounded.

A NaN reward makes the return NaN for good, the worst score. The tree's
result is then at most ``(goal still possible, ub_term)`` or
``(False, ub_nonterm)``; when the bound beats both, the rest of the tree is
skipped (its remaining rollouts included). After a rollout ends, its exact
return and goal flag bound the tree the same way. Trace jumps stay exact:
the jump over the thresholds of split ``j`` is justified by the
observations the rolled-out trees made, and a skipped tree repeats, step
for step, the observed prefix of a rolled-out tree with the same leaf
actions; where that tree was abandoned, the skipped one reaches the same
step with the same return and steps left, and the bound only ever rises,
so it is abandoned by the same argument.

Unvisited leaves (new). Within a block the trees differ in their action code
(the more significant part of the canonical order) and their thresholds.
The memo keeps, per threshold combination ``T``, the code ``c0`` of the last
tree rolled out at ``T``, the set of leaves its rollouts visited (as far as
they were made) and the smallest ``gt``-side observation of each split. A
later tree ``(c, T)`` whose code agrees with ``c0`` at every visited leaf
acts like ``(c0, T)`` at every step, by induction over the steps of each
rollout: same observation, same path, a visited leaf, the same action, so the
same next state, reward and return. Its rollouts therefore repeat those of
``(c0, T)``: it ties ``(c0, T)``, which comes before it in canonical order and
was compared with the incumbent, or, where ``(c0, T)`` was abandoned, it
reaches the same point with the same return, steps left and goal flags (the
reward bounds are maximised over the whole action set, so they do not
depend on the code), and the bound only rose since. It is skipped, and the
stored observations stand in for its own in the trace-jump bookkeeping, so
the threshold walk is exactly the one rolling it out would give. The
memo lives as long as the block (:func:`new_memo`), not one kernel call, so
how the driver cuts the codes into calls does not change what is skipped.

Shared prefixes (new; no tree is skipped, only environment steps). Per
initial state the cache keeps every step of the last rollout made from it:
the state and return before the step, its observation and its action (as an
index into the action set, so that ``-0.0`` and ``0.0`` never pass as one). A new
rollout first walks its own tree over the stored observations; while it
picks the stored action, the environment (deterministic) would produce the
stored next state and reward, so the stored values are exactly what
stepping gives, the same additions included. At the first step where the
actions differ it continues live from the stored state and return (and the
stored steps are overwritten from there). A rollout that repeats a whole
stored rollout that ended (terminated or reached the horizon) takes its
return and goal flag. The replayed walk records the observations at each
split and the leaves visited exactly as a live rollout would, so the other
rules see the same trace; return-bound checks are only made on live steps,
which may abandon a tree later than possible but never wrongly. Like the
memo the cache lives as long as the block.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np
from numba import njit
from numba.extending import register_jitable

__all__ = [
    "ALL_RULES",
    "better",
    "new_memo",
    "reward_bounds",
    "rules_enabled",
    "search_block",
    "search_block_compiled",
]

# incumbent[] slots
HAVE_BEST, BEST_GOAL, BEST_SCORE = 0, 1, 2
# stats[] slots
TREES, ROLLOUTS, STEPS = 0, 1, 2
# An optional fourth stats[] slot counts the trees the unvisited-leaves memo skipped.
MEMO_HITS = 3
# rules bits: which pruning rules a pruned search applies.
TRACE_JUMPS, REDUNDANT_LEAVES, RETURN_BOUNDS, UNVISITED_LEAVES = 1, 2, 4, 8
SHARED_PREFIXES = 16
ALL_RULES = TRACE_JUMPS | REDUNDANT_LEAVES | RETURN_BOUNDS | UNVISITED_LEAVES | SHARED_PREFIXES
# The shared-prefix cache holds every step of one rollout per initial state;
# above this many floats a call goes without it.
PREFIX_LIMIT = 1 << 22
# cache_values[i, slot, s] and cache_meta[i, slot] slots.
RET, ACT = 0, 1
LENGTH, ENDED, DONE = 0, 1, 2
# The unvisited-leaves memo holds one entry per threshold combination of a
# block; blocks with more combinations than this go without it.
MEMO_LIMIT = 1 << 20
#: The rules :func:`romanesco.search.search_pruned` passes to the kernel
#: (all of them; :func:`rules_enabled` changes it for checks of single rules).
RULES = ALL_RULES
# recorded[n, 0] of a tree abandoned by the return bound.
ABANDONED = -1.0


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


@register_jitable
def _nonterm_term_bounds(
    ret: float, left: int, r_step: float, r_term: float
) -> tuple[float, float]:
    """Bounds on the final return with ``left >= 1`` steps to go: (not terminating, terminating)."""
    if r_step <= 0.0:
        return ret, ret + r_term
    if not math.isfinite(ret):
        return np.inf, np.inf
    before = _sum_bound(ret, left - 1, r_step)
    if r_term == -np.inf:
        return _sum_bound(ret, left, r_step), -np.inf
    return (
        _sum_bound(ret, left, r_step),
        before + r_term + (abs(before) + abs(ret) + abs(r_term)) * _SLACK,
    )


# 2^-50: eight times the unit roundoff, room for the roundings of the bounds themselves.
_SLACK = 2.0**-50


@register_jitable
def _sum_bound(ret: float, n: int, r_step: float) -> float:
    """An upper bound on ``G_n``: ``ret`` with ``r_step > 0`` added ``n`` times, each rounded.

    Each addition rounds up by at most ``2^-53`` of ``|G_j + R| <= |ret| + n R``
    (``G`` increases from ``ret``), so ``G_n <= ret + n R + n 2^-53 (|ret| + n R)``
    up to second-order terms; ``2^-50`` covers those and the roundings of this
    expression.
    """
    if n == 0:
        return ret
    return ret + n * r_step + n * (abs(ret) + n * r_step) * _SLACK


@register_jitable
def _beats_both(
    b_goal: bool, b_score: float, goal_possible: bool, ub_term: float, ub_nonterm: float
) -> bool:
    """Whether the bound is strictly better than both outcomes a rollout can still reach."""
    return better(b_goal, b_score, goal_possible, ub_term) and better(
        b_goal, b_score, False, ub_nonterm
    )


@register_jitable
def _agrees(other: int, mask: int, digits: np.ndarray, n_actions: int) -> bool:
    """Whether action code ``other`` has the digits ``digits`` at every leaf in ``mask``."""
    rest = other
    for leaf in range(digits.shape[0] - 1, -1, -1):
        if (mask >> leaf) & 1 and rest % n_actions != digits[leaf]:
            return False
        rest //= n_actions
    return True


@register_jitable
def _advance(
    index: np.ndarray,
    seen: np.ndarray,
    features: np.ndarray,
    grid_values: np.ndarray,
    grid_sizes: np.ndarray,
    jumps: bool,
) -> bool:
    """Advance the threshold odometer, innermost split first; False once it wraps around."""
    j = index.shape[0] - 1
    while j >= 0:
        size = grid_sizes[features[j]]
        if not jumps:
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
            return True
        index[j] = 0
        j -= 1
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
    bound: np.ndarray,
    reward_bounds: np.ndarray,
    rules: int,
    memo_code: np.ndarray,
    memo_mask: np.ndarray,
    memo_seen: np.ndarray,
    cache_state: np.ndarray,
    cache_obs: np.ndarray,
    cache_values: np.ndarray,
    cache_meta: np.ndarray,
) -> bool:
    """Search the trees of one block; update the incumbent in place.

    Leaf action assignments are the integers ``code_start .. code_stop - 1``
    in base ``len(action_values)``, leaf 0 the most significant digit.
    ``incumbent`` holds ``(have_best, best_goal, best_score)``; on
    improvement ``best_codes`` gets ``(code, threshold index per split)``.
    ``stats`` accumulates trees rolled out (abandoned ones included),
    rollouts started and environment steps, and if it has a fourth slot the
    trees the unvisited-leaves memo skipped. If ``recorded`` has rows, row
    ``n`` receives ``(goal, score)`` of the ``n``-th tree rolled out, or
    ``(ABANDONED, nan)`` for a tree the return bound abandoned (the tests of
    the pruning rules read them). ``bound`` is ``(have, goal, score)`` of a
    result some tree achieves (it may be ``incumbent`` itself);
    ``reward_bounds`` the declared ``(R, T)`` of the module docstring
    (``inf`` for none). With ``prune``, ``rules`` selects the rules applied
    (bits ``TRACE_JUMPS``, ``REDUNDANT_LEAVES``, ``RETURN_BOUNDS``,
    ``UNVISITED_LEAVES``). ``memo_code``, ``memo_mask``, ``memo_seen`` are
    the unvisited-leaves memo of the block's shape and features, from
    :func:`new_memo`, carried over from call to call over the block's codes
    (in ascending order) so that the trees skipped do not depend on how
    the codes are cut into calls; empty arrays turn the rule off. The
    ``cache_*`` arrays, also from :func:`new_memo`, are the shared-prefix
    cache, kept the same way.
    Returns whether the incumbent improved.
    """
    k = le.shape[0]
    n_leaves = k + 1
    n_actions = action_values.shape[0]
    n_initial = initial_states.shape[0]
    jumps = prune and (rules & TRACE_JUMPS) != 0
    redundant = prune and (rules & REDUNDANT_LEAVES) != 0
    bounded = prune and (rules & RETURN_BOUNDS) != 0
    combos = 1
    for j in range(k):
        combos *= grid_sizes[features[j]]
    memo_on = (
        prune and (rules & UNVISITED_LEAVES) != 0 and memo_code.shape[0] == combos and n_leaves < 63
    )
    stride = np.ones(k, dtype=np.int64)
    for j in range(k - 2, -1, -1):
        stride[j] = stride[j + 1] * grid_sizes[features[j + 1]]
    digits = np.zeros(n_leaves, dtype=np.int64)
    r_step = reward_bounds[0]
    r_term = reward_bounds[1]
    # Mid-rollout checks need a finite reward bound and the worst-case aggregation.
    mid_checks = bounded and not mean and r_step < np.inf and r_term < np.inf
    # The bound in force: the better of ``bound`` and the incumbent.
    b_have = False
    b_goal = False
    b_score = np.nan
    if bounded and bound[HAVE_BEST] != 0.0:
        b_have, b_goal, b_score = True, bound[BEST_GOAL] != 0.0, bound[BEST_SCORE]
    if (
        bounded
        and incumbent[HAVE_BEST] != 0.0
        and (
            not b_have
            or better(incumbent[BEST_GOAL] != 0.0, incumbent[BEST_SCORE], b_goal, b_score)
        )
    ):
        b_have, b_goal, b_score = True, incumbent[BEST_GOAL] != 0.0, incumbent[BEST_SCORE]
    n_state = initial_states.shape[1]
    n_obs = grid_values.shape[0]
    prefix_on = (
        prune
        and (rules & SHARED_PREFIXES) != 0
        and cache_state.shape[0] == n_initial
        and cache_state.shape[1] == horizon + 1
    )
    state = np.empty(n_state)
    following = np.empty(n_state)
    obs = np.empty(n_obs)
    leaf_actions = np.empty(n_leaves)
    index = np.zeros(k, dtype=np.int64)
    seen = np.empty(k)
    tree_seen = np.empty(k)
    thresholds = np.empty(k)
    improved = False
    for code in range(code_start, code_stop):
        rest = code
        for leaf in range(n_leaves - 1, -1, -1):
            digits[leaf] = rest % n_actions
            leaf_actions[leaf] = action_values[digits[leaf]]
            rest //= n_actions
        if redundant and _has_redundant_split(le, gt, leaf_actions):
            continue
        for j in range(k):
            index[j] = 0
            seen[j] = np.inf
        while True:
            flat = 0
            for j in range(k):
                thresholds[j] = grid_values[features[j], index[j]]
                tree_seen[j] = np.inf
                flat += index[j] * stride[j]
            if (
                memo_on
                and memo_code[flat] >= 0
                and _agrees(memo_code[flat], memo_mask[flat], digits, n_actions)
            ):
                # Same trace as the earlier tree stored here: take its observations.
                if stats.shape[0] > MEMO_HITS:
                    stats[MEMO_HITS] += 1
                for j in range(k):
                    if memo_seen[flat, j] < seen[j]:
                        seen[j] = memo_seen[flat, j]
                if _advance(index, seen, features, grid_values, grid_sizes, jumps):
                    continue
                break
            visited = 0
            total = 0.0
            worst = np.inf
            all_goal = True
            abandoned = False
            # Only a bound that some outcome could fail to reach prunes mid-rollout.
            checking = mid_checks and b_have
            for i in range(n_initial):
                goal_possible = all_goal and goal_env
                steps = 0
                live = 0
                if prefix_on:
                    if cache_meta[i, LENGTH] < 0:
                        cache_state[i, 0, :] = initial_states[i]
                        start, over = start_one(cache_state[i, 0], params)
                        cache_values[i, RET, 0] = start
                        cache_meta[i, LENGTH] = 0
                        cache_meta[i, ENDED] = 1 if over else 0
                        cache_meta[i, DONE] = 1 if over else 0
                    # Replay the stored rollout while this tree acts as it did.
                    length = cache_meta[i, LENGTH]
                    while steps < length:
                        node = 0 if k > 0 else -1
                        while node >= 0:
                            value = cache_obs[i, steps, features[node]]
                            if value <= thresholds[node]:
                                node = le[node]
                            else:
                                if value < tree_seen[node]:
                                    tree_seen[node] = value
                                node = gt[node]
                        if digits[-node - 1] != cache_values[i, ACT, steps]:
                            break
                        visited |= 1 << (-node - 1)
                        steps += 1
                    ret = cache_values[i, RET, steps]
                    done = steps == length and cache_meta[i, DONE] != 0
                    if steps == length and cache_meta[i, ENDED] != 0:
                        live = -1  # the whole rollout repeats the stored one
                    else:
                        for c in range(n_state):
                            state[c] = cache_state[i, steps, c]
                else:
                    state[:] = initial_states[i]
                    ret, done = start_one(state, params)
                while live >= 0 and not done and steps < horizon:
                    if checking:
                        left = horizon - steps
                        ub_nonterm, ub_term = _nonterm_term_bounds(ret, left, r_step, r_term)
                        if _beats_both(b_goal, b_score, goal_possible, ub_term, ub_nonterm):
                            abandoned = True
                            break
                    observe_one(state, params, obs)
                    node = 0 if k > 0 else -1
                    while node >= 0:
                        value = obs[features[node]]
                        if value <= thresholds[node]:
                            node = le[node]
                        else:
                            if value < tree_seen[node]:
                                tree_seen[node] = value
                            node = gt[node]
                    visited |= 1 << (-node - 1)
                    action = leaf_actions[-node - 1]
                    reward, done = step_one(state, action, params, following)
                    ret += reward
                    state, following = following, state
                    if prefix_on:
                        for c in range(n_obs):
                            cache_obs[i, steps, c] = obs[c]
                        cache_values[i, ACT, steps] = digits[-node - 1]
                        for c in range(n_state):
                            cache_state[i, steps + 1, c] = state[c]
                        cache_values[i, RET, steps + 1] = ret
                    steps += 1
                    live += 1
                if prefix_on and live >= 0:
                    cache_meta[i, LENGTH] = steps
                    cache_meta[i, ENDED] = 0 if abandoned else 1
                    cache_meta[i, DONE] = 1 if done else 0
                steps = max(live, 0)
                stats[STEPS] += steps
                stats[ROLLOUTS] += 1
                if abandoned:
                    break
                if not done:
                    all_goal = False
                total += ret
                if not math.isnan(worst) and (math.isnan(ret) or ret < worst):
                    worst = ret
                if (
                    bounded
                    and b_have
                    and i < n_initial - 1
                    and better(b_goal, b_score, all_goal and goal_env, np.inf if mean else ret)
                ):
                    # This rollout alone bounds the tree below the bound.
                    abandoned = True
                    break
            stats[TREES] += 1
            if abandoned:
                if recorded.shape[0] > 0:
                    recorded[stats[TREES] - 1, 0] = ABANDONED
                    recorded[stats[TREES] - 1, 1] = np.nan
            else:
                score = total / n_initial if mean else worst
                goal = all_goal and goal_env
                if recorded.shape[0] > 0:
                    recorded[stats[TREES] - 1, 0] = 1.0 if goal else 0.0
                    recorded[stats[TREES] - 1, 1] = score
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
                    if bounded and (not b_have or better(goal, score, b_goal, b_score)):
                        b_have, b_goal, b_score = True, goal, score
            for j in range(k):
                if tree_seen[j] < seen[j]:
                    seen[j] = tree_seen[j]
            if memo_on:
                memo_code[flat] = code
                memo_mask[flat] = visited
                for j in range(k):
                    memo_seen[flat, j] = tree_seen[j]
            if not _advance(index, seen, features, grid_values, grid_sizes, jumps):
                break
    return improved


def new_memo(
    n_splits: int,
    features: np.ndarray,
    grid_sizes: np.ndarray,
    initial_states: np.ndarray,
    horizon: int,
) -> tuple[np.ndarray, ...]:
    """An empty memo and prefix cache for one block (empty arrays above the limits).

    The memo (:data:`MEMO_LIMIT`) holds, per threshold combination (the
    odometer read as a mixed-radix number): the action code of the last tree
    rolled out there (-1: none), the bit mask of the leaves its rollouts
    visited, and the smallest ``gt``-side observation of each split. The
    prefix cache (:data:`PREFIX_LIMIT` floats) holds per initial state every
    step of the last rollout: states, observations, return and action, and
    length, ended and terminated flags.
    """
    combos = 1
    for j in range(n_splits):
        combos *= int(grid_sizes[features[j]])
    size = combos if combos <= MEMO_LIMIT else 0
    n_initial, n_state = initial_states.shape
    n_obs = grid_sizes.shape[0]
    fits = n_initial * (horizon + 1) * (n_state + n_obs + 2) <= PREFIX_LIMIT
    depth = horizon + 1 if fits else 0
    meta = np.zeros((n_initial if fits else 0, 3), dtype=np.int64)
    meta[:, LENGTH] = -1
    return (
        np.full(size, -1, dtype=np.int64),
        np.zeros(size, dtype=np.int64),
        np.empty((size, n_splits)),
        np.empty((n_initial if fits else 0, depth, n_state)),
        np.empty((n_initial if fits else 0, depth, n_obs)),
        np.empty((n_initial if fits else 0, 2, depth)),
        meta,
    )


def reward_bounds(env: Any, action_values: np.ndarray) -> np.ndarray:
    """``(R, T)``: the environment's declared reward bounds, maximised over the actions.

    NaN declarations, or an environment without :meth:`reward_bound`, give ``inf``.
    """
    out = np.full(2, -np.inf)
    declare = getattr(env, "reward_bound", None)
    for action in action_values:
        bounds = (np.inf, np.inf) if declare is None else declare(float(action))
        for slot in range(2):
            value = float(bounds[slot])
            out[slot] = max(out[slot], np.inf if math.isnan(value) else value)
    return out


@contextmanager
def rules_enabled(rules: int) -> Iterator[None]:
    """Within the block, pruned searches apply only ``rules`` (for checks of single rules).

    Not thread-safe: it sets the module-level :data:`RULES`.
    """
    global RULES
    saved = RULES
    RULES = rules
    try:
        yield
    finally:
        RULES = saved


# Not cached on disk, like the batch drivers in romanesco.envs._kernel: the
# cache index of a function taking compiled kernels as arguments breaks once
# it holds the kernels of an environment not loaded in the process.
search_block_compiled = njit(search_block)
