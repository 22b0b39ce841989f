"""The paper's environments, quirk by quirk, against steps computed by hand.

Every expected value is written out below in plain Python float arithmetic,
following DESIGN section 3.2 operation by operation; none comes from a kernel.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from romanesco.envs import make

from .strategies import assert_bits_equal

TWELVE_DEGREES = 12 * 2 * math.pi / 360


def step_one(env_id: str, state: list[float], action: float) -> tuple[list[float], float, bool]:
    result = make(env_id).step(np.array([state]), np.array([action]))
    return result.states[0].tolist(), float(result.rewards[0]), bool(result.terminated[0])


def check_step(
    env_id: str,
    state: list[float],
    action: float,
    expected: tuple[list[float], float, bool],
) -> None:
    """One step of both the compiled and the plain kernel equals ``expected`` bit for bit."""
    for compiled in (True, False):
        result = make(env_id, compiled=compiled).step(np.array([state]), np.array([action]))
        where = f"{env_id} (compiled={compiled}) from {state!r} with {action!r}"
        assert_bits_equal(result.states[0], expected[0], f"state, {where}")
        assert_bits_equal(result.rewards[0], expected[1], f"reward, {where}")
        assert bool(result.terminated[0]) is expected[2], f"terminated, {where}"


# --- broccoli/mcc -----------------------------------------------------------


def test_mcc_velocity_beyond_gymnasiums_limit_is_kept() -> None:
    x, v, a = 0.0, 0.1, 1.0
    v_new = v + 0.001 * a - 0.0025 * math.cos(3.0 * x)
    assert 0.07 < v_new < 0.7  # gymnasium would clamp this to 0.07
    x_new = x + v_new
    check_step("broccoli/mcc", [x, v], a, ([x_new, v_new], -0.1 * (a * a), False))


@pytest.mark.parametrize(
    ("x", "v", "a", "limit"), [(-0.5, 0.75, 1.0, 0.7), (0.3, -0.75, -1.0, -0.7)]
)
def test_mcc_velocity_is_clamped_at_0_7(x: float, v: float, a: float, limit: float) -> None:
    v_new = v + 0.001 * a - 0.0025 * math.cos(3.0 * x)
    assert abs(v_new) > 0.7
    check_step("broccoli/mcc", [x, v], a, ([x + limit, limit], -0.1 * (a * a), False))


def test_mcc_left_wall_stops_the_car() -> None:
    x, v, a = -1.15, -0.1, -1.0
    v_new = v + 0.001 * a - 0.0025 * math.cos(3.0 * x)
    assert x + v_new < -1.2 and v_new < 0.0
    # x is clamped to -1.2 and the negative velocity becomes (positive) zero.
    check_step("broccoli/mcc", [x, v], a, ([-1.2, 0.0], -0.1 * (a * a), False))


def test_mcc_leaves_the_left_wall_with_positive_velocity() -> None:
    x, v, a = -1.2, 0.0, 1.0
    v_new = v + 0.001 * a - 0.0025 * math.cos(3.0 * x)
    assert v_new > 0.0
    check_step("broccoli/mcc", [x, v], a, ([x + v_new, v_new], -0.1 * (a * a), False))


@pytest.mark.parametrize(
    ("x", "reached"),
    [(0.45, True), (math.nextafter(0.45, 0.0), False), (0.45 - 5e-7, False), (0.5, True)],
)
def test_mcc_goal_is_a_plain_comparison(x: float, reached: bool) -> None:
    # This velocity cancels gravity exactly, so the car stays at x; no 1e-6
    # tolerance applies (0.45 - 5e-7 would pass Broccoli's interval test).
    v, a = 0.0025 * math.cos(3.0 * x), 0.0
    v_new = v + 0.001 * a - 0.0025 * math.cos(3.0 * x)
    assert v_new == 0.0
    reward = -0.1 * (a * a)  # -0.0: a sum of -0.1 a^2 terms
    if reached:
        reward += 100.0
    check_step("broccoli/mcc", [x, v], a, ([x + v_new, v_new], reward, reached))


def test_mcc_goal_ignores_the_velocity() -> None:
    x, v, a = 0.5, -0.01, 0.5  # gymnasium's goal also needs velocity >= 0
    v_new = v + 0.001 * a - 0.0025 * math.cos(3.0 * x)
    assert v_new < 0.0 and x + v_new >= 0.45
    check_step("broccoli/mcc", [x, v], a, ([x + v_new, v_new], -0.1 * (a * a) + 100.0, True))


def test_mcc_start_at_goal_returns_100() -> None:
    states = np.array([[0.45, 0.0], [0.6, -0.3], [math.nextafter(0.45, 0.0), 0.07], [-0.5, 0.0]])
    for compiled in (True, False):
        returns, terminated = make("broccoli/mcc", compiled=compiled).start(states)
        assert_bits_equal(returns, [100.0, 100.0, 0.0, 0.0], "initial returns")
        assert terminated.tolist() == [True, True, False, False]


# --- broccoli/penc ----------------------------------------------------------


def penc_by_hand(theta: float, w: float, u: float) -> tuple[float, float, float]:
    """(theta', w', reward) of one step, written out from DESIGN section 3.2."""
    w_next = w + (15.0 * math.sin(theta) + 3.0 * u) * 0.05
    theta_next = theta + 0.05 * w_next  # the unclamped w'
    theta_next = math.fmod(theta_next + math.pi, 2.0 * math.pi) - math.pi  # C fmod
    change = theta_next - theta
    reward = -(theta_next * theta_next + 0.1 * (change * change) + 0.01 * u)
    return theta_next, min(max(w_next, -8.0), 8.0), reward


def test_penc_wrap_keeps_the_sign_of_the_dividend() -> None:
    theta, w, u = -3.1, -8.0, 0.0
    w_next = w + (15.0 * math.sin(theta) + 3.0 * u) * 0.05
    dividend = theta + 0.05 * w_next + math.pi
    assert dividend < 0.0
    wrapped = math.fmod(dividend, 2.0 * math.pi) - math.pi
    assert wrapped < -math.pi  # C fmod: stays below -pi
    assert dividend % (2.0 * math.pi) - math.pi > 0.0  # a floor modulo would wrap it
    change = wrapped - theta
    reward = -(wrapped * wrapped + 0.1 * (change * change) + 0.01 * u)
    check_step("broccoli/penc", [theta, w], u, ([wrapped, -8.0], reward, False))


def test_penc_wraps_above_pi() -> None:
    theta, w, u = 3.1, 8.0, 1.0
    theta_next, w_new, reward = penc_by_hand(theta, w, u)
    assert theta_next < 0.0 and w_new == 8.0
    check_step("broccoli/penc", [theta, w], u, ([theta_next, w_new], reward, False))


def test_penc_angle_moves_with_the_unclamped_velocity() -> None:
    theta, w, u = 0.5, 7.9, 2.0
    w_next = w + (15.0 * math.sin(theta) + 3.0 * u) * 0.05
    assert w_next > 8.0
    theta_next = math.fmod(theta + 0.05 * w_next + math.pi, 2.0 * math.pi) - math.pi
    clamped_move = math.fmod(theta + 0.05 * 8.0 + math.pi, 2.0 * math.pi) - math.pi
    assert theta_next != clamped_move
    change = theta_next - theta
    reward = -(theta_next * theta_next + 0.1 * (change * change) + 0.01 * u)
    check_step("broccoli/penc", [theta, w], u, ([theta_next, 8.0], reward, False))


@pytest.mark.parametrize("u", [-2.0, -0.5, 1.5])
def test_penc_reward_charges_u_itself_not_u_squared(u: float) -> None:
    theta, w = 0.3, 0.2
    w_next = w + (15.0 * math.sin(theta) + 3.0 * u) * 0.05
    theta_next = math.fmod(theta + 0.05 * w_next + math.pi, 2.0 * math.pi) - math.pi
    change = theta_next - theta
    reward = -(theta_next * theta_next + 0.1 * (change * change) + 0.01 * u)
    squared = -(theta_next * theta_next + 0.1 * (change * change) + 0.01 * (u * u))
    assert reward != squared
    check_step("broccoli/penc", [theta, w], u, ([theta_next, w_next], reward, False))


def test_penc_start_returns_10000_and_the_goal_flag() -> None:
    states = np.array([[0.5, 0.0], [0.05, -0.05], [0.0, 1.0]])
    for compiled in (True, False):
        returns, terminated = make("broccoli/penc", compiled=compiled).start(states)
        assert_bits_equal(returns, [10000.0, 10000.0, 10000.0], "initial returns")
        assert terminated.tolist() == [False, True, False]


TOLERANCE_CASES = [
    (0.1 + 0.9e-6, True),
    (0.1 + 1.1e-6, False),
    (-0.1 - 0.9e-6, True),
    (-0.1 - 1.1e-6, False),
]


@pytest.mark.parametrize(("value", "inside"), TOLERANCE_CASES)
def test_penc_goal_tolerance_at_start(value: float, inside: bool) -> None:
    env = make("broccoli/penc")
    _, terminated = env.start(np.array([[value, 0.0], [0.0, value]]))
    assert terminated.tolist() == [inside, inside]


@pytest.mark.parametrize(("value", "inside"), TOLERANCE_CASES)
def test_penc_goal_tolerance_on_the_angle_after_a_step(value: float, inside: bool) -> None:
    # w cancels gravity exactly, so w' = 0 and theta stays at value (up to the wrap).
    theta, u = value, 0.0
    w = -((15.0 * math.sin(theta) + 3.0 * u) * 0.05)
    theta_next, w_new, reward = penc_by_hand(theta, w, u)
    assert w_new == 0.0 and abs(theta_next - value) < 1e-15
    check_step("broccoli/penc", [theta, w], u, ([theta_next, w_new], reward, inside))


@pytest.mark.parametrize(("value", "inside"), TOLERANCE_CASES)
def test_penc_goal_tolerance_on_the_velocity_after_a_step(value: float, inside: bool) -> None:
    # At theta = 0 gravity vanishes and u = 0 keeps w' = w exactly.
    theta, w, u = 0.0, value, 0.0
    theta_next, w_new, reward = penc_by_hand(theta, w, u)
    assert w_new == value and abs(theta_next) < 0.01
    check_step("broccoli/penc", [theta, w], u, ([theta_next, w_new], reward, inside))


# --- broccoli/cpc -----------------------------------------------------------


def cartpole_by_hand(state: list[float], force: float) -> list[float]:
    """CartPole-v1's Euler step: gravity 9.8, cart 1.0, pole 0.1, half-length 0.5."""
    x, x_dot, theta, theta_dot = state
    total_mass = 0.1 + 1.0
    polemass_length = 0.1 * 0.5
    cos, sin = math.cos(theta), math.sin(theta)
    temp = (force + polemass_length * (theta_dot * theta_dot) * sin) / total_mass
    thetaacc = (9.8 * sin - cos * temp) / (0.5 * (4.0 / 3.0 - 0.1 * (cos * cos) / total_mass))
    xacc = temp - polemass_length * thetaacc * cos / total_mass
    tau = 0.02
    return [
        x + tau * x_dot,
        x_dot + tau * xacc,
        theta + tau * theta_dot,
        theta_dot + tau * thetaacc,
    ]


