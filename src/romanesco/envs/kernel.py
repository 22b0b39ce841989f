"""Scalar helpers and batch drivers shared by every environment kernel.

A kernel is written once, in plain Python over float64 scalars, and marked
``register_jitable``: called from Python it runs as written (the reference the
tests read), called from a numba-compiled function it is compiled in place.
Kernels hold only float64 values; :func:`f32` rounds a value to float32 and
back, so "computed in float32" is written out explicitly at every place the
reference implementation rounds. Rounding the exact float64 result of one
``+ - * /`` to float32 equals the float32 operation itself, because float64
carries more than 2 * 24 + 2 bits.

The batch drivers take the scalar kernel as an argument. Compiled, each
environment's are those of a module generated for it and cached on disk
(:mod:`romanesco._compiled`), which passes its kernels in as globals.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from romanesco._broccoli import TOLERANCE
from romanesco._jit import register_jitable
from romanesco.envs.vocabulary import f32, fmod, pow32, pow64, within

__all__ = [
    "BROCCOLI_TOLERANCE",
    "POW_TWO",
    "f32",
    "fmod",
    "observe_batch",
    "pow32",
    "pow64",
    "start_batch",
    "step_batch",
    "within",
]

#: Broccoli compares with this absolute tolerance (x >= t passes if |x - t| < 1e-6).
BROCCOLI_TOLERANCE = TOLERANCE


# NumPy and Python square a scalar with libm's pow (x ** 2), which is not
# always the correctly rounded x * x. Kernels pass this exponent in their
# params, a run-time value, so that numba keeps the pow call instead of
# folding pow(x, 2.0) into x * x.
POW_TWO = 2.0


@register_jitable
def step_batch(
    step_one: Callable[..., tuple[float, bool]],
    states: np.ndarray,
    actions: np.ndarray,
    params: Any,
    out_states: np.ndarray,
    rewards: np.ndarray,
    terminated: np.ndarray,
) -> None:
    """Apply ``step_one`` to every row; outputs are written in place."""
    for i in range(states.shape[0]):
        reward, done = step_one(states[i], actions[i], params, out_states[i])
        rewards[i] = reward
        terminated[i] = done


@register_jitable
def observe_batch(
    observe_one: Callable[..., None],
    states: np.ndarray,
    params: Any,
    out: np.ndarray,
) -> None:
    """Write the observation of every state row into ``out``."""
    for i in range(states.shape[0]):
        observe_one(states[i], params, out[i])


@register_jitable
def start_batch(
    start_one: Callable[..., tuple[float, bool]],
    states: np.ndarray,
    params: Any,
    returns: np.ndarray,
    terminated: np.ndarray,
) -> None:
    """Initial return and "already over" flag of every initial state."""
    for i in range(states.shape[0]):
        initial_return, done = start_one(states[i], params)
        returns[i] = initial_return
        terminated[i] = done


@register_jitable
def roll_out_tree(
    step_one: Callable[..., tuple[float, bool]],
    observe_one: Callable[..., None],
    params: Any,
    feature: np.ndarray,
    threshold: np.ndarray,
    le: np.ndarray,
    gt: np.ndarray,
    action: np.ndarray,
    states: np.ndarray,
    horizon: int,
    returns: np.ndarray,
    done: np.ndarray,
    obs: np.ndarray,
) -> int:
    """Roll every row not ``done`` out with one tree, in place; the row-steps taken.

    What :func:`romanesco.envs.roll_out` computes for a tree, row by row:
    each step observes the row (into ``obs``, one value per feature), walks
    the tree from node 0 (``feature[n] < 0`` marks a leaf acting
    ``action[n]``; otherwise ``obs[feature[n]] <= threshold[n]`` goes to
    node ``le[n]``, anything else, NaN included, to ``gt[n]``), steps, adds
    the reward to the return and records termination. Rows are
    independent, so one row at a time gives the batched loop's values.
    """
    steps = 0
    following = np.empty(states.shape[1])
    for row in range(states.shape[0]):
        state = states[row]
        for _ in range(horizon):
            if done[row]:
                break
            observe_one(state, params, obs)
            node = 0
            while feature[node] >= 0:
                node = le[node] if obs[feature[node]] <= threshold[node] else gt[node]
            reward, ended = step_one(state, action[node], params, following)
            for k in range(state.shape[0]):
                state[k] = following[k]
            returns[row] = returns[row] + reward
            done[row] = ended
            steps += 1
    return steps
