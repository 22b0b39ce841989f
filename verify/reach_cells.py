"""Cart-pole proofs over a grid of angle cells: an invariant of the pole, a bound on the cart.

A cart-pole tree that reads only the pole's angle and angular velocity
closes a loop in which ``(theta, theta_dot)`` evolves on its own: the
step's ``thetaacc`` and ``xacc`` depend on the angle, the angular velocity
and the force, never on ``x`` or ``x_dot``. Bang-bang trees chatter on
their thresholds at every step, and this loop is chaotic (two starts
``1e-6`` apart are ``0.02`` apart in angle after 100 steps), so a set of
states pushed through it forks at every step and grows; no set pushed for
500 steps stays narrow. The argument here does not follow sets:

1. **The pole's cells.** The plane of ``(theta, theta_dot)`` is cut into a
   grid of cells (``2**-resolution`` wide in the angle, eight times that
   in the angular velocity, their edges exact floats). For every cell and
   every leaf its float32 observations may reach, the step's image of the
   cell is enclosed with interval arithmetic, every ``+ - * /`` rounded
   outward (which also encloses the kernel's own rounded operation, as
   rounding to nearest is monotone) and libm's ``cos``/``sin`` enclosed as
   :mod:`romanesco.verify._interval` does; the cells the image meets are
   the cell's successors. The cells reached from the start cells after
   ``t`` steps hold every state the pole can be in at step ``t``. Once the
   cells reached so far are closed under the successor relation they are
   an inductive invariant: the angle stays in their hull at *every*
   horizon.
2. **The cart.** ``x`` and ``x_dot`` only integrate. With ``k = fl(2/3)``
   and ``P = x_dot + k theta_dot``, the kernel's formulas give ``P' - P =
   tau (xacc + k thetaacc)`` up to the step's roundings, and the force
   cancels from ``xacc + (2/3) thetaacc`` (it is ``g tan(theta)`` plus a
   term of order ``theta**2``): ``P`` is the loop's slow variable. With
   ``y = x + k theta``, ``y' - y = tau P`` up to roundings. So ``x(t) =
   x0 + tau t x_dot0 + Y(t) - k theta(t)``, where ``Y`` and ``Q = P -
   x_dot0`` start at ``k theta0`` and ``k theta_dot0`` and add up per
   step ``tau Q`` and ``tau (xacc + k thetaacc)``, enclosed per cell.
   Each step's float roundings (of ``x``, ``x_dot``, ``theta`` and
   ``theta_dot``, at most ``2 ulp(4)`` for the magnitudes a surviving
   state has, which the proof checks) are added outward. A forward
   dynamic programme over the cells carries the largest and the least
   ``Y`` and ``Q`` reaching each cell at each step (a maximum of sums is
   at most the sum of the maxima, so the decoupling is sound), which
   bounds ``x`` for every initial ``x0`` and ``x_dot0`` at once: the
   start box's ``(x, x_dot)`` part is decided afterwards, sub-box by
   sub-box, by the half-planes ``x0 + tau t x_dot0 <= limit - U(t)``.

The cells over-approximate, and every step the bound's path may pick any
cell the image meets (an adversary with one cell of freedom a step), so
the cart's bound grows faster than any true rollout's and a long horizon
needs fine cells; a proof that fails is ``unknown``, never a refutation.

Examples
--------
>>> from romanesco.tree import Leaf, Split
>>> tree = Split(2, 0.0, Split(3, 0.0, Leaf(-1.0), Leaf(0.0)),
...              Split(3, -0.2, Leaf(-1.0), Leaf(1.0)))
>>> bounds = pole_cells(tree, (-0.05, 0.05), (-0.05, 0.05), horizon=25, resolution=9)
>>> bounds.reason is None, bounds.closed_at is not None
(True, True)
>>> decide_cart(bounds, (-0.05, 0.05), (-0.05, 0.05)) is None
True
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Iterator
from dataclasses import dataclass
from fractions import Fraction

import numba
import numpy as np

from romanesco.envs.cartpole import CartPoleContinuous, CartPoleParams
from romanesco.envs.pendulum import Pendulum, PendulumParams
from romanesco.tree import Leaf, Node, Split

from ._interval import cos_bounds, sin_bounds
from .property import Formula
from .reach_safe import safe_over

__all__ = [
    "CellBounds",
    "PendulumCells",
    "applies",
    "decide_cart",
    "decide_pendulum",
    "pendulum_cells",
    "pole_cells",
    "x_within",
]

# k in P = x_dot + k theta_dot: any constant keeps the identities exact; 2/3
# is the one that cancels the force.
_K = 2.0 / 3.0
# Every magnitude the roundings act on while a rollout survives: |x| <= 2.4
# + tau |x_dot|, |x_dot| (checked <= _SPEED), |theta|, |theta_dot| (the grid),
# |tau xacc|, |tau thetaacc| (checked <= 1): all at most 4.
_SPEED = 3.5
_ROUNDING = 2.0 * math.ulp(4.0)
_MAX_CELLS = 6_000_000
_GRID_SLACK = 1.25  # the grid's half-widths over the start's, before any doubling
_ASPECT = 8.0  # a cell is this many times taller (theta_dot) than wide (theta)


@dataclass(frozen=True, slots=True)
class CellBounds:
    """What the cells prove about every rollout from a ``(theta, theta_dot)`` start box.

    Arrays are indexed by the step ``t = 0 .. horizon`` (those past
    ``steps`` are unset). With ``x0`` and ``x_dot0`` the start's cart
    state, ``x(t) - x0 - tau t x_dot0`` lies in ``[lower[t], upper[t]]``,
    ``x_dot(t) - x_dot0`` in ``[speed_lo[t], speed_hi[t]]``, the angle in
    ``theta[t]`` and the angular velocity in ``theta_dot[t]`` (rows of
    ``(lo, hi)``). ``steps`` is how far the bounds reach (``horizon`` when
    ``reason`` is None); ``closed_at`` the step after which the reached
    cells were closed under the step (an invariant of the pole for every
    horizon), or None; ``cells`` how many cells that invariant (or the
    cells reached) has, ``invariant`` their hull ``((theta_lo, theta_hi),
    (theta_dot_lo, theta_dot_hi))`` when closed; ``resolution`` the grid's.
    """

    horizon: int
    steps: int
    upper: np.ndarray
    lower: np.ndarray
    speed_lo: np.ndarray
    speed_hi: np.ndarray
    theta: np.ndarray
    theta_dot: np.ndarray
    tau: float
    cells: int
    closed_at: int | None
    resolution: int
    reason: str | None
    seconds: float
    invariant: tuple[tuple[float, float], tuple[float, float]] | None = None


def applies(root: Node, env_id: str) -> bool:
    """Whether the cells can prove this tree: Pendulum-v1, or CartPoleContinuous-v1 on the pole."""
    if env_id == Pendulum.spec.id:
        return True
    if env_id != CartPoleContinuous.spec.id:
        return False
    return all(node.feature in (2, 3) for node in root.nodes() if isinstance(node, Split))


# --- interval arithmetic over arrays, every bound rounded outward -------------------


def _down(a: np.ndarray) -> np.ndarray:
    return np.nextafter(a, -np.inf)


def _up(a: np.ndarray) -> np.ndarray:
    return np.nextafter(a, np.inf)


_Pair = tuple[np.ndarray, np.ndarray]


def _add(a: _Pair, b: _Pair) -> _Pair:
    return _down(a[0] + b[0]), _up(a[1] + b[1])


def _sub(a: _Pair, b: _Pair) -> _Pair:
    return _down(a[0] - b[1]), _up(a[1] - b[0])


def _mul(a: _Pair, b: _Pair) -> _Pair:
    corners = (a[0] * b[0], a[0] * b[1], a[1] * b[0], a[1] * b[1])
    return _down(np.minimum.reduce(corners)), _up(np.maximum.reduce(corners))


def _div(a: _Pair, b: _Pair) -> _Pair:
    if not np.all(b[0] > 0.0):
        raise ZeroDivisionError("a divisor's range reaches 0")
    corners = (a[0] / b[0], a[0] / b[1], a[1] / b[0], a[1] / b[1])
    return _down(np.minimum.reduce(corners)), _up(np.maximum.reduce(corners))


def _scale(k: float, a: _Pair) -> _Pair:
    """``k * a`` for a constant ``k``."""
    if k >= 0.0:
        return _down(k * a[0]), _up(k * a[1])
    return _down(k * a[1]), _up(k * a[0])


def _shift(k: float, a: _Pair) -> _Pair:
    """``k + a`` (or ``a + k``) for a constant ``k``."""
    return _down(k + a[0]), _up(k + a[1])


def _divide(a: _Pair, k: float) -> _Pair:
    """``a / k`` for a constant ``k > 0``."""
    return _down(a[0] / k), _up(a[1] / k)


def _square(a: _Pair) -> _Pair:
    """``a * a``, as the kernel squares: monotone in ``|a|``, never negative."""
    low = np.where((a[0] <= 0.0) & (a[1] >= 0.0), 0.0, np.minimum(a[0] * a[0], a[1] * a[1]))
    return np.maximum(_down(low), 0.0), _up(np.maximum(a[0] * a[0], a[1] * a[1]))


def _pole_step(
    theta: _Pair, theta_dot: _Pair, cos: _Pair, sin: _Pair, force: float, p: CartPoleParams
) -> tuple[_Pair, _Pair, _Pair, _Pair]:
    """The kernel's step of the pole over cells, operation for operation.

    Returns the enclosures of the stored ``theta'`` and ``theta_dot'``, of
    ``xacc + k thetaacc`` (real, for ``P``) and of ``|tau xacc|``'s and
    ``|tau thetaacc|``'s operands (xacc, thetaacc), as in
    :func:`romanesco.envs.cartpole.cartpole_dynamics`.
    """
    n = theta[0].shape[0]
    total_mass = p.masspole + p.masscart
    polemass_length = p.masspole * p.length
    constant = (np.full(n, 4.0 / 3.0), np.full(n, 4.0 / 3.0))
    push = _mul(_scale(polemass_length, _square(theta_dot)), sin)
    temp = _divide(_shift(force, push), total_mass)
    numerator = _sub(_scale(p.gravity, sin), _mul(cos, temp))
    squared = _divide(_scale(p.masspole, _square(cos)), total_mass)
    denominator = _scale(p.length, _sub(constant, squared))
    thetaacc = _div(numerator, denominator)
    xacc = _sub(temp, _divide(_mul(_scale(polemass_length, thetaacc), cos), total_mass))
    theta_next = _add(theta, _scale(p.tau, theta_dot))
    theta_dot_next = _add(theta_dot, _scale(p.tau, thetaacc))
    slow = _add(xacc, _scale(_K, thetaacc))
    return theta_next, theta_dot_next, slow, _pair_max(xacc, thetaacc)


def _pair_max(a: _Pair, b: _Pair) -> _Pair:
    """The largest magnitudes of ``a`` and of ``b``, per row."""
    return np.maximum(np.abs(a[0]), np.abs(a[1])), np.maximum(np.abs(b[0]), np.abs(b[1]))


def _leaves(node: Node, path: tuple[tuple[int, float, bool], ...] = ()) -> Iterator[tuple]:
    """Each leaf's action and the ``(feature, threshold, goes_le)`` splits leading to it."""
    if isinstance(node, Leaf):
        yield node.action, path
        return
    yield from _leaves(node.le, (*path, (node.feature, node.threshold, True)))
    yield from _leaves(node.gt, (*path, (node.feature, node.threshold, False)))