@pytest.mark.parametrize("a", [2.0, -3.5, 0.3, 1.0])
def test_cpc_force_is_ten_times_the_action_unclipped(a: float) -> None:
    state = [0.0, 0.1, 0.02, -0.1]
    expected = cartpole_by_hand(state, 10.0 * a)
    check_step("broccoli/cpc", state, a, (expected, 1.0, False))
    if abs(a) > 1.0:
        assert expected != cartpole_by_hand(state, 10.0 * math.copysign(1.0, a))
        # The gymnasium-faithful variant clips instead.
        clipped = step_one("CartPoleContinuous-v1", state, a)
        assert clipped == step_one("CartPoleContinuous-v1", state, math.copysign(1.0, a))
        assert clipped[0] != expected


@pytest.mark.parametrize("state", [[0.0, 0.0, 0.1, 1.3], [0.5, -0.2, -0.15, -0.9]])
def test_cpc_without_force_has_the_cartpole_physics(state: list[float]) -> None:
    # With no force to absorb it, the rounding of theta_dot^2 shows in every variable.
    expected = cartpole_by_hand(state, 0.0)
    check_step("broccoli/cpc", state, 0.0, (expected, 1.0, False))
    check_step("CartPoleContinuous-v1", state, 0.0, (expected, 1.0, False))


