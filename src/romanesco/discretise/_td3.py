"""``td3``: the paper's teacher method (section 4.3.2): action sets sampled from a TD3 policy."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from romanesco.discretise._cheap_trees import _top
from romanesco.discretise._teacher_source import (
    TeacherSource,
    action_set,
    number,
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

__all__ = ["TD3Sets", "dedupe", "draw_representative_sets"]

_WHOLE = {"seed": 0, "states": 1, "actions": 1, "sets": 1, "tries": 1, "timesteps": 1}
_NUMBERS = ("mean_tol", "std_tol", "dedupe")
_KEYS = ("teacher", *_WHOLE, *_NUMBERS)


@dataclass(frozen=True, slots=True)
class TD3Sets:
    """Search ``sets`` action sets of ``actions`` actions drawn from a teacher's actions.

    The teacher (``teacher=shipped``, ``train`` or a saved file) runs
    deterministically from ``states`` initial states drawn with ``seed``;
    its actions (clipped to the action bounds) form the pool. Each set
    draws ``actions`` pool entries without replacement and is accepted when
    its mean and its standard deviation (both population, ddof 0) are each
    within ``mean_tol`` and ``std_tol`` times the action range of the
    pool's; after ``tries`` rejected draws for one set the discretiser
    stops with a SpecError. Accepted sets are sorted and values within
    ``dedupe`` of the last kept one are merged into it. Each set is
    searched; the best tree (goal, then score; ties by set order) is the
    answer and every set's result goes into the ``discretiser`` record.
    """

    spec: str
    source: TeacherSource
    seed: int = 0
    states: int = 10
    actions: int = 8
    sets: int = 5
    mean_tol: float = 0.05
    std_tol: float = 0.05
    dedupe: float = 0.01
    tries: int = 1000

    @classmethod
    def parse(cls, spec: str, body: str) -> TD3Sets:
        """Build from ``td3:teacher=shipped,seed=0,states=10,actions=8,sets=5,...``."""
        values: dict[str, Any] = {}
        teacher = "shipped"
        timesteps = None
        for key, text in parse_parameters(spec, body).items():
            if key == "teacher":
                teacher = text
            elif key in _WHOLE:
                value = whole("td3", key, text, spec, _WHOLE[key])
                if key == "timesteps":
                    timesteps = value
                else:
                    values[key] = value
            elif key in _NUMBERS:
                values[key] = number("td3", key, text, spec)
            else:
                raise SpecError(
                    f"actions td3 has no parameter {key!r} (expected one of {', '.join(_KEYS)}), "
                    f"got {spec!r}"
                )
        if timesteps is not None and teacher != "train":
            raise SpecError(
                f"actions td3 parameter timesteps needs teacher=train, got teacher={teacher!r} "
                f"in {spec!r}"
            )
        source = TeacherSource("td3", teacher, timesteps, int(values.get("seed", 0)))
        return cls(spec, source, **values)

    def run(
        self,
        env: Environment,
        config: SearchConfig,
        *,
        progress: ProgressCallback | None = None,
        stage: Callable[[str], None] | None = None,
        search: Callable[..., Result] = search_pruned,
    ) -> Result:
        """Sample the sets, search each in ``config`` (its actions are replaced); the best result.

        ``stage`` is told what runs (``"teacher"``, ``"set 1/5"``, ...).
        Ctrl-C during a set's search raises :class:`SearchInterrupted`
        without a result: no set's tree answers the whole method.
        """
        if stage is not None:
            stage("teacher")
        record = self.action_sets(env)
        results: list[Result] = []
        for index, entry in enumerate(record["sets"]):
            if stage is not None:
                stage(f"set {index + 1}/{self.sets}")
            set_config = dataclasses.replace(config, actions=action_set(entry["actions"], env))
            try:
                results.append(search(env, set_config, progress=progress))
            except SearchInterrupted:
                raise SearchInterrupted(None) from None
            entry.update(
                tree=results[-1].tree.to_json(),
                score=results[-1].to_json()["score"],
                goal=results[-1].goal,
            )
        record["best"] = _top(results, 1)[0]
        return dataclasses.replace(results[record["best"]], discretiser=record)

    def action_sets(self, env: Environment) -> dict[str, Any]:
        """The teacher's pool and the accepted, de-duplicated sets, without searching them.

        The record :meth:`run` completes: ``sets`` holds each set's
        ``drawn`` values, ``tries``, ``mean``, ``std`` and ``actions``.
        """
        teacher = self.source.load(env)
        initial, episodes = teacher_rollout(env, teacher, self.states, self.seed)
        pool = np.clip(episodes.pooled_actions(), env.spec.action_low, env.spec.action_high)
        if len(pool) < self.actions:
            raise SpecError(
                f"actions td3 parameter actions must be <= the teacher's {len(pool)} actions, "
                f"got {self.actions} in {self.spec!r}"
            )
        scale = env.spec.action_high - env.spec.action_low
        drawn = draw_representative_sets(
            pool,
            self.actions,
            self.sets,
            mean_tolerance=self.mean_tol * scale,
            std_tolerance=self.std_tol * scale,
            tries=self.tries,
            rng=np.random.default_rng(self.seed),
            spec=self.spec,
        )
        return {
            "spec": self.spec,
            "seed": self.seed,
            "teacher": teacher_record(self.source, teacher, initial, episodes),
            "pool": {
                "size": len(pool),
                "mean": float(np.mean(pool)),
                "std": float(np.std(pool)),
                "min": float(np.min(pool)),
                "max": float(np.max(pool)),
                "unique": len(np.unique(pool)),
            },
            "tolerances": {"mean": self.mean_tol * scale, "std": self.std_tol * scale},
            "dedupe": self.dedupe,
            "sets": [
                {
                    "drawn": values,
                    "tries": tries,
                    "mean": float(np.mean(values)),
                    "std": float(np.std(values)),
                    "actions": dedupe(values, self.dedupe),
                }
                for values, tries in drawn
            ],
        }


def draw_representative_sets(
    pool: np.ndarray,
    size: int,
    count: int,
    *,
    mean_tolerance: float,
    std_tolerance: float,
    tries: int,
    rng: np.random.Generator,
    spec: str = "td3",
) -> list[tuple[list[float], int]]:
    """``count`` sets of ``size`` pool entries whose mean and std are close to the pool's.

    A draw takes ``size`` entries without replacement; it is accepted when
    ``|mean(draw) - mean(pool)| <= mean_tolerance`` and
    ``|std(draw) - std(pool)| <= std_tolerance`` (population std). Returns
    each accepted draw in drawn order with the number of draws it took;
    SpecError after ``tries`` rejected draws for one set.
    """
    pool = np.asarray(pool, dtype=np.float64)
    mean, std = float(np.mean(pool)), float(np.std(pool))
    accepted: list[tuple[list[float], int]] = []
    for index in range(count):
        for attempt in range(1, tries + 1):
            draw = pool[rng.choice(len(pool), size=size, replace=False)]
            if (
                abs(float(np.mean(draw)) - mean) <= mean_tolerance
                and abs(float(np.std(draw)) - std) <= std_tolerance
            ):
                accepted.append(([float(v) for v in draw], attempt))
                break
        else:
            raise SpecError(
                f"actions td3: no representative set {index + 1} in {tries} tries (pool mean "
                f"{mean:.6g}, std {std:.6g}; tolerances {mean_tolerance:.6g}, "
                f"{std_tolerance:.6g}); raise mean_tol, std_tol or tries in {spec!r}"
            )
    return accepted


def dedupe(values: list[float], within: float) -> list[float]:
    """Sorted distinct values, each more than ``within`` above the last kept one.

    >>> dedupe([0.5, -1.0, 0.505, 0.52, -1.0], 0.01)
    [-1.0, 0.5, 0.52]
    """
    kept: list[float] = []
    for value in sorted(values):
        if not kept or value - kept[-1] > within:
            kept.append(value)
    return kept
