"""Proofs by exhaustion: the float states of a box, counted and enumerated, and the verdicts.

The counts and values are checked against stepping through the floats one
by one with ``numpy.nextafter``; the verdicts against exact rollouts
recorded as traces and replayed with the IR and gymnasium.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from romanesco.envs import make
from romanesco.tree import Leaf, Split, TreeDocument
from romanesco.verify import record_trace
from romanesco.verify.reach import ReachReport, check_reach
from romanesco.verify.reach_exhaust import (
    below32,
    codes32,
    float_count,
    float_values,
    lattice,
    lattice_size,
    values32,
)
from romanesco.verify.replay import replay_trace

MC = "MountainCarContinuous-v0"
SYNTH_TREE = Split(1, 0.0, Leaf(0.0), Split(0, -0.1200000000000001, Leaf(1.0), Leaf(0.0)))
# The valley bottom, -pi/6: the car starts with (almost) no push from gravity.
BOTTOM = (-0.5235988, -0.5235987)


def _walk(lo: float, hi: float, kind: str) -> list[float]:
    """Every float of ``kind`` in [lo, hi], one nextafter at a time (-0.0, then 0.0)."""
    floating = np.float32 if kind == "float32" else np.float64
    value = floating(-0.0) if lo == 0 else floating(lo)
    found = []
    while value <= hi:
        found.append(float(value))
        if value == 0 and np.signbit(value):
            value = floating(0.0)
        else:
            value = np.nextafter(value, floating(np.inf))
    return found


ranges = st.sampled_from(["float32", "float64"]).flatmap(
    lambda kind: st.tuples(
        st.just(kind),
        st.floats(-1e-3, 1e-3) | st.floats(-3.0, 3.0) | st.sampled_from([0.0, -1e-45, 2e-45]),
        st.integers(0, 300),
    )
)


@settings(max_examples=200, deadline=None)
@given(ranges)
def test_counts_and_values_are_every_float_of_the_range(case: tuple[str, float, int]) -> None:
    kind, start, steps = case
    floating = np.float32 if kind == "float32" else np.float64
    lo = float(floating(start))
    hi = lo
    for _ in range(steps):
        hi = float(np.nextafter(floating(hi), floating(np.inf)))
    expected = _walk(lo, hi, kind)
    values = float_values(lo, hi, kind)
    assert float_count(lo, hi, kind) == len(expected) == len(values)
    assert [float(v) for v in values] == expected
    assert [math.copysign(1, v) for v in values] == [math.copysign(1, v) for v in expected]
    assert float_count(hi, lo, kind) == (len(expected) if lo == hi else 0)


def test_a_lattice_is_the_product_of_its_ranges() -> None:
    box = [(1.0, float(np.nextafter(np.float32(1.0), np.float32(2.0)))), (-1.5e-45, 1.5e-45)]
    points = lattice(box, "float32")
    assert lattice_size(box, "float32") == len(points) == 2 * 4
    assert {tuple(p) for p in points.tolist()} >= {(1.0, 0.0), (1.0, -1.401298464324817e-45)}


@settings(max_examples=100, deadline=None)
@given(st.floats(-1.0, 1.0, width=32), st.integers(-5, 5))
def test_codes_order_float32_values_and_step_through_them(value: float, step: int) -> None:
    code = codes32(np.array([value]))
    moved = values32(code + step)[0]
    walked = np.float32(value)
    for _ in range(abs(step)):
        walked = np.nextafter(walked, np.float32(math.copysign(np.inf, step)))
        if walked == 0:  # the codes count one zero
            walked = np.float32(0.0)
    assert moved == float(walked)


@settings(max_examples=100, deadline=None)
@given(st.floats(-2.0, 2.0))
def test_below32_is_the_greatest_float32_not_above_the_threshold(threshold: float) -> None:
    value = below32(threshold)
    assert value <= threshold and float(np.float32(value)) == value
    assert float(np.nextafter(np.float32(value), np.float32(np.inf))) > threshold


def satisfies(report: ReachReport, points: list[tuple[float, ...]]) -> list[bool]:
    """Whether each point's exact rollout reaches the goal with the return (IR and gymnasium)."""
    env = make(report.env)
    trace = record_trace(
        report.tree, report.env, [env.make_state(p) for p in points], report.horizon
    )
    for result in replay_trace(trace, ["ir", "gymnasium"]):
        assert result.status == "ok", result
    bound = -math.inf if report.min_return is None else report.min_return
    return [e.terminated and e.final_return >= bound for e in trace.episodes]


