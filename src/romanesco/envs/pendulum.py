"""``Pendulum-v1``, bit for bit as gymnasium computes it."""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from romanesco._jit import register_jitable
from romanesco.envs._base import EnvSpec, GymnasiumReplay, KernelEnvironment
from romanesco.envs.kernel import POW_TWO, f32, fmod, pow32, pow64

__all__ = ["Pendulum", "PendulumParams"]


class PendulumParams(NamedTuple):
    """Constants of gymnasium's ``PendulumEnv``."""

    max_speed: float = 8.0
    max_torque: float = 2.0
    dt: float = 0.05
    g: float = 10.0
    m: float = 1.0
    l: float = 1.0  # noqa: E741  (gymnasium's name for the length)
    pow_two: float = POW_TWO
    speed_cost: float = 0.1
    torque_cost: float = 0.001


@register_jitable
def angle_normalize(x: float) -> float:
    """``((x + pi) % (2 * pi)) - pi`` with NumPy's floor-style remainder."""
    divisor = 2.0 * math.pi
    remainder = fmod(x + math.pi, divisor)
    if remainder != 0.0:
        if remainder < 0.0:
            remainder += divisor
    else:
        remainder = 0.0  # NumPy returns +0.0 (the sign of the divisor)
    return remainder - math.pi


@register_jitable
def step_one(
    state: np.ndarray, action: float, p: PendulumParams, out: np.ndarray
) -> tuple[float, bool]:
    """One step of gymnasium's ``PendulumEnv.step``."""
    th = state[0]
    thdot = state[1]
    u = min(max(f32(action), -p.max_torque), p.max_torque)
    # u is a float32 scalar: u ** 2, 0.001 * u ** 2 and 3.0 * u are float32 in NumPy 2.
    torque_cost = f32(f32(p.torque_cost) * pow32(u, p.pow_two))
    costs = (
        pow64(angle_normalize(th), p.pow_two) + p.speed_cost * pow64(thdot, p.pow_two) + torque_cost
    )
    newthdot = thdot + (3 * p.g / (2 * p.l) * math.sin(th) + f32(3.0 / (p.m * p.l**2) * u)) * p.dt
    newthdot = min(max(newthdot, -p.max_speed), p.max_speed)
    out[0] = th + newthdot * p.dt
    out[1] = newthdot
    return -costs, False


@register_jitable
def observe_one(state: np.ndarray, p: PendulumParams, out: np.ndarray) -> None:
    """``(cos theta, sin theta, theta_dot)`` as float32."""
    out[0] = f32(math.cos(state[0]))
    out[1] = f32(math.sin(state[0]))
    out[2] = f32(state[1])


@register_jitable
def start_one(state: np.ndarray, p: PendulumParams) -> tuple[float, bool]:
    """gymnasium never inspects the initial state."""
    return 0.0, False


class Pendulum(KernelEnvironment):
    """Swing a pendulum up and hold it upright with a limited torque.

    Reproduces gymnasium's ``Pendulum-v1`` (``g = 10``) bit for bit.

    ## Action Space

    One float, the torque, passed as float32 and clipped to ``[-2, 2]``.

    ## Observation Space

    | Num | Feature     | Min  | Max |
    |-----|-------------|------|-----|
    | 0   | `cos_theta` | -1   | 1   |
    | 1   | `sin_theta` | -1   | 1   |
    | 2   | `theta_dot` | -8   | 8   |

    All three are float32 values.

    ## Transition

    ``theta_dot += (3 g / (2 l) * sin(theta) + 3 / (m l^2) * u) * dt``, clipped
    to ``[-8, 8]``; ``theta += theta_dot * dt`` (the angle is not wrapped).

    ## State

    ``(theta, theta_dot)`` in float64, as gymnasium stores it.

    ## Rewards

    ``-(normalize(theta)^2 + 0.1 theta_dot^2 + 0.001 u^2)`` from the state
    before the step, ``normalize`` mapping to ``[-pi, pi)``.

    ## Starting State

    ``theta ~ U(-pi, pi)``, ``theta_dot ~ U(-1, 1)``, as ``reset(seed=s)`` draws it.

    ## Episode End

    Never terminates; the horizon is 200 actions.

    ## Version History

    - v1 (romanesco 0.1): gymnasium 1.x semantics under NumPy 2 promotion rules.
    """

    spec = EnvSpec(
        id="Pendulum-v1",
        features=("cos_theta", "sin_theta", "theta_dot"),
        ranges=((-1.0, 1.0), (-1.0, 1.0), (-8.0, 8.0)),
        action_low=-2.0,
        action_high=2.0,
        horizon=200,
        goal=False,
        state_variables=("theta", "theta_dot"),
        default_initial_states="gym-seeds:0-9",
    )
    params = PendulumParams()
    state_columns = ("theta", "theta_dot")
    step_one = staticmethod(step_one)
    observe_one = staticmethod(observe_one)
    start_one = staticmethod(start_one)
    state_bounds = (None, (-params.max_speed, params.max_speed))
    observation_dtype = np.float32
    gymnasium_id = "Pendulum-v1"
    gymnasium_replay = GymnasiumReplay("Pendulum-v1")
    reach_model = "romanesco.verify.reach_models:pendulum"
    reach_angle = 0

    def reward_bound(self, action: float) -> tuple[float, float]:
        """0: the cost is a rounded sum of rounded squares and a float32 square, all ``>= 0``.

        The episode never terminates, so the second bound is never used.
        """
        return 0.0, 0.0

    def sample_state(self, rng: np.random.Generator) -> np.ndarray:
        high = np.array([np.pi, 1.0])
        return np.asarray(rng.uniform(low=-high, high=high), dtype=np.float64)
