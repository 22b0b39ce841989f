"""What the teacher discretisers share: the ``teacher=`` parameter and the teacher's rollouts."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from romanesco.envs import Environment
from romanesco.errors import SpecError
from romanesco.search import ActionSet

__all__ = [
    "TeacherSource",
    "action_set",
    "list_spec",
    "number",
    "teacher_record",
    "teacher_rollout",
    "whole",
]


def whole(name: str, key: str, text: str, spec: str, least: int) -> int:
    """``text`` as a whole number >= ``least``; SpecError naming the parameter and the value."""
    try:
        value = int(text)
    except ValueError:
        raise SpecError(
            f"actions {name} parameter {key} must be a whole number, got {text!r} in {spec!r}"
        ) from None
    if value < least:
        raise SpecError(
            f"actions {name} parameter {key} must be >= {least}, got {value} in {spec!r}"
        )
    return value


def number(name: str, key: str, text: str, spec: str) -> float:
    """``text`` as a finite number >= 0; SpecError naming the parameter and the value."""
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not np.isfinite(value) or value < 0:
        raise SpecError(
            f"actions {name} parameter {key} must be a finite number >= 0, got {text!r} in {spec!r}"
        )
    return value


@dataclass(frozen=True, slots=True)
class TeacherSource:
    """Where a discretiser's teacher comes from: ``shipped``, ``train`` or a saved file.

    ``shipped`` is the teacher romanesco ships for the environment;
    ``train`` trains one for ``timesteps`` steps (default: its full
    hyperparameter budget) with the discretiser's seed; anything else is the
    path of a teacher saved by ``romanesco teacher train``.
    """

    name: str
    teacher: str = "shipped"
    timesteps: int | None = None
    seed: int = 0

    def load(self, env: Environment) -> Any:
        """The teacher for ``env``; SpecError when it is for another environment."""
        from romanesco.teacher import load_teacher, shipped_teacher, train_teacher

        env_id = env.spec.id
        if self.teacher == "shipped":
            return shipped_teacher(env_id)
        if self.teacher == "train":
            return train_teacher(env_id, timesteps=self.timesteps, seed=self.seed)
        teacher = load_teacher(self.teacher)
        if teacher.env_id != env_id:
            raise SpecError(
                f"actions {self.name} parameter teacher must be a teacher for {env_id}, "
                f"got one for {teacher.env_id} ({self.teacher!r})"
            )
        return teacher


def teacher_rollout(env: Environment, teacher: Any, states: int, seed: int) -> tuple[Any, Any]:
    """The teacher's deterministic episodes from ``states`` initial states drawn with ``seed``.

    The initial states are what the environment's own start distribution
    gives with ``np.random.default_rng(seed)``; each episode runs until the
    environment ends it or for the environment's horizon. Returns the
    initial states and the :class:`~romanesco.teacher.TeacherRollout`.
    """
    from romanesco.teacher import rollout

    sample = getattr(env, "sample_state", None)
    if sample is None:
        raise SpecError(f"env {env.spec.id} cannot draw initial states for a teacher")
    rng = np.random.default_rng(seed)
    initial = np.array([sample(rng) for _ in range(states)], dtype=np.float64)
    return initial, rollout(teacher, initial.copy(), env=env)


def teacher_record(
    source: TeacherSource, teacher: Any, initial: Any, episodes: Any
) -> dict[str, Any]:
    """The part of a discretiser record that says which teacher did what."""
    metadata = teacher.metadata
    return {
        "source": source.teacher,
        "env": teacher.env_id,
        "seed": metadata.get("seed"),
        "timesteps": metadata.get("timesteps"),
        "hyperparameters": metadata.get("hyperparameters"),
        "rollout_initial_states": [[float(v) for v in row] for row in initial],
        "rollout_returns": list(episodes.returns),
        "rollout_reached_goal": list(episodes.reached_goal),
        "rollout_steps": [len(a) for a in episodes.actions],
    }


def list_spec(values: list[float]) -> str:
    """The ``list:`` spec of exact action values."""
    # repr is the shortest text that reads back to the same float.
    return "list:" + ",".join(repr(v) for v in values)


def action_set(values: list[float], env: Environment) -> ActionSet:
    """An action set with its exact ``list:`` spec."""
    return ActionSet.of(values, env.spec, spec=list_spec(values))
