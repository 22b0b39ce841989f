"""Re-deriving a search result's claims: its returns, goal flags and score, from a fresh rollout.

:meth:`romanesco.search.Result.read` already refuses a result that
contradicts itself (a score that is not the aggregate of its returns).
:func:`check_result` goes further: it rolls the result's tree out again in
the result's own configuration (environment, initial states, horizon) with
the IR and the plain kernels, and compares every return and goal flag bit
for bit. Given a trace (``romanesco.trace/1``), it also checks that the
trace records this result's tree and configuration and reaches its returns,
so a ``result.json`` of one search beside a ``trace.json`` of another is
caught.

Examples
--------
>>> from romanesco import synthesise
>>> result = synthesise("broccoli/mcc", depth=1, actions="uniform:2", grid="count:2",
...                     initial_states="list:-0.5,0")
>>> check_result(result).ok
True
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from romanesco.envs import make
from romanesco.search import Result

from .trace import Trace, trace_of_result

__all__ = ["ResultCheck", "check_result"]


@dataclass(frozen=True, slots=True)
class ResultCheck:
    """What :func:`check_result` found: one line per disagreement (none when ``ok``)."""

    returns: tuple[float, ...]
    score: float
    goal: bool
    problems: tuple[str, ...]

    @property
    def ok(self) -> bool:
        return not self.problems


def check_result(result: Result, trace: Trace | None = None) -> ResultCheck:
    """Roll ``result``'s tree out again and compare with what it claims (and with ``trace``)."""
    fresh = trace_of_result(result)
    goal_env = make(result.config.env).spec.goal
    returns = tuple(episode.final_return for episode in fresh.episodes)
    reached = tuple(episode.terminated and goal_env for episode in fresh.episodes)
    problems = []
    for index, (claimed, actual) in enumerate(zip(result.returns, returns, strict=True)):
        if not _same(claimed, actual):
            problems.append(
                f"returns[{index}]: the result says {claimed!r}, a fresh rollout gives {actual!r}"
            )
    for index, (claimed_goal, actual_goal) in enumerate(
        zip(result.reached_goal, reached, strict=True)
    ):
        if claimed_goal != actual_goal:
            problems.append(
                f"reached_goal[{index}]: the result says {claimed_goal}, "
                f"a fresh rollout gives {actual_goal}"
            )
    score = _aggregate(returns, result.config.aggregate == "mean")
    if not _same(result.score, score):
        problems.append(f"score: the result says {result.score!r}, a fresh rollout gives {score!r}")
    if trace is not None:
        problems.extend(_trace_problems(fresh, trace))
    return ResultCheck(returns, score, all(reached), tuple(problems))


def _trace_problems(fresh: Trace, trace: Trace) -> list[str]:
    """How ``trace`` differs from the trace of the result (empty when it is that trace)."""
    mine, theirs = fresh.config, trace.config
    for what, want, got in (
        ("env", mine.env, theirs.env),
        ("tree", mine.tree, theirs.tree),
        ("horizon", mine.horizon, theirs.horizon),
        ("initial states", mine.initial_states, theirs.initial_states),
    ):
        if want != got:
            return [f"trace: its {what} is not the result's: the trace belongs to another search"]
    return [
        f"trace: episode {index} returns {b.final_return!r}, the result's tree {a.final_return!r}"
        for index, (a, b) in enumerate(zip(fresh.episodes, trace.episodes, strict=True))
        if not _same(a.final_return, b.final_return)
    ]


def _aggregate(returns: tuple[float, ...], mean: bool) -> float:
    # Written out rather than imported: the check must not share the search's code.
    if mean:
        total = 0.0
        for value in returns:
            total += value
        return total / len(returns)
    if any(math.isnan(value) for value in returns):
        return math.nan
    return min(returns)


def _same(a: float, b: float) -> bool:
    """Bit for bit, NaN's payload aside."""
    return a.hex() == b.hex() or (math.isnan(a) and math.isnan(b))
