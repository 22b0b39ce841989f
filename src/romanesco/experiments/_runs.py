"""One search of an experiment and the row it contributes to the tables."""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from typing import Any

from romanesco.discretise import resolve_discretiser, synthesise
from romanesco.envs import make
from romanesco.experiments._report import Hooks
from romanesco.experiments._settings import Setting
from romanesco.search import ActionSet, Result, evaluate, resolve_config, search_pruned

__all__ = ["Run", "episode_lengths", "run_search", "warm_up"]


@dataclass(frozen=True, slots=True)
class Run:
    """A finished search: its result and the wall seconds of the whole call.

    ``wall_seconds`` includes what a discretiser did before the final search
    (sample searches, a teacher's rollouts), so ``build_seconds`` is the time
    to build the action set. ``stages`` are the wall seconds of each stage a
    searching discretiser names (``sample 1/8``, ..., ``final``; ``teacher``,
    ``set 1/5``, ...), in order.
    """

    setting: Setting
    actions: str
    result: Result
    wall_seconds: float
    stages: tuple[tuple[str, float], ...] = ()

    @property
    def build_seconds(self) -> float:
        return max(0.0, self.wall_seconds - self.result.stats.seconds)

    @property
    def tree_json(self) -> str:
        return json.dumps(self.result.tree.to_json()["root"], sort_keys=True)

    def row(self) -> dict[str, Any]:
        """The CSV columns every experiment shares."""
        result, stats = self.result, self.result.stats
        return {
            "env": self.setting.env,
            "actions": self.actions,
            "n_actions": len(result.config.actions.values),
            "action_values": " ".join(repr(a) for a in result.config.actions.values),
            "prune": result.config.prune,
            "score": result.score,
            "score_hex": result.score.hex(),
            "goal": result.goal,
            "trees_considered": stats.trees_considered,
            "rollouts": stats.rollouts,
            "env_steps": stats.env_steps,
            "seconds": round(stats.seconds, 4),
            "wall_seconds": round(self.wall_seconds, 4),
            "tree": self.tree_json,
        }


def run_search(setting: Setting, actions: str, hooks: Hooks, *, prune: bool = True) -> Run:
    """Search ``setting`` with the action discretiser ``actions`` (any registry spec).

    A discretiser that runs searches itself (it has a ``run`` method, like
    ``cheap-trees`` and ``td3``) runs with a stage callback that times each
    of its stages and names it to ``hooks``.
    """
    start = time.perf_counter()
    discretiser = resolve_discretiser(actions)
    runner = getattr(discretiser, "run", None)
    if runner is None:
        # The block kernel: its trees considered are trees, as the paper counts them.
        result = synthesise(
            setting.env,
            actions=actions,
            prune=prune,
            progress=hooks.progress,
            strategy="blocks",
            **setting.search_arguments(),
        )
        return Run(setting, actions, result, time.perf_counter() - start)
    environment = make(setting.env)
    # The discretiser replaces this stand-in with the action sets it builds.
    stand_in = ActionSet.of([environment.spec.action_high], environment.spec)
    _, config = resolve_config(
        environment, actions=stand_in, prune=prune, **setting.search_arguments()
    )
    marks: list[tuple[str, float]] = []

    def stage(text: str) -> None:
        marks.append((text, time.perf_counter()))
        hooks.enter(f"{setting.env} {actions}: {text}")

    result = runner(environment, config, progress=hooks.progress, stage=stage, search=search_pruned)
    end = time.perf_counter()
    ends = [t for _, t in marks[1:]] + [end]
    stages = tuple((name, b - a) for (name, a), b in zip(marks, ends, strict=True))
    return Run(setting, actions, result, end - start, stages)


def warm_up(setting: Setting) -> None:
    """Compile the environment's search kernels with a tiny search, so no timing includes it."""
    for prune in (True, False):
        synthesise(
            setting.env,
            depth=1,
            actions="uniform:2",
            grid="count:1",
            horizon=2,
            initial_states=setting.initial_states,
            prune=prune,
            strategy="blocks",
        )


def episode_lengths(result: Result) -> list[int]:
    """Actions the result's tree takes from each initial state (the paper's episode length)."""
    env = make(result.config.env)
    states = result.config.initial_state_array
    return [
        evaluate(env, [result.tree.root], states[i : i + 1], result.config.horizon).steps
        for i in range(len(states))
    ]
