"""The one rollout loop: step every unfinished row until it ends or the horizon.

The search's reference evaluation, the trace recorder and the exact
completion of ``verify reach`` all run this loop; they differ only in how
each row decides its action and in what they record after each step.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from romanesco.envs._base import Environment, StepResult

__all__ = ["AfterStep", "Decide", "roll_out"]

#: ``decide(rows, observations) -> actions``: the action of each row still running.
Decide = Callable[[np.ndarray, np.ndarray], np.ndarray]
#: ``after_step(step, rows, observations, actions, result) -> stop``, called after
#: each step (numbered from 1) with what it did; True stops the rollout there.
AfterStep = Callable[[int, np.ndarray, np.ndarray, np.ndarray, StepResult], bool | None]


def roll_out(
    env: Environment,
    decide: Decide,
    states: np.ndarray,
    returns: np.ndarray,
    done: np.ndarray,
    horizon: int,
    *,
    act: Callable[[np.ndarray], np.ndarray] | None = None,
    after_step: AfterStep | None = None,
) -> int:
    """Roll every row not ``done`` out for at most ``horizon`` actions, in place.

    ``states``, ``returns`` and ``done`` (one row per episode) are updated
    in place: each step observes the rows still running, asks ``decide`` for
    their actions, steps them, adds the rewards and records termination.
    ``act``, when given, turns each decided action into what ``env.step``
    receives (``after_step`` still sees the decided one). Returns the number
    of row-steps taken.

    Examples
    --------
    >>> import numpy as np
    >>> from romanesco.envs import make
    >>> env = make("broccoli/mcc")
    >>> states = env.initial_states("list:-0.5,0")
    >>> returns, done = env.start(states)
    >>> roll_out(env, lambda rows, obs: np.ones(rows.size), states, returns, done, 10)
    10
    >>> bool(done[0]), float(returns[0])
    (False, -0.9999999999999999)
    """
    steps = 0
    for step in range(1, horizon + 1):
        rows = np.flatnonzero(~done)
        if rows.size == 0:
            break
        observations = env.observe(states[rows])
        actions = np.asarray(decide(rows, observations), dtype=np.float64)
        result = env.step(states[rows], actions if act is None else act(actions))
        states[rows] = result.states
        returns[rows] = returns[rows] + result.rewards
        done[rows] = result.terminated
        steps += rows.size
        if after_step is not None and after_step(step, rows, observations, actions, result):
            break
    return steps