# --- the dynamic programme ------------------------------------------------------------


@numba.njit(cache=False)
def _propagate(
    alive: np.ndarray,
    y_hi: np.ndarray,
    y_lo: np.ndarray,
    q_hi: np.ndarray,
    q_lo: np.ndarray,
    source: np.ndarray,
    i0: np.ndarray,
    i1: np.ndarray,
    j0: np.ndarray,
    j1: np.ndarray,
    slow_lo: np.ndarray,
    slow_hi: np.ndarray,
    rows: int,
    tau: float,
    rounding: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One step: every alive cell's bounds pushed to the cells its images meet."""
    n = alive.shape[0]
    out_alive = np.zeros(n, np.bool_)
    out_y_hi = np.full(n, -np.inf)
    out_y_lo = np.full(n, np.inf)
    out_q_hi = np.full(n, -np.inf)
    out_q_lo = np.full(n, np.inf)
    for k in range(source.shape[0]):
        c = source[k]
        if not alive[c]:
            continue
        yh = np.nextafter(
            np.nextafter(y_hi[c] + np.nextafter(tau * q_hi[c], np.inf), np.inf) + rounding, np.inf
        )
        yl = np.nextafter(
            np.nextafter(y_lo[c] + np.nextafter(tau * q_lo[c], -np.inf), -np.inf) - rounding,
            -np.inf,
        )
        qh = np.nextafter(np.nextafter(q_hi[c] + slow_hi[k], np.inf) + rounding, np.inf)
        ql = np.nextafter(np.nextafter(q_lo[c] + slow_lo[k], -np.inf) - rounding, -np.inf)
        for i in range(i0[k], i1[k] + 1):
            for j in range(j0[k], j1[k] + 1):
                d = i * rows + j
                out_alive[d] = True
                out_y_hi[d] = max(out_y_hi[d], yh)
                out_y_lo[d] = min(out_y_lo[d], yl)
                out_q_hi[d] = max(out_q_hi[d], qh)
                out_q_lo[d] = min(out_q_lo[d], ql)
    return out_alive, out_y_hi, out_y_lo, out_q_hi, out_q_lo


class _Grid:
    """Cells ``[theta_i, theta_i+1] x [w_j, w_j+1]`` with exact float edges."""

    def __init__(self, half_theta: float, half_w: float, resolution: int) -> None:
        self.d_theta = 2.0**-resolution
        self.d_w = _ASPECT * self.d_theta
        # Half-widths that are whole multiples of the cell sizes keep every edge exact.
        self.columns = 2 * math.ceil(half_theta / self.d_theta)
        self.rows = 2 * math.ceil(half_w / self.d_w)
        self.theta0 = -(self.columns // 2) * self.d_theta
        self.w0 = -(self.rows // 2) * self.d_w
        column, row = np.meshgrid(np.arange(self.columns), np.arange(self.rows), indexing="ij")
        self.column, self.row = column.ravel(), row.ravel()
        self.theta_lo = self.theta0 + self.column * self.d_theta
        self.theta_hi = self.theta_lo + self.d_theta
        self.w_lo = self.w0 + self.row * self.d_w
        self.w_hi = self.w_lo + self.d_w

    @property
    def size(self) -> int:
        return self.columns * self.rows

    def index(
        self, lo: np.ndarray, hi: np.ndarray, start: float, width: float, count: int
    ) -> tuple[np.ndarray, np.ndarray]:
        """The first and last cell along one axis that ``[lo, hi]`` meets (-1/count: outside)."""
        first = np.floor((lo - start) / width).astype(np.int64)
        last = np.floor((hi - start) / width).astype(np.int64)
        # The subtraction rounds (by far less than a cell): one step back or on
        # makes the edges, exact floats, enclose [lo, hi] and no more cells.
        first = np.where(start + first * width > lo, first - 1, first)
        first = np.where(start + (first + 1) * width <= lo, first + 1, first)
        last = np.where(start + (last + 1) * width < hi, last + 1, last)
        last = np.where((start + last * width >= hi) & (last > first), last - 1, last)
        return np.clip(first, -1, count), np.clip(last, -1, count)


def pole_cells(
    root: Node,
    theta: tuple[float, float],
    theta_dot: tuple[float, float],
    *,
    horizon: int,
    resolution: int = 12,
    deadline: float = math.inf,
    params: CartPoleParams | None = None,
) -> CellBounds:
    """Bound every rollout of the tree from the start box ``theta x theta_dot`` over the cells.

    ``root`` must split on the pole's features only (see :func:`applies`).
    The bounds reach ``steps`` steps; where they stop short of the horizon
    ``reason`` says why (the cells left the grid, reached the angle limit,
    the cart's speed bound broke, the deadline passed). The grid grows
    (its half-widths doubled) when the cells leave it, up to
    ``6,000,000`` cells.
    """
    p = CartPoleContinuous.params if params is None else params
    started = time.monotonic()
    half_theta = _GRID_SLACK * max(abs(theta[0]), abs(theta[1]), 2.0**-resolution)
    half_w = _GRID_SLACK * max(abs(theta_dot[0]), abs(theta_dot[1]), 0.5)
    while True:
        grid = _Grid(half_theta, half_w, resolution)
        if grid.size > _MAX_CELLS:
            return _failed(horizon, resolution, p, "the cells left a grid of 6,000,000", started)
        result = _run(root, grid, theta, theta_dot, horizon, resolution, deadline, p, started)
        if result is not None:
            return result
        half_theta, half_w = 2.0 * half_theta, 2.0 * half_w


def _failed(
    horizon: int, resolution: int, p: CartPoleParams, reason: str, started: float
) -> CellBounds:
    empty = np.full(horizon + 1, np.nan)
    pairs = np.full((horizon + 1, 2), np.nan)
    return CellBounds(
        horizon,
        0,
        empty,
        empty,
        empty,
        empty,
        pairs,
        pairs,
        p.tau,
        0,
        None,
        resolution,
        reason,
        time.monotonic() - started,
    )


def _run(
    root: Node,
    grid: _Grid,
    theta: tuple[float, float],
    theta_dot: tuple[float, float],
    horizon: int,
    resolution: int,
    deadline: float,
    p: CartPoleParams,
    started: float,
) -> CellBounds | None:
    """The bounds on this grid, or None when the cells leave it (a larger grid is needed)."""
    # cos and sin of a cell depend on its column only.
    edges = grid.theta0 + np.arange(grid.columns + 1) * grid.d_theta
    trig = np.array([cos_bounds(a, b) + sin_bounds(a, b) for a, b in itertools.pairwise(edges)])
    observed = [
        (
            np.float32(grid.theta_lo).astype(np.float64),
            np.float32(grid.theta_hi).astype(np.float64),
        ),
        (np.float32(grid.w_lo).astype(np.float64), np.float32(grid.w_hi).astype(np.float64)),
    ]
    tables = []
    largest = 0.0
    for action, path in _leaves(root):
        reach = np.ones(grid.size, dtype=np.bool_)
        for feature, threshold, goes_le in path:
            low, high = observed[feature - 2]
            reach &= (low <= threshold) if goes_le else (high > threshold)
        cells = np.flatnonzero(reach)
        if cells.size == 0:
            continue
        force = p.force_mag * min(max(float(np.float32(action)), -1.0), 1.0)
        column = grid.column[cells]
        th = (grid.theta_lo[cells], grid.theta_hi[cells])
        w = (grid.w_lo[cells], grid.w_hi[cells])
        cos = (trig[column, 0], trig[column, 1])
        sin = (trig[column, 2], trig[column, 3])
        th_next, w_next, slow, (xacc, thetaacc) = _pole_step(th, w, cos, sin, force, p)
        largest = max(largest, float(np.max(xacc)), float(np.max(thetaacc)))
        i0, i1 = grid.index(th_next[0], th_next[1], grid.theta0, grid.d_theta, grid.columns)
        j0, j1 = grid.index(w_next[0], w_next[1], grid.w0, grid.d_w, grid.rows)
        step = _scale(p.tau, slow)
        tables.append((cells, i0, i1, j0, j1, step[0], step[1]))
    if p.tau * largest > 1.0:
        return _failed(
            horizon, resolution, p, "an acceleration exceeds the rounding bound", started
        )
    source, i0, i1, j0, j1, slow_lo, slow_hi = (
        np.concatenate(part) for part in zip(*tables, strict=True)
    )
    outside = (i0 < 0) | (j0 < 0) | (i1 >= grid.columns) | (j1 >= grid.rows)

    start = (
        (grid.theta_lo <= theta[1])
        & (grid.theta_hi >= theta[0])
        & (grid.w_lo <= theta_dot[1])
        & (grid.w_hi >= theta_dot[0])
    )
    alive = start.copy()
    clipped_th = (np.maximum(grid.theta_lo, theta[0]), np.minimum(grid.theta_hi, theta[1]))
    clipped_w = (np.maximum(grid.w_lo, theta_dot[0]), np.minimum(grid.w_hi, theta_dot[1]))
    y_lo, y_hi = _scale(_K, clipped_th)
    q_lo, q_hi = _scale(_K, clipped_w)
    y_lo, y_hi = np.where(start, y_lo, np.inf), np.where(start, y_hi, -np.inf)
    q_lo, q_hi = np.where(start, q_lo, np.inf), np.where(start, q_hi, -np.inf)

    size = horizon + 1
    upper, lower = np.full(size, np.nan), np.full(size, np.nan)
    speed_lo, speed_hi = np.full(size, np.nan), np.full(size, np.nan)
    theta_b, theta_dot_b = np.full((size, 2), np.nan), np.full((size, 2), np.nan)
    upper[0] = lower[0] = speed_lo[0] = speed_hi[0] = 0.0
    theta_b[0], theta_dot_b[0] = theta, theta_dot
    seen = alive.copy()
    closed_at: int | None = None
    limit = p.theta_threshold_radians
    reason = None
    steps = 0
    for t in range(1, horizon + 1):
        if time.monotonic() > deadline:
            reason = f"the budget ran out at step {t}"
            break
        if np.any(outside & alive[source]):
            return None
        alive, y_hi, y_lo, q_hi, q_lo = _propagate(
            alive,
            y_hi,
            y_lo,
            q_hi,
            q_lo,
            source,
            i0,
            i1,
            j0,
            j1,
            slow_lo,
            slow_hi,
            grid.rows,
            p.tau,
            _ROUNDING,
        )
        cells = np.flatnonzero(alive)
        th = (grid.theta_lo[cells], grid.theta_hi[cells])
        w = (grid.w_lo[cells], grid.w_hi[cells])
        theta_b[t] = th[0].min(), th[1].max()
        theta_dot_b[t] = w[0].min(), w[1].max()
        if theta_b[t, 0] < -limit or theta_b[t, 1] > limit:
            reason = f"the pole's cells reach the angle limit at step {t}"
            break
        # x - x0 - tau t x_dot0 = Y - k theta; x_dot - x_dot0 = Q - k theta_dot.
        upper[t] = float(np.max(_up(y_hi[cells] - _down(_K * th[0]))))
        lower[t] = float(np.min(_down(y_lo[cells] - _up(_K * th[1]))))
        speed_hi[t] = float(np.max(_up(q_hi[cells] - _down(_K * w[0]))))
        speed_lo[t] = float(np.min(_down(q_lo[cells] - _up(_K * w[1]))))
        steps = t
        if closed_at is None:
            if not np.any(alive & ~seen):
                # post(union of the cells so far) = the union of their posts, inside it.
                closed_at = t - 1
            seen |= alive
    invariant = None
    if closed_at is not None:
        invariant = (
            (float(grid.theta_lo[seen].min()), float(grid.theta_hi[seen].max())),
            (float(grid.w_lo[seen].min()), float(grid.w_hi[seen].max())),
        )
    return CellBounds(
        horizon,
        steps,
        upper,
        lower,
        speed_lo,
        speed_hi,
        theta_b,
        theta_dot_b,
        p.tau,
        int(seen.sum()),
        closed_at,
        resolution,
        reason,
        time.monotonic() - started,
        invariant,
    )


def x_within(
    bounds: CellBounds, x0: tuple[float, float], x_dot0: tuple[float, float], t: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The enclosure ``(lo, hi)`` of ``x(t)`` for the starts with ``x0``, ``x_dot0`` in range."""
    # tau t in reals: between the float products rounded down and up.
    ct_lo, ct_hi = _down(bounds.tau * t), _up(bounds.tau * t)
    drift = (ct_lo * x_dot0[0], ct_lo * x_dot0[1], ct_hi * x_dot0[0], ct_hi * x_dot0[1])
    drift_lo, drift_hi = _down(np.minimum.reduce(drift)), _up(np.maximum.reduce(drift))
    lo = _down(_down(x0[0] + drift_lo) + bounds.lower[t])
    hi = _up(_up(x0[1] + drift_hi) + bounds.upper[t])
    return lo, hi


def _exactly_within(
    bounds: CellBounds, x0: tuple[float, float], x_dot0: tuple[float, float], t: int, limit: float
) -> bool:
    """``-limit <= x(t) <= limit`` for every start, from the bounds in exact rationals."""
    ct = Fraction(bounds.tau) * t
    drift = [ct * Fraction(v) for v in x_dot0]
    high = Fraction(x0[1]) + max(drift) + Fraction(float(bounds.upper[t]))
    low = Fraction(x0[0]) + min(drift) + Fraction(float(bounds.lower[t]))
    return -Fraction(limit) <= low and high <= Fraction(limit)


def decide_cart(
    bounds: CellBounds,
    x0: tuple[float, float],
    x_dot0: tuple[float, float],
    formula: Formula | None = None,
    params: CartPoleParams | None = None,
) -> str | None:
    """None when every rollout from the box survives the horizon (and keeps ``formula``), else why.

    ``formula`` is over ``x, x_dot, theta, theta_dot`` and the float32
    features (:func:`romanesco.verify.reach.reach_names`); the start
    itself (step 0) is checked by the caller. Termination (``|x| > 2.4``
    or the angle past its limit) fails.
    """
    p = CartPoleContinuous.params if params is None else params
    if bounds.steps < bounds.horizon:
        return bounds.reason or "the cells stopped short of the horizon"
    if bounds.horizon == 0:
        return None
    t = np.arange(1, bounds.horizon + 1)
    lo, hi = x_within(bounds, x0, x_dot0, t)
    speed_lo = _down(x_dot0[0] + bounds.speed_lo[t])
    speed_hi = _up(x_dot0[1] + bounds.speed_hi[t])
    if np.any(np.maximum(np.abs(speed_lo), np.abs(speed_hi)) > _SPEED):
        return "the cart's speed may exceed the rounding bound"
    bad = np.flatnonzero((lo < -p.x_threshold) | (hi > p.x_threshold))
    # The float enclosure is outward by an ulp or so: where it fails, the
    # exact bound decides (a bound of exactly the limit survives).
    bad = np.array(
        [
            step
            for step in bad.tolist()
            if not _exactly_within(bounds, x0, x_dot0, t[step], p.x_threshold)
        ],
        dtype=np.int64,
    )
    if bad.size:
        return (
            f"the cart's bound leaves [-{p.x_threshold!r}, {p.x_threshold!r}] at step {t[bad[0]]}"
        )
    if formula is not None:
        for k, step in enumerate(t.tolist()):
            state = [
                (float(lo[k]), float(hi[k])),
                (float(speed_lo[k]), float(speed_hi[k])),
                (float(bounds.theta[step, 0]), float(bounds.theta[step, 1])),
                (float(bounds.theta_dot[step, 0]), float(bounds.theta_dot[step, 1])),
            ]
            # The features are the float32 values of the state: rounding is monotone.
            state += [(float(np.float32(a)), float(np.float32(b))) for a, b in state]
            if safe_over(formula, state) is not True:
                return f"may leave the safe set at step {step}"
    return None


# --- the pendulum: the same cells, its whole state ------------------------------------


@dataclass(frozen=True, slots=True)
class PendulumCells:
    """The cells reached by Pendulum-v1 rollouts of a tree: the hull of each step's cells.

    ``theta[t]`` and ``theta_dot[t]`` are ``(lo, hi)`` of the cells reached
    after ``t`` steps (``t <= steps``); ``reason`` says why they stop
    short of the horizon (None when they reach it).
    """

    horizon: int
    steps: int
    theta: np.ndarray
    theta_dot: np.ndarray
    cells: int
    resolution: int
    reason: str | None
    seconds: float


def _pendulum_step(
    theta: _Pair, theta_dot: _Pair, sin: _Pair, action: float, p: PendulumParams
) -> tuple[_Pair, _Pair]:
    """:func:`romanesco.envs.pendulum.step_one` over cells, operation for operation."""
    u = min(max(float(np.float32(action)), -p.max_torque), p.max_torque)
    gravity = 3 * p.g / (2 * p.l)
    torque = float(np.float32(3.0 / (p.m * p.l**2) * u))
    acceleration = _shift(torque, _scale(gravity, sin))
    speed = _add(theta_dot, _scale(p.dt, acceleration))
    # min(max(v, -max_speed), max_speed) is monotone in v: exact on the bounds.
    speed = (
        np.clip(speed[0], -p.max_speed, p.max_speed),
        np.clip(speed[1], -p.max_speed, p.max_speed),
    )
    return _add(theta, _scale(p.dt, speed)), speed


def pendulum_cells(
    root: Node,
    theta: tuple[float, float],
    theta_dot: tuple[float, float],
    *,
    horizon: int,
    resolution: int = 12,
    deadline: float = math.inf,
    params: PendulumParams | None = None,
) -> PendulumCells:
    """The cells every Pendulum-v1 rollout of the tree from the box is in, step by step.

    A grid over ``(theta, theta_dot)`` (cells ``2**-resolution`` wide in
    the angle, eight times that in the speed, doubled when the cells leave
    it); each cell's image under each leaf its float32 observations of
    ``cos``, ``sin`` and the speed may reach is enclosed outward, as for
    the cart-pole. The pendulum never terminates, so a property is a
    ``--safe`` expression checked on each step's hull (:func:`decide_pendulum`).
    """
    p = Pendulum.params if params is None else params
    started = time.monotonic()
    half_theta = _GRID_SLACK * max(abs(theta[0]), abs(theta[1]), 2.0**-resolution)
    half_w = _GRID_SLACK * max(abs(theta_dot[0]), abs(theta_dot[1]), 8.0 * 2.0**-resolution)
    while True:
        grid = _Grid(half_theta, half_w, resolution)
        if grid.size > _MAX_CELLS or half_theta > 4.0:
            return PendulumCells(
                horizon,
                0,
                np.zeros((0, 2)),
                np.zeros((0, 2)),
                0,
                resolution,
                "the cells left a grid of 6,000,000 (or |theta| <= 4)",
                time.monotonic() - started,
            )
        found = _run_pendulum(
            root, grid, theta, theta_dot, horizon, resolution, deadline, p, started
        )
        if found is not None:
            return found
        half_theta, half_w = 2.0 * half_theta, 2.0 * half_w


def _run_pendulum(
    root: Node,
    grid: _Grid,
    theta: tuple[float, float],
    theta_dot: tuple[float, float],
    horizon: int,
    resolution: int,
    deadline: float,
    p: PendulumParams,
    started: float,
) -> PendulumCells | None:
    edges = grid.theta0 + np.arange(grid.columns + 1) * grid.d_theta
    trig = np.array([cos_bounds(a, b) + sin_bounds(a, b) for a, b in itertools.pairwise(edges)])
    f32 = lambda v: v.astype(np.float32).astype(np.float64)  # noqa: E731  (monotone rounding)
    column = grid.column
    observed = [
        (f32(trig[column, 0]), f32(trig[column, 1])),
        (f32(trig[column, 2]), f32(trig[column, 3])),
        (f32(grid.w_lo), f32(grid.w_hi)),
    ]
    tables = []
    for action, path in _leaves(root):
        reach = np.ones(grid.size, dtype=np.bool_)
        for feature, threshold, goes_le in path:
            low, high = observed[feature]
            reach &= (low <= threshold) if goes_le else (high > threshold)
        cells = np.flatnonzero(reach)
        if cells.size == 0:
            continue
        sin = (trig[column[cells], 2], trig[column[cells], 3])
        th = (grid.theta_lo[cells], grid.theta_hi[cells])
        w = (grid.w_lo[cells], grid.w_hi[cells])
        th_next, w_next = _pendulum_step(th, w, sin, action, p)
        i0, i1 = grid.index(th_next[0], th_next[1], grid.theta0, grid.d_theta, grid.columns)
        j0, j1 = grid.index(w_next[0], w_next[1], grid.w0, grid.d_w, grid.rows)
        tables.append((cells, i0, i1, j0, j1))
    source, i0, i1, j0, j1 = (np.concatenate(part) for part in zip(*tables, strict=True))
    outside = (i0 < 0) | (j0 < 0) | (i1 >= grid.columns) | (j1 >= grid.rows)
    zeros = np.zeros(source.shape[0])
    alive = (
        (grid.theta_lo <= theta[1])
        & (grid.theta_hi >= theta[0])
        & (grid.w_lo <= theta_dot[1])
        & (grid.w_hi >= theta_dot[0])
    )
    # The reachability only: the programme's values are carried and ignored.
    y_hi, y_lo, q_hi, q_lo = (np.zeros(grid.size) for _ in range(4))
    theta_b, theta_dot_b = np.full((horizon + 1, 2), np.nan), np.full((horizon + 1, 2), np.nan)
    theta_b[0], theta_dot_b[0] = theta, theta_dot
    reason, steps, seen = None, 0, alive.copy()
    for t in range(1, horizon + 1):
        if time.monotonic() > deadline:
            reason = f"the budget ran out at step {t}"
            break
        if np.any(outside & alive[source]):
            return None
        alive, y_hi, y_lo, q_hi, q_lo = _propagate(
            alive, y_hi, y_lo, q_hi, q_lo, source, i0, i1, j0, j1, zeros, zeros, grid.rows, 0.0, 0.0
        )
        seen |= alive
        theta_b[t] = grid.theta_lo[alive].min(), grid.theta_hi[alive].max()
        theta_dot_b[t] = grid.w_lo[alive].min(), grid.w_hi[alive].max()
        steps = t
    return PendulumCells(
        horizon,
        steps,
        theta_b,
        theta_dot_b,
        int(seen.sum()),
        resolution,
        reason,
        time.monotonic() - started,
    )


def decide_pendulum(cells: PendulumCells, formula: Formula) -> str | None:
    """None when every step's cells satisfy ``formula`` (over theta, theta_dot, cos, sin), else why.

    The features are the float32 cos and sin of the angle: their bounds
    are those of the hull, rounded (monotone) to float32. Step 0, the
    start box itself, is the caller's.
    """
    if cells.steps < cells.horizon:
        return cells.reason or "the cells stopped short of the horizon"
    for t in range(1, cells.horizon + 1):
        th = (float(cells.theta[t, 0]), float(cells.theta[t, 1]))
        cos, sin = cos_bounds(*th), sin_bounds(*th)
        values = [
            th,
            (float(cells.theta_dot[t, 0]), float(cells.theta_dot[t, 1])),
            (float(np.float32(cos[0])), float(np.float32(cos[1]))),
            (float(np.float32(sin[0])), float(np.float32(sin[1]))),
        ]
        if safe_over(formula, values) is not True:
            return f"may leave the safe set at step {t}"
    return None
