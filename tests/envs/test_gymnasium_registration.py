"""gymnasium versions of romanesco's environments, and romanesco over gymnasium's.

``import romanesco`` registers ``romanesco/...`` IDs built on the kernels;
:func:`from_gymnasium` goes the other way and wraps any gymnasium environment
with a settable state. Both directions must agree with the kernels bit for bit.
"""

from __future__ import annotations

import subprocess
import sys
import warnings
from typing import Any

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from hypothesis import given, settings
from hypothesis import strategies as st

import romanesco  # noqa: F401  (registers the gymnasium IDs)
from romanesco.envs import ENVIRONMENTS, Environment, from_gymnasium, gymnasium_id_of, make
from romanesco.errors import SpecError

from .registry import ADDED, REGISTERED_WITH_GYMNASIUM
from .strategies import (
    BALANCE_WEIGHTS,
    PUMP_WEIGHTS,
    SWING_WEIGHTS,
    ActionPlan,
    action_plans,
    assert_bits_equal,
    mcc_actions,
    pendulum_actions,
    seeds,
)

REGISTERED = {
    "CartPoleContinuous-v1": "romanesco/CartPoleContinuous-v1",
    "broccoli/mcc": "romanesco/broccoli-mcc-v0",
    "broccoli/penc": "romanesco/broccoli-penc-v0",
    "broccoli/cpc": "romanesco/broccoli-cpc-v0",
}


def test_registered_ids() -> None:
    built_in = {k: v for k, v in REGISTERED_WITH_GYMNASIUM if k not in ADDED}
    assert built_in == REGISTERED
    for _, gym_id in REGISTERED_WITH_GYMNASIUM:
        assert gymnasium.spec(gym_id).entry_point == "romanesco.envs:KernelGymEnv"
    for env_id, gym_id in REGISTERED.items():
        assert gymnasium_id_of(env_id) == gym_id


def test_every_declared_gymnasium_id_is_known_to_gymnasium() -> None:
    for cls in ENVIRONMENTS.values():
        if cls.gymnasium_id is not None:
            assert cls.gymnasium_id in gymnasium.registry


