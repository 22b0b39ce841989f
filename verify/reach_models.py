"""Affine models of the environments' steps, operation for operation.

Each model mirrors its kernel in :mod:`romanesco.envs` (the same operations
in the same order, float32 roundings where the kernel rounds), over
:class:`~romanesco.verify._interval_affine.Affine` forms instead of floats,
so that every value the kernel can compute from a state of the set lies in
the model's result. Comparisons are three-valued: ``True`` or ``False`` when
they hold for none or every value of the set, ``None`` when the set
straddles them; a branch that may go either way takes the hull of both
outcomes.

Every constant comes from the environment's params object (the kernel's
own ``p``), never a copy of it; ``tests/verify/test_reach_models.py`` checks
each model's containment of the exact kernel on at least 10,000 random
states and actions per environment, clipping, walls and wrapping included.
The reward of a step is enclosed as well (:attr:`ReachModel.reward`), for
the return properties.

An environment declares its model by name (``reach_model = "module:function"``
on its class); :func:`reach_model` builds it from the environment, whose
params give every constant.

Examples
--------
>>> import numpy as np
>>> from romanesco.envs import make
>>> from romanesco.verify._interval_affine import Affine
>>> env = make("broccoli/mcc")
>>> model = reach_model(env)
>>> state = [Affine.constant(-0.5), Affine.constant(0.0)]
>>> after, done = model.step(state, 1.0)
>>> exact = env.step(env.initial_states("list:-0.5,0"), np.array([1.0])).states[0, 0]
>>> bool(after[0].bounds()[0] <= exact <= after[0].bounds()[1])
True
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial

from romanesco.envs import ENVIRONMENTS, Environment, KernelEnvironment
from romanesco.envs.broccoli import BroccoliMountainCarParams, BroccoliPendulumParams
from romanesco.envs.cartpole import CartPoleParams
from romanesco.envs.kernel import BROCCOLI_TOLERANCE, pow32, pow64
from romanesco.envs.mountain_car import MountainCarParams
from romanesco.envs.pendulum import PendulumParams, angle_normalize
from romanesco.errors import SpecError

from ._interval import cos_bounds, f32, f32_bounds, sin_bounds
from ._interval_affine import (
    Affine,
    add,
    add_const,
    clip,
    cos,
    div,
    div_const,
    hull,
    mul,
    mul_const,
    round32,
    sin,
    sub,
    sub_const,
)

__all__ = [
    "Bounds",
    "ReachModel",
    "State",
    "Tri",
    "at_least",
    "below",
    "both",
    "broccoli_cartpole",
    "broccoli_mountain_car",
    "broccoli_pendulum",
    "cartpole_continuous",
    "either",
    "mountain_car_continuous",
    "pendulum",
    "reach_model",
]

State = list[Affine]
#: ``(lo, hi)`` of one value over a set.
Bounds = tuple[float, float]
#: A three-valued truth: True, False, or None for "it depends on the point of the set".
Tri = bool | None


def at_least(x: Affine, value: float) -> Tri:
    """``x >= value`` over the set."""
    lo, hi = x.bounds()
    if lo >= value:
        return True
    if hi < value:
        return False
    return None


def below(x: Affine, value: float) -> Tri:
    """``x < value`` over the set."""
    result = at_least(x, value)
    return None if result is None else not result


def above(x: Affine, value: float) -> Tri:
    """``x > value`` over the set."""
    lo, hi = x.bounds()
    if lo > value:
        return True
    if hi <= value:
        return False
    return None


def at_most(x: Affine, value: float) -> Tri:
    """``x <= value`` over the set."""
    result = above(x, value)
    return None if result is None else not result


def both(a: Tri, b: Tri) -> Tri:
    """Three-valued ``and``."""
    if a is False or b is False:
        return False
    if a is True and b is True:
        return True
    return None


def either(a: Tri, b: Tri) -> Tri:
    """Three-valued ``or``."""
    if a is True or b is True:
        return True
    if a is False and b is False:
        return False
    return None


@dataclass(frozen=True, slots=True)
class ReachModel:
    """An environment's step, observation and start over affine sets.

    ``step(state, action) -> (state, terminated)`` and ``observe(state) ->
    bounds of each feature``; ``start(state) -> terminated`` says whether an initial state
    already ends the episode. ``scales`` are typical magnitudes of the state
    variables, for deciding when a set has grown too wide to be useful.

    ``reward(state, action, after) -> (if_continuing, if_terminating)``
    encloses the reward of the step from ``state`` to ``after`` (the forms
    :attr:`step` returned, before any renormalisation) as the kernel
    computes it, for the states of the set whose step does not end the
    episode and for those whose step does. ``start_returns`` are the
    kernel's initial returns of a state that does not and of one that does
    end the episode at once. ``float32_after_step`` says that every state
    after a step is a pair of float32 values (MountainCar's storage), which
    makes the states of a bounded set finitely many. ``runs`` names the
    state column in which the step is monotone for fixed other columns
    (MountainCar's velocity: every operation of its step is monotone in it,
    for one action), so that a run of consecutive floats of it steps to a
    run bounded by the kernel's values at its ends; None when no column is.
    """

    step: Callable[[State, float], tuple[State, Tri]]
    observe: Callable[[State], list[Bounds]]
    start: Callable[[State], Tri]
    scales: tuple[float, ...]
    reward: Callable[[State, float, State], tuple[Bounds, Bounds]]
    start_returns: tuple[float, float]
    float32_after_step: bool = False
    runs: int | None = None


def _never(state: State) -> Tri:
    return False


def _identity(state: State) -> list[Bounds]:
    return [x.bounds() for x in state]


def _rounded(state: State) -> list[Bounds]:
    return [f32_bounds(*x.bounds()) for x in state]


# --- MountainCarContinuous-v0 -------------------------------------------------


def _mc_step(p: MountainCarParams, state: State, action: float) -> tuple[State, Tri]:
    position, velocity, flag = state
    stored32 = flag.center != 0.0
    a = f32(action)
    angle = round32(mul_const(position, 3.0)) if stored32 else mul_const(position, 3.0)
    c = mul_const(cos(angle), p.gravity)
    if a > p.max_action:
        change = sub_const(p.max_action * p.power, c)
    elif a < p.min_action:
        change = sub_const(p.min_action * p.power, c)
    else:
        change = round32(sub_const(f32(a * f32(p.power)), round32(c)))
    if stored32:
        velocity = round32(add(velocity, round32(change)))
        speed = f32(p.max_speed)
        velocity = clip(velocity, -speed, speed)
        position = round32(add(position, velocity))
        low = f32(p.min_position)
        position = clip(position, low, f32(p.max_position))
        goal = f32(p.goal_position)
        rounded = False
    else:
        velocity = clip(add(velocity, change), -p.max_speed, p.max_speed)
        position = clip(add(position, velocity), p.min_position, p.max_position)
        low = p.min_position
        goal = p.goal_position
        rounded = True
    # if position == low and velocity < 0: velocity = 0
    wall = both(at_most(position, low), below(velocity, 0.0))
    if wall is True:
        velocity = Affine.constant(0.0)
    elif wall is None:
        velocity = hull(velocity, 0.0)
    terminated = both(at_least(position, goal), at_least(velocity, p.goal_velocity))
    if rounded:  # the float32 branch's values are float32 already
        position, velocity = round32(position), round32(velocity)
    return [position, velocity, Affine.constant(1.0)], terminated


def _mc_observe(state: State) -> list[Bounds]:
    return [f32_bounds(*state[0].bounds()), f32_bounds(*state[1].bounds())]


def _mc_reward(
    p: MountainCarParams, state: State, action: float, after: State
) -> tuple[Bounds, Bounds]:
    # The kernel's own expression: it depends on the action and the goal flag only.
    cost = pow64(f32(action), p.pow_two) * p.action_cost
    moving, reached = 0.0 - cost, p.goal_reward - cost
    return (moving, moving), (reached, reached)


# --- broccoli/mcc -------------------------------------------------------------


def _bmc_step(p: BroccoliMountainCarParams, state: State, action: float) -> tuple[State, Tri]:
    x, v = state
    v = sub(add_const(v, p.power * action), mul_const(cos(mul_const(x, 3.0)), p.gravity))
    v = clip(v, -p.max_speed, p.max_speed)
    x = clip(add(x, v), p.min_position, p.max_position)
    wall = both(at_most(x, p.min_position), below(v, 0.0))
    if wall is True:
        v = Affine.constant(0.0)
    elif wall is None:
        v = hull(v, 0.0)
    return [x, v], at_least(x, p.goal_position)


def _bmc_start(p: BroccoliMountainCarParams, state: State) -> Tri:
    return at_least(state[0], p.goal_position)


def _bmc_reward(
    p: BroccoliMountainCarParams, state: State, action: float, after: State
) -> tuple[Bounds, Bounds]:
    moving = -p.action_cost * (action * action)
    reached = moving + p.goal_reward
    return (moving, moving), (reached, reached)


# --- Pendulum-v1 --------------------------------------------------------------


def _pen_step(p: PendulumParams, state: State, action: float) -> tuple[State, Tri]:
    th, thdot = state
    u = min(max(f32(action), -p.max_torque), p.max_torque)
    gravity = 3 * p.g / (2 * p.l)
    torque = f32(3.0 / (p.m * p.l**2) * u)
    acceleration = add_const(mul_const(sin(th), gravity), torque)
    newthdot = add(thdot, mul_const(acceleration, p.dt))
    newthdot = clip(newthdot, -p.max_speed, p.max_speed)
    return [add(th, mul_const(newthdot, p.dt)), newthdot], False


def _square_bounds(lo: float, hi: float, square: Callable[[float], float]) -> Bounds:
    """``square(x)`` over ``[lo, hi]`` for a ``square`` monotone in ``|x|`` (a rounded x^2)."""
    least = 0.0 if lo <= 0.0 <= hi else min(abs(lo), abs(hi))
    return square(least), square(max(abs(lo), abs(hi)))


def _pen_reward(
    p: PendulumParams, state: State, action: float, after: State
) -> tuple[Bounds, Bounds]:
    # costs = n^2 + c thdot^2 + torque, each step rounded and monotone in its
    # operands: the kernel's own expression on the least and the greatest
    # operands bounds its value on every state of the set.
    lo, hi = state[0].bounds()
    if -math.pi <= lo and hi < math.pi:
        # No wrap: angle_normalize is fl(fl(th + pi) - pi), monotone in th.
        angle = (angle_normalize(lo), angle_normalize(hi))
    else:
        angle = (-math.pi, math.pi)
    u = min(max(f32(action), -p.max_torque), p.max_torque)
    torque = f32(f32(p.torque_cost) * pow32(u, p.pow_two))
    a_lo, a_hi = _square_bounds(*angle, lambda x: pow64(x, p.pow_two))
    s_lo, s_hi = _square_bounds(*state[1].bounds(), lambda x: pow64(x, p.pow_two))
    low = a_lo + p.speed_cost * s_lo + torque
    high = a_hi + p.speed_cost * s_hi + torque
    return (-high, -low), (-high, -low)


def _pen_observe(state: State) -> list[Bounds]:
    theta = state[0].bounds()
    return [
        f32_bounds(*cos_bounds(*theta)),
        f32_bounds(*sin_bounds(*theta)),
        f32_bounds(*state[1].bounds()),
    ]


# --- broccoli/penc ------------------------------------------------------------


def _within(x: Affine, low: float, high: float) -> Tri:
    """Broccoli's ``low <= x <= high`` with 1e-6 slack on each side (``within``)."""
    lo, hi = x.bounds()

    def near(bound: float) -> Tri:
        # fl(x - bound) is monotone in x, so its range is [fl(lo - bound), fl(hi - bound)].
        d_lo, d_hi = lo - bound, hi - bound
        if d_lo >= BROCCOLI_TOLERANCE or d_hi <= -BROCCOLI_TOLERANCE:
            return False
        if d_lo > -BROCCOLI_TOLERANCE and d_hi < BROCCOLI_TOLERANCE:
            return True
        return None

    return both(either(above(x, low), near(low)), either(below(x, high), near(high)))


def _fmod(x: Affine, divisor: float) -> Affine:
    """The kernel's ``fmod`` for ``|x| < 2 divisor`` (its exact fast path)."""
    lo, hi = x.bounds()
    if -divisor < lo and hi < divisor:
        return x
    if divisor <= lo and hi < 2.0 * divisor:
        return add_const(x, -divisor)
    if -2.0 * divisor < lo and hi <= -divisor:
        return add_const(x, divisor)
    if -2.0 * divisor < lo and hi < 2.0 * divisor:
        # Straddles a wrap: the hull of the pieces' values.
        pieces = []
        if lo < divisor and hi > -divisor:
            pieces.append((max(lo, -divisor), min(hi, divisor)))
        if hi >= divisor:
            pieces.append(add_const(Affine.interval(divisor, hi), -divisor).bounds())
        if lo <= -divisor:
            pieces.append(add_const(Affine.interval(lo, -divisor), divisor).bounds())
        return Affine.interval(min(p[0] for p in pieces), max(p[1] for p in pieces))
    raise OverflowError("an angle left the range the model wraps (|x| < 4 pi)")


def _bpen_at_goal(p: BroccoliPendulumParams, theta: Affine, w: Affine) -> Tri:
    return both(
        _within(theta, -p.goal_angle, p.goal_angle), _within(w, -p.goal_speed, p.goal_speed)
    )


def _bpen_step(p: BroccoliPendulumParams, state: State, action: float) -> tuple[State, Tri]:
    theta, w = state
    push = add_const(mul_const(sin(theta), p.gravity_term), p.torque_term * action)
    w_next = add(w, mul_const(push, p.dt))
    w = clip(w_next, -p.max_speed, p.max_speed)
    theta_next = add(theta, mul_const(w_next, p.dt))
    theta_next = add_const(_fmod(add_const(theta_next, math.pi), 2.0 * math.pi), -math.pi)
    return [theta_next, w], _bpen_at_goal(p, theta_next, w)


def _bpen_start(p: BroccoliPendulumParams, state: State) -> Tri:
    return _bpen_at_goal(p, state[0], state[1])


def _bpen_reward(
    p: BroccoliPendulumParams, state: State, action: float, after: State
) -> tuple[Bounds, Bounds]:
    # cost = theta'^2 + c (theta' - theta)^2 + k u: monotone in the squares'
    # operands, so the kernel's expression at their extremes bounds it. The
    # change's form keeps the correlation of theta' and theta (same symbols).
    theta = after[0].bounds()
    change = sub(after[0], state[0]).bounds()
    t_lo, t_hi = _square_bounds(*theta, lambda x: x * x)
    c_lo, c_hi = _square_bounds(*change, lambda x: x * x)
    torque = p.torque_cost * action
    low = t_lo + p.speed_cost * c_lo + torque
    high = t_hi + p.speed_cost * c_hi + torque
    return (-high, -low), (-high, -low)


# --- cart-pole ----------------------------------------------------------------


def _cartpole_dynamics(state: State, force: float, p: CartPoleParams) -> State:
    x, x_dot, theta, theta_dot = state
    total_mass = p.masspole + p.masscart
    polemass_length = p.masspole * p.length
    costheta = cos(theta)
    sintheta = sin(theta)
    push = mul(mul_const(mul(theta_dot, theta_dot), polemass_length), sintheta)
    temp = div_const(add_const(push, force), total_mass)
    numerator = sub(mul_const(sintheta, p.gravity), mul(costheta, temp))
    squared = div_const(mul_const(mul(costheta, costheta), p.masspole), total_mass)
    denominator = mul_const(sub_const(4.0 / 3.0, squared), p.length)
    thetaacc = div(numerator, denominator)
    xacc = sub(temp, div_const(mul(mul_const(thetaacc, polemass_length), costheta), total_mass))
    return [
        add(x, mul_const(x_dot, p.tau)),
        add(x_dot, mul_const(xacc, p.tau)),
        add(theta, mul_const(theta_dot, p.tau)),
        add(theta_dot, mul_const(thetaacc, p.tau)),
    ]


def _cp_reward(state: State, action: float, after: State) -> tuple[Bounds, Bounds]:
    return (1.0, 1.0), (1.0, 1.0)


def _cpc_reward(state: State, action: float, after: State) -> tuple[Bounds, Bounds]:
    return (1.0, 1.0), (0.0, 0.0)


def _cp_step(p: CartPoleParams, state: State, action: float) -> tuple[State, Tri]:
    force = p.force_mag * min(max(f32(action), -1.0), 1.0)
    out = _cartpole_dynamics(state, force, p)
    limit = p.theta_threshold_radians
    outside = either(
        either(below(out[0], -p.x_threshold), above(out[0], p.x_threshold)),
        either(below(out[2], -limit), above(out[2], limit)),
    )
    return out, outside


def _cpc_inside(p: CartPoleParams, state: State) -> Tri:
    limit = p.theta_threshold_radians
    return both(_within(state[0], -p.x_threshold, p.x_threshold), _within(state[2], -limit, limit))


def _not(value: Tri) -> Tri:
    return None if value is None else not value


def _cpc_step(p: CartPoleParams, state: State, action: float) -> tuple[State, Tri]:
    out = _cartpole_dynamics(state, p.force_mag * action, p)
    return out, _not(_cpc_inside(p, out))


def _cpc_start(p: CartPoleParams, state: State) -> Tri:
    return _not(_cpc_inside(p, state))


# How wide a set may grow before it is hopeless: the ranges the dynamics live in.
def _widths(env: KernelEnvironment) -> tuple[float, ...]:
    return tuple(hi - lo for lo, hi in env.spec.ranges)


def mountain_car_continuous(env: KernelEnvironment) -> ReachModel:
    """The model of ``MountainCarContinuous-v0`` (its float32 storage included)."""
    p = env.params
    return ReachModel(
        partial(_mc_step, p), _mc_observe, _never, (*_widths(env), 1.0), partial(_mc_reward, p),
        (0.0, 0.0), float32_after_step=True, runs=1,
    )  # fmt: skip


def broccoli_mountain_car(env: KernelEnvironment) -> ReachModel:
    """The model of ``broccoli/mcc``."""
    p = env.params
    return ReachModel(
        partial(_bmc_step, p), _identity, partial(_bmc_start, p), _widths(env),
        partial(_bmc_reward, p), (0.0, p.goal_reward),
    )  # fmt: skip


def pendulum(env: KernelEnvironment) -> ReachModel:
    """The model of ``Pendulum-v1``."""
    p = env.params
    return ReachModel(
        partial(_pen_step, p), _pen_observe, _never, (2 * math.pi, 2 * p.max_speed),
        partial(_pen_reward, p), (0.0, 0.0),
    )  # fmt: skip


def broccoli_pendulum(env: KernelEnvironment) -> ReachModel:
    """The model of ``broccoli/penc``."""
    p = env.params
    return ReachModel(
        partial(_bpen_step, p), _identity, partial(_bpen_start, p),
        (2 * math.pi, 2 * p.max_speed), partial(_bpen_reward, p),
        (p.initial_return, p.initial_return),
    )  # fmt: skip


def _cartpole_scales(p: CartPoleParams) -> tuple[float, ...]:
    return (p.x_threshold, 1.0, p.theta_threshold_radians, 1.0)


def cartpole_continuous(env: KernelEnvironment) -> ReachModel:
    """The model of ``CartPoleContinuous-v1``."""
    p = env.params
    return ReachModel(
        partial(_cp_step, p), _rounded, _never, _cartpole_scales(p), _cp_reward, (0.0, 0.0)
    )


def broccoli_cartpole(env: KernelEnvironment) -> ReachModel:
    """The model of ``broccoli/cpc``."""
    p = env.params
    return ReachModel(
        partial(_cpc_step, p), _identity, partial(_cpc_start, p), _cartpole_scales(p),
        _cpc_reward, (1.0, 0.0),
    )  # fmt: skip


def reach_model(env: Environment) -> ReachModel:
    """The model of ``env`` that its class declares (``reach_model = "module:function"``).

    Raises
    ------
    SpecError
        When ``env`` declares none.

    Examples
    --------
    >>> from romanesco.envs import make
    >>> reach_model(make("broccoli/mcc")).start_returns
    (0.0, 100.0)
    """
    reference = getattr(env, "reach_model", None)
    if not isinstance(reference, str):
        known = ", ".join(env_id for env_id, cls in ENVIRONMENTS.items() if cls.reach_model)
        raise SpecError(f"env: verify reach supports {known}, got {env.spec.id!r}")
    module, _, name = reference.partition(":")
    factory: Callable[[Environment], ReachModel] = getattr(importlib.import_module(module), name)
    return factory(env)