TERMINATION_CASES = [
    ([2.4 + 0.9e-6, 0.0, 0.0, 0.0], True),
    ([2.4 + 1.1e-6, 0.0, 0.0, 0.0], False),
    ([-2.4 - 0.9e-6, 0.0, 0.0, 0.0], True),
    ([-2.4 - 1.1e-6, 0.0, 0.0, 0.0], False),
    ([0.0, 0.0, TWELVE_DEGREES + 0.9e-6, 0.0], True),
    ([0.0, 0.0, TWELVE_DEGREES + 1.1e-6, 0.0], False),
    ([0.0, 0.0, -TWELVE_DEGREES - 0.9e-6, 0.0], True),
    ([0.0, 0.0, -TWELVE_DEGREES - 1.1e-6, 0.0], False),
]


@pytest.mark.parametrize(("state", "inside"), TERMINATION_CASES)
def test_cpc_termination_tolerance_after_a_step(state: list[float], inside: bool) -> None:
    # With zero velocities x and theta do not move in one Euler step.
    expected = cartpole_by_hand(state, 10.0 * 0.0)
    assert (expected[0], expected[2]) == (state[0], state[2])
    check_step("broccoli/cpc", state, 0.0, (expected, 1.0 if inside else 0.0, not inside))
    # gymnasium's CartPole has no tolerance: every one of these ends its episode.
    assert step_one("CartPoleContinuous-v1", state, 0.0)[2] is True


@pytest.mark.parametrize(("state", "inside"), TERMINATION_CASES)
def test_cpc_start_counts_a_valid_initial_state(state: list[float], inside: bool) -> None:
    for compiled in (True, False):
        returns, terminated = make("broccoli/cpc", compiled=compiled).start(np.array([state]))
        assert_bits_equal(returns, [1.0 if inside else 0.0], "initial return")
        assert terminated.tolist() == [not inside]


def test_cpc_score_counts_the_states_visited_before_termination() -> None:
    env = make("broccoli/cpc")
    states = np.array([[0.0, 0.0, 0.05, 0.0]])
    returns, _ = env.start(states)
    score, visited = float(returns[0]), 1
    while True:
        result = env.step(states, np.array([-1.0]))  # pushes the pole over
        states = result.states
        score += float(result.rewards[0])
        if result.terminated[0]:
            break
        visited += 1
    assert 1 < visited < 100
    assert score == visited
