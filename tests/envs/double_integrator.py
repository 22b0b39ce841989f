"""A seventh environment, written the way a user adds one: this module and a registry entry.

A 1-D double integrator: a point mass pushed along a line until it passes
the target. Everything romanesco needs of it is declared on the class
(kernels, params, bounds, dtype, gymnasium ID, reach model); the
environment tests, ``verify replay`` and ``verify reach`` read it from there.
"""

from __future__ import annotations

from functools import partial
from typing import NamedTuple

import numpy as np
from numba.extending import register_jitable

from romanesco.envs import EnvSpec, KernelEnvironment
from romanesco.verify._interval_affine import add, add_const, clip, mul_const
from romanesco.verify.reach_models import Bounds, ReachModel, State, Tri, at_least

__all__ = ["DoubleIntegrator", "DoubleIntegratorParams", "reach_model"]


class DoubleIntegratorParams(NamedTuple):
    """Constants of the double integrator."""

    dt: float = 0.1
    max_speed: float = 2.0
    target: float = 1.0
    goal_reward: float = 10.0
    action_cost: float = 0.01


@register_jitable
def step_one(
    state: np.ndarray, action: float, p: DoubleIntegratorParams, out: np.ndarray
) -> tuple[float, bool]:
    """``v += dt a`` (clamped to the speed limit), ``x += dt v``; the goal is ``x >= target``."""
    v = state[1] + p.dt * action
    v = min(max(v, -p.max_speed), p.max_speed)
    x = state[0] + p.dt * v
    reached = x >= p.target
    reward = -p.action_cost * (action * action)
    if reached:
        reward += p.goal_reward
    out[0] = x
    out[1] = v
    return reward, reached


@register_jitable
def observe_one(state: np.ndarray, p: DoubleIntegratorParams, out: np.ndarray) -> None:
    """The observation is the state."""
    out[0] = state[0]
    out[1] = state[1]


@register_jitable
def start_one(state: np.ndarray, p: DoubleIntegratorParams) -> tuple[float, bool]:
    """A state already past the target has reached it."""
    if state[0] >= p.target:
        return p.goal_reward, True
    return 0.0, False


class DoubleIntegrator(KernelEnvironment):
    """A point mass on a line must be pushed past the target at ``x = 1``.

    ## Action Space

    One float in ``[-1, 1]``, the acceleration, used as given.

    ## Observation Space

    | Num | Feature    | Range used by grids |
    |-----|------------|---------------------|
    | 0   | `position` | [-1, 1]             |
    | 1   | `velocity` | [-2, 2]             |

    ## Transition

    ``v <- clamp(v + 0.1 a, -2, 2)``; ``x <- x + 0.1 v``.

    ## Rewards

    ``-0.01 a^2`` per action, plus 10 on the action that passes the target.

    ## Starting State

    ``x ~ U(-1, -0.5)``, ``v = 0``.

    ## Episode End

    Terminates (goal) when ``x >= 1``. Horizon: 60 actions.
    """

    spec = EnvSpec(
        id="test/double-integrator",
        features=("position", "velocity"),
        ranges=((-1.0, 1.0), (-2.0, 2.0)),
        action_low=-1.0,
        action_high=1.0,
        horizon=60,
        goal=True,
        state_variables=("position", "velocity"),
        default_initial_states="list:-0.75,0",
    )
    params = DoubleIntegratorParams()
    state_columns = ("position", "velocity")
    step_one = staticmethod(step_one)
    observe_one = staticmethod(observe_one)
    start_one = staticmethod(start_one)
    state_bounds = (None, (-params.max_speed, params.max_speed))
    observation_dtype = np.float64
    gymnasium_id = "romanesco-test/DoubleIntegrator-v0"
    reach_model = "tests.envs.double_integrator:reach_model"

    def reward_bound(self, action: float) -> tuple[float, float]:
        """The rewards themselves, which the step computes from the action alone."""
        cost = -self.params.action_cost * (action * action)
        return cost, cost + self.params.goal_reward

    def sample_state(self, rng: np.random.Generator) -> np.ndarray:
        return np.array([rng.uniform(low=-1.0, high=-0.5), 0.0])


# --- the model verify reach runs: the kernel's operations over affine sets ---


def _step(p: DoubleIntegratorParams, state: State, action: float) -> tuple[State, Tri]:
    x, v = state
    v = clip(add_const(v, p.dt * action), -p.max_speed, p.max_speed)
    x = add(x, mul_const(v, p.dt))
    return [x, v], at_least(x, p.target)


def _observe(state: State) -> list[Bounds]:
    return [x.bounds() for x in state]


def _start(p: DoubleIntegratorParams, state: State) -> Tri:
    return at_least(state[0], p.target)


def _reward(
    p: DoubleIntegratorParams, state: State, action: float, after: State
) -> tuple[Bounds, Bounds]:
    moving = -p.action_cost * (action * action)
    reached = moving + p.goal_reward
    return (moving, moving), (reached, reached)


def reach_model(env: KernelEnvironment) -> ReachModel:
    """The double integrator's model for ``verify reach``, from its params."""
    p = env.params
    scales = tuple(hi - lo for lo, hi in env.spec.ranges)
    return ReachModel(
        partial(_step, p), _observe, partial(_start, p), scales, partial(_reward, p),
        (0.0, p.goal_reward),
    )  # fmt: skip
