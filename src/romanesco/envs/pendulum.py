"""``Pendulum-v1``, bit for bit as gymnasium computes it."""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from romanesco.envs._base import EnvSpec, GymnasiumReplay, KernelEnvironment
from romanesco.envs.kernel import POW_TWO
from romanesco.envs.vocabulary import clip, cos, f32, jitable, mod, pow32, pow64, sin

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


@jitable
def angle_normalize(x: Any) -> Any:
    """``((x + pi) % (2 * pi)) - pi`` with NumPy's floor-style remainder."""
    return mod(x + math.pi, 2.0 * math.pi) - math.pi


@jitable
def _torque(action: float, p: PendulumParams) -> float:
    return clip(f32(action), -p.max_torque, p.max_torque)


@jitable
def transition(state: Any, action: float, p: PendulumParams) -> tuple[Any, bool]:
    """One step of gymnasium's ``PendulumEnv.step``."""
    th = state[0]
    thdot = state[1]
    u = _torque(action, p)
    # u is a float32 scalar: 3.0 * u is float32 in NumPy 2.
    newthdot = thdot + (3 * p.g / (2 * p.l) * sin(th) + f32(3.0 / (p.m * p.l**2) * u)) * p.dt
    newthdot = clip(newthdot, -p.max_speed, p.max_speed)
    return (th + newthdot * p.dt, newthdot), False


@jitable
def reward(state: Any, action: float, following: Any, terminated: Any, p: PendulumParams) -> Any:
    """``-(normalize(theta)^2 + 0.1 theta_dot^2 + 0.001 u^2)`` of the state before the step."""
    u = _torque(action, p)
    # u ** 2 and 0.001 * u ** 2 are float32 in NumPy 2.
    torque_cost = f32(f32(p.torque_cost) * pow32(u, p.pow_two))
    costs = (
        pow64(angle_normalize(state[0]), p.pow_two)
        + p.speed_cost * pow64(state[1], p.pow_two)
        + torque_cost
    )
    return -costs


@jitable
def observation(state: Any, p: PendulumParams) -> tuple[Any, Any, Any]:
    """``(cos theta, sin theta, theta_dot)`` as float32."""
    return f32(cos(state[0])), f32(sin(state[0])), f32(state[1])


@jitable
def initial(state: Any, p: PendulumParams) -> tuple[float, bool]:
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
    transition = staticmethod(transition)
    reward = staticmethod(reward)
    observation = staticmethod(observation)
    initial = staticmethod(initial)
    state_bounds = (None, (-params.max_speed, params.max_speed))
    observation_dtype = np.float32
    gymnasium_id = "Pendulum-v1"
    gymnasium_replay = GymnasiumReplay("Pendulum-v1")
    reach_model = "romanesco.verify.reach_models:pendulum"
    reach_angle = 0

    def sample_state(self, rng: np.random.Generator) -> np.ndarray:
        high = np.array([np.pi, 1.0])
        return np.asarray(rng.uniform(low=-high, high=high), dtype=np.float64)