def test_import_romanesco_registers_them_in_a_fresh_interpreter() -> None:
    code = (
        "import gymnasium\n"
        "assert 'romanesco/broccoli-mcc-v0' not in gymnasium.registry\n"
        "import romanesco\n"
        "env = gymnasium.make('romanesco/broccoli-mcc-v0')\n"
        "print(env.spec.max_episode_steps)\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    assert done.stdout == "999\n"


@pytest.mark.parametrize(("env_id", "gym_id"), REGISTERED_WITH_GYMNASIUM)
def test_registered_env_passes_gymnasiums_checker(env_id: str, gym_id: str) -> None:
    env = gymnasium.make(gym_id)
    assert env.spec.max_episode_steps == make(env_id).spec.horizon
    # Advice (such as "the observation box is unbounded") is recorded, not raised;
    # any violation of the Env API raises.
    with warnings.catch_warnings(record=True):
        warnings.simplefilter("always")
        check_env(env.unwrapped)


@pytest.mark.parametrize(("env_id", "gym_id"), REGISTERED_WITH_GYMNASIUM)
@settings(max_examples=10, deadline=None)
@given(seed=seeds)
def test_registered_reset_is_reset_state(env_id: str, gym_id: str, seed: int) -> None:
    env = make(env_id)
    gym = gymnasium.make(gym_id)
    observation, info = gym.reset(seed=seed)
    state = env.reset_state(seed)
    assert info == {}
    # KernelGymEnv keeps the kernel's state row; nothing public exposes it.
    assert_bits_equal(gym.unwrapped._state, state, f"{gym_id} reset(seed={seed})")
    assert observation.dtype == gym.observation_space.dtype
    assert_bits_equal(observation, env.observe(state[None])[0], "reset observation")
    assert_bits_equal(env.initial_states(f"gym-seeds:{seed}")[0], state, "gym-seeds")


def _plans(env_id: str) -> st.SearchStrategy[ActionPlan]:
    spec = make(env_id).spec
    values = st.one_of(
        st.floats(spec.action_low, spec.action_high),
        st.sampled_from([spec.action_low, spec.action_high, 0.0, -0.0]),
    )
    weights = {"broccoli/mcc": PUMP_WEIGHTS, "broccoli/penc": (1.0, 0.2)}
    # Where no weights fit the observation (an environment added later), steer by its sum.
    n = len(spec.features)
    default = BALANCE_WEIGHTS if n == len(BALANCE_WEIGHTS) else (1.0,) * n
    return action_plans(values, weights.get(env_id, default))


@pytest.mark.parametrize(("env_id", "gym_id"), REGISTERED_WITH_GYMNASIUM)
@settings(max_examples=15, deadline=None)
@given(data=st.data())
def test_registered_env_steps_like_the_kernel(
    env_id: str, gym_id: str, data: st.DataObject
) -> None:
    seed = data.draw(seeds, label="seed")
    plan = data.draw(_plans(env_id), label="plan")
    env = make(env_id)
    gym = gymnasium.make(gym_id)
    observation, _ = gym.reset(seed=seed)
    states = env.reset_state(seed)[None]
    dtype = gym.action_space.dtype
    horizon = env.spec.horizon
    for t in range(min(60, horizon)):
        action = plan(t, observation)
        observation, reward, terminated, truncated, _ = gym.step(np.array([action], dtype=dtype))
        result = env.step(states, np.array([action]))
        states = result.states
        assert observation.dtype == gym.observation_space.dtype
        assert_bits_equal(observation, env.observe(states)[0], f"observation after step {t}")
        assert_bits_equal(reward, result.rewards[0], f"reward of step {t}")
        # gymnasium's time limit is the horizon: the episode is cut after that many actions.
        assert terminated is bool(result.terminated[0]) and truncated is (t + 1 >= horizon)
        if terminated:
            break


@settings(max_examples=15, deadline=None)
@given(seed=seeds, plan=action_plans(st.sampled_from([1.0, -1.0]), BALANCE_WEIGHTS))
def test_registered_cartpole_continuous_is_cartpole_v1(seed: int, plan: ActionPlan) -> None:
    continuous = gymnasium.make("romanesco/CartPoleContinuous-v1")
    discrete = gymnasium.make("CartPole-v1")
    observation, _ = continuous.reset(seed=seed)
    discrete_observation, _ = discrete.reset(seed=seed)
    assert_bits_equal(observation, discrete_observation, "reset observation")
    for t in range(500):
        action = plan(t, observation)
        observation, reward, terminated, truncated, _ = continuous.step(
            np.array([action], dtype=np.float32)
        )
        expected = discrete.step(1 if action > 0.0 else 0)
        assert_bits_equal(observation, expected[0], f"observation after step {t}")
        assert (reward, terminated, truncated) == expected[1:4], f"step {t}"
        if terminated or truncated:
            break


# --- from_gymnasium ---------------------------------------------------------


def lockstep_batches(
    adapter: Environment,
    kernel: Environment,
    states: np.ndarray,
    plan: ActionPlan,
    *,
    steps: int,
    to_adapter: Any = float,
) -> int:
    """Step a batch in both until every row terminates; return the steps taken.

    Adapter rows are the kernel's rows, padded with the adapter's float32 flag
    where the kernel has none; the padding is checked, then compared away.
    """
    width = kernel.state_size
    adapter_states = adapter.initial_states(f"gym-seeds:0-{len(states) - 1}")
    assert_bits_equal(adapter_states[:, :width], states, "initial states")
    alive = np.ones(len(states), dtype=bool)
    for t in range(steps):
        observations = kernel.observe(states[alive])
        assert_bits_equal(adapter.observe(adapter_states[alive]), observations, f"obs at {t}")
        actions = np.array([plan(t, observation) for observation in observations])
        adapter_actions = np.array([to_adapter(action) for action in actions], dtype=np.float64)
        stepped = adapter.step(adapter_states[alive], adapter_actions)
        expected = kernel.step(states[alive], actions)
        assert_bits_equal(stepped.states[:, :width], expected.states, f"states after step {t}")
        padding = stepped.states[:, width:]  # a float64 gymnasium state keeps flag 0
        assert_bits_equal(padding, np.zeros_like(padding), f"float32 flags after step {t}")
        assert_bits_equal(stepped.rewards, expected.rewards, f"rewards of step {t}")
        assert np.array_equal(stepped.terminated, expected.terminated), f"terminated at {t}"
        adapter_states[alive] = stepped.states
        states[alive] = expected.states
        alive[alive] = ~expected.terminated
        if not alive.any():
            return t + 1
    return steps


@settings(max_examples=8, deadline=None)
@given(plan=action_plans(mcc_actions, PUMP_WEIGHTS))
def test_from_gymnasium_mountain_car_equals_the_kernel(plan: ActionPlan) -> None:
    adapter = from_gymnasium("MountainCarContinuous-v0", goal=True)
    kernel = make("MountainCarContinuous-v0")
    assert (adapter.spec.horizon, adapter.spec.goal, adapter.state_size) == (999, True, 3)
    states = kernel.initial_states("gym-seeds:0-2")
    # Full rows: the float32 flag column of the two must agree as well.
    lockstep_batches(adapter, kernel, states, plan, steps=999)


def test_from_gymnasium_mountain_car_reaches_the_goal() -> None:
    adapter = from_gymnasium("MountainCarContinuous-v0", goal=True)
    kernel = make("MountainCarContinuous-v0")
    states = kernel.initial_states("gym-seeds:0-2")
    pump = ActionPlan((1.0,), PUMP_WEIGHTS)
    assert lockstep_batches(adapter, kernel, states, pump, steps=999) < 999


@settings(max_examples=8, deadline=None)
@given(plan=action_plans(pendulum_actions, SWING_WEIGHTS))
def test_from_gymnasium_pendulum_equals_the_kernel(plan: ActionPlan) -> None:
    adapter = from_gymnasium("Pendulum-v1")
    kernel = make("Pendulum-v1")
    assert (adapter.spec.horizon, adapter.spec.goal, adapter.state_size) == (200, False, 3)
    states = kernel.initial_states("gym-seeds:0-2")
    assert lockstep_batches(adapter, kernel, states, plan, steps=200) == 200


@settings(max_examples=8, deadline=None)
@given(plan=action_plans(st.sampled_from([1.0, -1.0]), BALANCE_WEIGHTS))
def test_from_gymnasium_cartpole_equals_the_kernel(plan: ActionPlan) -> None:
    adapter = from_gymnasium("CartPole-v1")
    kernel = make("CartPoleContinuous-v1")
    assert (adapter.spec.action_low, adapter.spec.action_high) == (0.0, 1.0)
    assert (adapter.spec.horizon, adapter.state_size) == (500, 5)
    states = kernel.initial_states("gym-seeds:0-2")
    lockstep_batches(
        adapter, kernel, states, plan, steps=500, to_adapter=lambda a: 1.0 if a > 0.0 else 0.0
    )


def test_from_gymnasium_discrete_actions_must_be_integers() -> None:
    adapter = from_gymnasium("CartPole-v1")
    states = adapter.initial_states("gym-seeds:0")
    message = r"^action must be an integer for a Discrete space, got 0\.5$"
    with pytest.raises(SpecError, match=message):
        adapter.step(states, np.array([0.5]))


def test_from_gymnasium_state_rows_record_the_float32_flag() -> None:
    adapter = from_gymnasium("MountainCarContinuous-v0", goal=True)
    (start,) = adapter.initial_states("gym-seeds:0")
    assert start[2] == 0.0  # reset holds float64
    stepped = adapter.step(start[None], np.array([0.5]))
    assert stepped.states[0, 2] == 1.0  # every step holds float32


# --- from_gymnasium errors --------------------------------------------------


class _TinyEnv(gymnasium.Env[np.ndarray, np.ndarray]):
    """A minimal valid gymnasium environment; ``kind`` decides what it lacks."""

    def __init__(self, kind: str) -> None:
        self.kind = kind
        self.observation_space = gymnasium.spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        action_shape = (2,) if kind == "wide-action" else (1,)
        self.action_space = gymnasium.spaces.Box(-1.0, 1.0, shape=action_shape, dtype=np.float32)
        if kind == "integer-state":
            self.state = np.zeros(1, dtype=np.int64)
        elif kind == "wide-action":
            self.state = np.zeros(1)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        return np.zeros(1, dtype=np.float32), {}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        return np.zeros(1, dtype=np.float32), 0.0, False, False, {}


TINY_IDS = {
    "stateless": "romanesco-tests/Stateless-v0",
    "integer-state": "romanesco-tests/IntegerState-v0",
    "wide-action": "romanesco-tests/WideAction-v0",
}


def tiny_id(kind: str) -> str:
    gym_id = TINY_IDS[kind]
    if gym_id not in gymnasium.registry:
        gymnasium.register(
            id=gym_id, entry_point=_TinyEnv, max_episode_steps=10, kwargs={"kind": kind}
        )
    return gym_id


def test_from_gymnasium_unknown_id() -> None:
    with pytest.raises(SpecError, match=r"^env 'NoSuchEnv-v0' is not a gymnasium environment: "):
        from_gymnasium("NoSuchEnv-v0")


@pytest.mark.parametrize(
    ("kind", "message"),
    [
        ("stateless", "its unwrapped environment has no 'state' attribute to set"),
        ("integer-state", "its state must be float32 or float64, got int64"),
        ("wide-action", "actions must be a Box of shape (1,) or Discrete, got Box("),
    ],
)
def test_from_gymnasium_refuses_what_it_cannot_drive(kind: str, message: str) -> None:
    gym_id = tiny_id(kind)
    with pytest.raises(SpecError) as raised:
        from_gymnasium(gym_id)
    assert str(raised.value).startswith(f"env {gym_id!r} cannot be adapted: {message}")
