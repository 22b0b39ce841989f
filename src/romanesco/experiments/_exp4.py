"""Experiment 4 (the paper's Figure 5): action sets sampled from a TD3 teacher.

The ``td3`` discretiser of the registry does the work (teacher rollouts from
10 initial states, 5 sets of 8 representative actions, each set searched,
the best tree returned); this module runs it per environment and reports
the best tree, the time to build the sets and, when the discretiser records
them under ``sets``, every set's actions and score. Without a ``td3`` entry
in :data:`romanesco.discretise.DISCRETISERS` it raises a :class:`SpecError`
saying so. The teachers are trained on the faithful environments, so those
are the default.
"""

from __future__ import annotations

from typing import Any

from romanesco.discretise import DISCRETISERS
from romanesco.errors import SpecError
from romanesco.experiments import _paper
from romanesco.experiments._plots import bar_chart
from romanesco.experiments._report import Hooks, Report, markdown_table, number
from romanesco.experiments._runs import run_search, warm_up
from romanesco.experiments._settings import FAITHFUL, FAITHFUL_QUICK, PAPER, PAPER_QUICK

__all__ = ["COLUMNS", "DEFAULT_ENVS", "TD3_QUICK_SPEC", "TD3_SPEC", "require", "run"]

DEFAULT_ENVS = ("MountainCarContinuous-v0", "Pendulum-v1", "CartPoleContinuous-v1")
TD3_SPEC = "td3:teacher=shipped,seed=0"  # the paper's 10 states, 5 sets of 8 actions
TD3_QUICK_SPEC = "td3:teacher=shipped,seed=0,states=2,sets=2"

COLUMNS = (
    "env",
    "actions",
    "set",
    "n_actions",
    "action_values",
    "score",
    "score_hex",
    "goal",
    "trees_considered",
    "seconds",
    "build_seconds",
    "wall_seconds",
    "tree",
)


def require(name: str, experiment: str) -> None:
    """SpecError unless the discretiser ``name`` is in the registry."""
    if name not in DISCRETISERS:
        raise SpecError(
            f"{name} discretiser not available: experiment {experiment} needs {name!r} in "
            f"romanesco.discretise.DISCRETISERS, which has {', '.join(DISCRETISERS)}"
        )


def run(
    envs: tuple[str, ...] | None, quick: bool, hooks: Hooks, *, spec: str | None = None
) -> Report:
    """Run experiment 4 on ``envs`` (default the three faithful environments) and report it."""
    require("td3", "exp4")
    spec = spec or (TD3_QUICK_SPEC if quick else TD3_SPEC)
    settings = {**(PAPER_QUICK if quick else PAPER), **(FAITHFUL_QUICK if quick else FAITHFUL)}
    chosen = envs or DEFAULT_ENVS
    rows: list[dict[str, Any]] = []
    for env in chosen:
        warm_up(settings[env])
        hooks.enter(f"exp4 {env} {spec}")
        found = run_search(settings[env], spec, hooks)
        best = found.row()
        best.update(set="best", build_seconds=round(found.build_seconds, 4))
        rows.append(best)
        record = found.result.discretiser or {}
        set_seconds = [t for name, t in found.stages if name.startswith("set ")]
        for index, entry in enumerate(record.get("sets") or []):
            if isinstance(entry, dict):
                values = entry.get("actions") or []
                score = entry.get("score")
                rows.append(
                    {
                        "env": env,
                        "actions": spec,
                        "set": index + 1,
                        "n_actions": len(values),
                        "action_values": " ".join(repr(float(v)) for v in values),
                        "score": None if score is None else float(score),
                        "goal": entry.get("goal"),
                        "wall_seconds": (
                            round(set_seconds[index], 4) if index < len(set_seconds) else None
                        ),
                    }
                )
    plots = {"exp4-scores.png": _plot(rows, chosen)}
    return Report("exp4", COLUMNS, tuple(rows), _markdown(rows, chosen, spec), plots)


def _plot(rows: list[dict[str, Any]], envs: tuple[str, ...]) -> bytes:
    count = max([r["set"] for r in rows if isinstance(r["set"], int)] or [0])
    bars = [(f"set {i}", [_score(rows, env, i) for env in envs]) for i in range(1, count + 1)]
    bars.append(("best", [_score(rows, env, "best") for env in envs]))
    return bar_chart("Experiment 4: TD3-informed action sets", list(envs), bars, "score")


def _score(rows: list[dict[str, Any]], env: str, which: int | str) -> float | None:
    for row in rows:
        if row["env"] == env and row["set"] == which:
            score: float | None = row["score"]
            return score
    return None


def _markdown(rows: list[dict[str, Any]], envs: tuple[str, ...], spec: str) -> str:
    table = [
        [
            row["env"],
            row["set"],
            row["n_actions"],
            row["action_values"],
            number(row["score"]),
            number(row.get("seconds", row.get("wall_seconds")), 4),
            number(row.get("build_seconds"), 4),
        ]
        for row in rows
    ]
    notes = "".join(
        f"- {env}: {_paper.FIGURE_5_NOTES[env]}\n" for env in envs if env in _paper.FIGURE_5_NOTES
    )
    return (
        f"# Experiment 4: TD3-informed action sets (`{spec}`)\n\n"
        "The paper's Figure 5 prints no numbers; what its section 5.4 says is listed "
        "below our table. *build* is the time to build the action sets (teacher rollouts "
        "and the searches of the sets other than the reported one).\n\n"
        + markdown_table(["env", "set", "actions", "values", "score", "search s", "build s"], table)
        + ("\n## The paper (section 5.4)\n\n" + notes if notes else "")
    )
