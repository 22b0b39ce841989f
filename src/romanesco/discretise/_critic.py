"""``critic``: the k actions the teacher's critic values most, an exact facility-location MIP."""

from __future__ import annotations

import dataclasses
import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from romanesco.discretise._teacher_source import (
    TeacherSource,
    action_set,
    teacher_record,
    teacher_rollout,
    whole,
)
from romanesco.envs import Environment
from romanesco.errors import SpecError
from romanesco.search import (
    ProgressCallback,
    Result,
    SearchConfig,
    SearchInterrupted,
    parse_parameters,
    search_pruned,
)

__all__ = ["CriticActions", "FacilityChoice", "aggregate_states", "facility_location"]

_WHOLE = {"k": 1, "grid": 2, "seed": 0, "states": 1, "max_states": 1, "timesteps": 1}
_KEYS = ("teacher", *_WHOLE)


@dataclass(frozen=True, slots=True)
class FacilityChoice:
    """The solution of a facility-location instance.

    ``chosen`` are the opened columns (sorted); ``objective`` is
    ``sum_s w_s max_{j in chosen} values[s, j]`` recomputed in float64 from
    the chosen columns; ``solver_objective`` is what the solver reported
    for the shifted instance; ``status`` its status.
    """

    chosen: tuple[int, ...]
    objective: float
    solver_objective: float
    status: str
    seconds: float


def set_value(values: np.ndarray, weights: np.ndarray, chosen: tuple[int, ...]) -> float:
    """``sum_s w_s max_{j in chosen} values[s, j]``."""
    return float(np.dot(weights, values[:, list(chosen)].max(axis=1)))


def facility_location(
    values: np.ndarray, k: int, weights: np.ndarray | None = None
) -> FacilityChoice:
    """Open k of the columns maximising ``sum_s w_s max_{j open} values[s, j]``, exactly.

    The mixed-integer program: ``y_j`` binary (column j open), ``x_sj`` in
    [0, 1] (row s served by j), ``sum_j x_sj = 1``, ``x_sj <= y_j``,
    ``sum_j y_j = k``, maximise ``sum_s w_s sum_j q_sj x_sj`` with
    ``q = values - min(values)`` (nonnegative; the shift adds the same
    constant to every feasible objective). With y fixed the best x serves
    each row by its best open column, so the optimum is the facility
    location optimum. cvxpy with HiGHS solves it with a relative and an
    absolute MIP gap of 0.
    """
    cvxpy = _cvxpy()
    values = np.asarray(values, dtype=np.float64)
    if values.ndim != 2 or not np.all(np.isfinite(values)):
        raise SpecError(f"values must be a finite 2-d array, got shape {values.shape}")
    rows, columns = values.shape
    if not 1 <= k <= columns:
        raise SpecError(f"k must be between 1 and the {columns} candidates, got {k}")
    w = np.ones(rows) if weights is None else np.asarray(weights, dtype=np.float64)
    shifted = values - values.min()
    y = cvxpy.Variable(columns, boolean=True)
    x = cvxpy.Variable((rows, columns), nonneg=True)
    constraints = [
        cvxpy.sum(x, axis=1) == 1,
        x <= np.ones((rows, 1)) @ cvxpy.reshape(y, (1, columns), order="C"),
        cvxpy.sum(y) == k,
    ]
    problem = cvxpy.Problem(
        cvxpy.Maximize(cvxpy.sum(cvxpy.multiply(shifted * w[:, None], x))), constraints
    )
    started = time.perf_counter()
    problem.solve(solver="HIGHS", mip_rel_gap=0.0, mip_abs_gap=0.0)
    seconds = time.perf_counter() - started
    if y.value is None:
        raise SpecError(f"the facility-location MIP was not solved: status {problem.status}")
    # The k largest y values are the open columns, whatever the solver's rounding.
    chosen = tuple(sorted(int(j) for j in np.argsort(-y.value, kind="stable")[:k]))
    return FacilityChoice(
        chosen=chosen,
        objective=set_value(values, w, chosen),
        solver_objective=float(problem.value),
        status=str(problem.status),
        seconds=seconds,
    )


