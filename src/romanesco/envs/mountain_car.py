"""``MountainCarContinuous-v0``, bit for bit as gymnasium computes it."""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from romanesco.envs._base import EnvSpec, GymnasiumReplay, KernelEnvironment
from romanesco.envs.kernel import POW_TWO
from romanesco.envs.vocabulary import both, clip, cos, f32, jitable, pow64, where

__all__ = ["MountainCarContinuous", "MountainCarParams"]


class MountainCarParams(NamedTuple):
    """Constants of gymnasium's ``Continuous_MountainCarEnv``."""

    min_action: float = -1.0
    max_action: float = 1.0
    min_position: float = -1.2
    max_position: float = 0.6
    max_speed: float = 0.07
    goal_position: float = 0.45
    goal_velocity: float = 0.0
    power: float = 0.0015
    pow_two: float = POW_TWO
    gravity: float = 0.0025
    goal_reward: float = 100.0
    action_cost: float = 0.1


@jitable
def _velocity_change(a: Any, position: Any, p: MountainCarParams, stored32: bool) -> Any:
    # gymnasium: force * power - 0.0025 * cos(3 * position). An unclipped force
    # is a float32 scalar, so NumPy 2 evaluates the product and the difference
    # in float32; a clipped force is a Python float and both stay float64.
    angle = f32(3.0 * position) if stored32 else 3.0 * position
    c = p.gravity * cos(angle)
    if a > p.max_action:
        return p.max_action * p.power - c
    if a < p.min_action:
        return p.min_action * p.power - c
    return f32(f32(a * f32(p.power)) - f32(c))


@jitable
def transition(state: Any, action: float, p: MountainCarParams) -> tuple[Any, Any]:
    """One step of gymnasium's ``Continuous_MountainCarEnv.step``."""
    position = state[0]
    velocity = state[1]
    stored32 = state[2] > 0.0
    a = f32(action)
    change = _velocity_change(a, position, p, stored32)
    if stored32:
        # After its first step gymnasium keeps the state as float32: every
        # update rounds to float32 and comparisons are made against the
        # float32 value of each constant.
        velocity = f32(velocity + f32(change))
        speed = f32(p.max_speed)
        velocity = clip(velocity, -speed, speed)
        position = f32(position + velocity)
        low = f32(p.min_position)
        position = clip(position, low, f32(p.max_position))
        # gymnasium: position == low and velocity < 0; position >= low after the clip.
        velocity = where(both(position <= low, velocity < 0.0), 0.0, velocity)
        terminated = both(position >= f32(p.goal_position), velocity >= p.goal_velocity)
        return (position, velocity, 1.0), terminated
    # Right after reset the state is a float64 array.
    velocity = clip(velocity + change, -p.max_speed, p.max_speed)
    position = clip(position + velocity, p.min_position, p.max_position)
    velocity = where(both(position <= p.min_position, velocity < 0.0), 0.0, velocity)
    terminated = both(position >= p.goal_position, velocity >= p.goal_velocity)
    return (f32(position), f32(velocity), 1.0), terminated


@jitable
def reward(state: Any, action: float, following: Any, terminated: Any, p: MountainCarParams) -> Any:
    """100 on the goal step, less ``0.1 * a ** 2`` with the unclipped float32 action."""
    return where(terminated, p.goal_reward, 0.0) - pow64(f32(action), p.pow_two) * p.action_cost


@jitable
def observation(state: Any, p: MountainCarParams) -> tuple[Any, Any]:
    """The observation is the state as float32."""
    return f32(state[0]), f32(state[1])


@jitable
def initial(state: Any, p: MountainCarParams) -> tuple[float, bool]:
    """gymnasium never inspects the initial state."""
    return 0.0, False


class MountainCarContinuous(KernelEnvironment):
    """A car in a valley must rock back and forth to reach the flag on the right.

    Reproduces gymnasium's ``MountainCarContinuous-v0`` bit for bit,
    float32 storage included.

    ## Action Space

    One float in ``[-1, 1]``, the force on the car, passed to the physics as
    float32; values outside the bounds are clipped for the physics but not for
    the reward.

    ## Observation Space

    | Num | Feature    | Min   | Max  |
    |-----|------------|-------|------|
    | 0   | `position` | -1.2  | 0.6  |
    | 1   | `velocity` | -0.07 | 0.07 |

    ## Transition

    ``velocity += force * 0.0015 - 0.0025 * cos(3 * position)``, clipped to
    ``[-0.07, 0.07]``; ``position += velocity``, clipped to ``[-1.2, 0.6]``; at
    the left wall a negative velocity becomes 0.

    ## State

    ``(position, velocity, stored_as_float32)``. gymnasium's ``reset`` stores
    a float64 state and every ``step`` a float32 one, and the first step after
    a reset therefore computes in float64. The third column records which:
    0 for a state as ``reset`` (or a user) sets it, 1 after a step.

    ## Rewards

    ``-0.1 * action ** 2`` per step with the unclipped float32 action, plus 100
    on the step that reaches the goal.

    ## Starting State

    ``position ~ U(-0.6, -0.4)``, ``velocity = 0``, as ``reset(seed=s)`` draws it.

    ## Episode End

    Terminates (goal) when ``position >= 0.45`` and ``velocity >= 0``, both
    compared in float32. Horizon: 999 actions.

    ## Version History

    - v0 (romanesco 0.1): gymnasium 1.x semantics under NumPy 2 promotion rules.
    """

    spec = EnvSpec(
        id="MountainCarContinuous-v0",
        features=("position", "velocity"),
        ranges=((-1.2, 0.6), (-0.07, 0.07)),
        action_low=-1.0,
        action_high=1.0,
        horizon=999,
        goal=True,
        state_variables=("position", "velocity"),
        default_initial_states="gym-seeds:0-9",
    )
    params = MountainCarParams()
    state_columns = ("position", "velocity", "stored_as_float32")
    transition = staticmethod(transition)
    reward = staticmethod(reward)
    observation = staticmethod(observation)
    initial = staticmethod(initial)
    state_bounds = (
        (params.min_position, params.max_position),
        (-params.max_speed, params.max_speed),
    )
    observation_dtype = np.float32
    gymnasium_id = "MountainCarContinuous-v0"
    gymnasium_replay = GymnasiumReplay("MountainCarContinuous-v0")
    reach_model = "romanesco.verify.reach_models:mountain_car_continuous"

    def _complete_state(self, values: np.ndarray) -> np.ndarray:
        return np.array([values[0], values[1], 0.0])

    def sample_state(self, rng: np.random.Generator) -> np.ndarray:
        return np.array([rng.uniform(low=-0.6, high=-0.4), 0.0, 0.0])