@functools.cache
def bottom_reports() -> tuple[ReachReport, ReachReport]:
    tree = TreeDocument(SYNTH_TREE, ("position", "velocity"))
    box = ((BOTTOM[0], 0.0), (BOTTOM[1], 0.0))
    with_it = check_reach(tree, MC, *box, goal=True, min_return=90.0, budget=900, max_boxes=1)
    without = check_reach(
        tree, MC, *box, goal=True, min_return=90.0, budget=900, max_boxes=1, exhaust=0
    )
    return with_it, without


def test_only_exhaustion_proves_the_valley_bottom() -> None:
    with_it, without = bottom_reports()
    # The affine sets lose the cars that sit at the bottom for hundreds of steps ...
    assert not without.proved and without.share("proved") == 0.0
    # ... the float32 runs after the first step decide every one of them.
    assert with_it.proved
    [box] = with_it.boxes
    assert box.method == "exhaustive" and "runs of velocity" in box.reason
    rng = np.random.default_rng(0)
    points = [(float(rng.uniform(*BOTTOM)), 0.0) for _ in range(30)]
    points += [(BOTTOM[0], 0.0), (BOTTOM[1], 0.0), (-math.pi / 6, 0.0)]
    assert all(satisfies(with_it, points))


def _steps(points: np.ndarray, horizon: int) -> np.ndarray:
    env = make(MC)
    states = np.array([env.make_state((float(x), 0.0)) for x in points])
    steps = np.full(len(points), horizon + 1)
    done = np.zeros(len(points), dtype=bool)
    for t in range(1, horizon + 1):
        active = np.flatnonzero(~done)
        stepped = env.step(states[active], SYNTH_TREE.act_batch(env.observe(states[active])))
        states[active] = stepped.states
        done[active] = stepped.terminated
        steps[active[stepped.terminated]] = t
    return steps


def _edge() -> tuple[float, float, int]:
    """Adjacent float64 start positions whose rollouts reach the goal at different steps."""
    grid = np.linspace(-0.6, -0.55, 201)
    steps = _steps(grid, 999)
    k = int(np.flatnonzero(np.diff(steps) != 0)[0])
    lo, hi = float(grid[k]), float(grid[k + 1])
    first = steps[k]
    while math.nextafter(lo, math.inf) < hi:
        mid = lo + (hi - lo) / 2
        if _steps(np.array([mid]), 999)[0] == first:
            lo = mid
        else:
            lo, hi = lo, mid
            if _steps(np.array([lo]), 999)[0] != first:
                break
    hi = math.nextafter(lo, math.inf)
    return lo, hi, int(min(_steps(np.array([lo, hi]), 999)))


def test_exhaustion_finds_the_counterexample_among_the_floats_of_a_tiny_box() -> None:
    lo, hi, horizon = _edge()
    # A box of 41 float64 positions: some reach the goal in `horizon` actions, some need more.
    start, end = lo, hi
    for _ in range(20):
        start, end = math.nextafter(start, -math.inf), math.nextafter(end, math.inf)
    tree = TreeDocument(SYNTH_TREE, ("position", "velocity"))
    report = check_reach(tree, MC, (start, 0.0), (end, 0.0), goal=True, horizon=horizon, budget=900)
    refuted = [box for box in report.boxes if box.verdict == "refuted"]
    assert refuted and {box.method for box in refuted} == {"exhaustive"}
    assert report.share("unknown") == 0.0
    for box in refuted:
        assert box.counterexample is not None
        assert box.lo <= box.counterexample <= box.hi
        assert not satisfies(report, [box.counterexample])[0]
    proved = [box for box in report.boxes if box.verdict == "proved"]
    for box in proved:
        assert all(satisfies(report, [box.lo, box.hi]))