def aggregate_states(
    observations: np.ndarray, max_states: int, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """Identical rows merged (their count is the weight), then at most ``max_states`` kept.

    When more than ``max_states`` distinct rows remain, a uniform random
    subset of them (drawn with ``rng``, kept in row order) stands in for
    all, each keeping its own weight. Returns the rows and the weights.
    """
    unique, counts = np.unique(observations, axis=0, return_counts=True)
    if len(unique) > max_states:
        keep = np.sort(rng.choice(len(unique), size=max_states, replace=False))
        unique, counts = unique[keep], counts[keep]
    return unique, counts.astype(np.float64)


@dataclass(frozen=True, slots=True)
class CriticActions:
    """The k grid actions that maximise the teacher critic over the states the teacher visits.

    The teacher (``teacher=shipped``, ``train`` or a saved file) runs from
    ``states`` initial states drawn with ``seed``; the candidates are
    ``grid`` evenly spaced actions over the action bounds (both bounds
    included). The chosen set maximises ``sum_s max_{a in set} Q(s, a)``
    over the visited observations s (identical ones merged with their
    count as weight; at most ``max_states`` kept, see
    :func:`aggregate_states`), ``Q`` the minimum of the twin critics. The
    chosen actions are then searched like a static set.
    """

    spec: str
    source: TeacherSource
    k: int = 5
    grid: int = 41
    seed: int = 0
    states: int = 10
    max_states: int = 500

    @classmethod
    def parse(cls, spec: str, body: str) -> CriticActions:
        """Build from ``critic:k=5[,teacher=shipped][,grid=41][,seed=0]...``."""
        values: dict[str, int] = {}
        teacher = "shipped"
        for key, text in parse_parameters(spec, body, positional="k").items():
            if key == "teacher":
                teacher = text
            elif key in _WHOLE:
                values[key] = whole("critic", key, text, spec, _WHOLE[key])
            else:
                raise SpecError(
                    f"actions critic has no parameter {key!r} (expected one of "
                    f"{', '.join(_KEYS)}), got {spec!r}"
                )
        timesteps = values.pop("timesteps", None)
        if timesteps is not None and teacher != "train":
            raise SpecError(
                f"actions critic parameter timesteps needs teacher=train, got "
                f"teacher={teacher!r} in {spec!r}"
            )
        critic = cls(
            spec, TeacherSource("critic", teacher, timesteps, values.get("seed", 0)), **values
        )
        if critic.k > critic.grid:
            raise SpecError(
                f"actions critic parameter k must be <= grid ({critic.grid}), got {critic.k} "
                f"in {spec!r}"
            )
        return critic

    def candidates(self, low: float, high: float) -> list[float]:
        """The candidate grid: ``grid`` evenly spaced actions from ``low`` to ``high``.

        Each is ``(low (m - i) + high i) / m`` (``m = grid - 1``), one
        division, so whole-number bounds give the nearest float to each
        decimal (``-0.8``, not ``-0.7999999999999998``).

        >>> CriticActions("critic", TeacherSource("critic"), grid=5).candidates(-2.0, 2.0)
        [-2.0, -1.0, 0.0, 1.0, 2.0]
        """
        m = self.grid - 1
        return [(low * (m - i) + high * i) / m for i in range(self.grid)]

    def run(
        self,
        env: Environment,
        config: SearchConfig,
        *,
        progress: ProgressCallback | None = None,
        stage: Callable[[str], None] | None = None,
        search: Callable[..., Result] = search_pruned,
    ) -> Result:
        """Choose the actions, then search them in ``config`` (its actions are replaced).

        ``stage`` is told what runs (``"teacher"``, ``"search"``). Ctrl-C
        during the search raises :class:`SearchInterrupted` with its best
        tree so far, the ``discretiser`` record attached.
        """
        if stage is not None:
            stage("teacher")
        record = self.choose(env)
        if stage is not None:
            stage("search")
        try:
            result = search(
                env,
                dataclasses.replace(config, actions=action_set(record["chosen"], env)),
                progress=progress,
            )
        except SearchInterrupted as interrupted:
            partial = interrupted.result
            raise SearchInterrupted(
                None if partial is None else dataclasses.replace(partial, discretiser=record)
            ) from None
        return dataclasses.replace(result, discretiser=record)

    def choose(self, env: Environment) -> dict[str, Any]:
        """Roll the teacher out, solve the MIP; the record with the ``chosen`` actions."""
        teacher = self.source.load(env)
        initial, episodes = teacher_rollout(env, teacher, self.states, self.seed)
        visited = episodes.pooled_observations()
        rows, weights = aggregate_states(visited, self.max_states, np.random.default_rng(self.seed))
        grid = self.candidates(env.spec.action_low, env.spec.action_high)
        from romanesco.teacher import one_torch_thread

        with one_torch_thread():
            q = np.stack(
                [teacher.q_values(rows, np.full(len(rows), action)) for action in grid], axis=1
            )
        choice = facility_location(q, self.k, weights)
        return {
            "spec": self.spec,
            "seed": self.seed,
            "teacher": teacher_record(self.source, teacher, initial, episodes),
            "grid": grid,
            "visited_states": len(visited),
            "states_used": len(rows),
            "chosen": [grid[j] for j in choice.chosen],
            "objective": choice.objective,
            "solver": {
                "name": "HIGHS",
                "status": choice.status,
                "objective_shifted": choice.solver_objective,
                "seconds": choice.seconds,
            },
        }


def _cvxpy() -> Any:
    from romanesco.teacher import require

    cvxpy = require("cvxpy")
    _silence_highs_banner(require("highspy"))
    return cvxpy


_BANNER_SHOWN: list[bool] = []


def _silence_highs_banner(highspy: Any) -> None:
    """Let HiGHS print its once-per-process banner into /dev/null, not into our stdout.

    HiGHS writes it to file descriptor 1 when the first ``Highs`` object is
    made, before any option can turn output off; ``romanesco synth --json``
    must print nothing but the JSON.
    """
    if _BANNER_SHOWN:
        return
    sys.stdout.flush()
    saved = os.dup(1)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        highspy.Highs()
    finally:
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)
    _BANNER_SHOWN.append(True)
