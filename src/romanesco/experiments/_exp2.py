"""Experiment 2 (the paper's Table 1): uniform against the two geometric sets.

Nine actions each (``uniform:9``, ``geo-progression:9``, ``geo-recession:9``,
DESIGN section 5) in the paper's three variants; six in the quick version
(at five the three sets are the same).
Episode length is the number of actions the optimal tree takes from the
(first) initial state.
"""

from __future__ import annotations

from typing import Any

from romanesco.experiments import _paper
from romanesco.experiments._plots import bar_chart
from romanesco.experiments._report import Hooks, Report, markdown_table, number
from romanesco.experiments._runs import episode_lengths, run_search, warm_up
from romanesco.experiments._settings import PAPER, PAPER_QUICK

__all__ = ["COLUMNS", "DEFAULT_ENVS", "DISCRETISATIONS", "run"]

DEFAULT_ENVS = ("broccoli/mcc", "broccoli/penc", "broccoli/cpc")
DISCRETISATIONS = ("uniform", "geo-progression", "geo-recession")
FULL_ACTIONS, QUICK_ACTIONS = 9, 6  # at 5 the three sets coincide

COLUMNS = (
    "env",
    "discretisation",
    "actions",
    "n_actions",
    "action_values",
    "score",
    "score_hex",
    "goal",
    "trees_considered",
    "rollouts",
    "env_steps",
    "seconds",
    "episode_length",
    "tree",
)


def run(envs: tuple[str, ...] | None, quick: bool, hooks: Hooks) -> Report:
    """Run experiment 2 on ``envs`` (default the three paper variants) and report it."""
    settings = PAPER_QUICK if quick else PAPER
    n = QUICK_ACTIONS if quick else FULL_ACTIONS
    chosen = envs or DEFAULT_ENVS
    rows: list[dict[str, Any]] = []
    for env in chosen:
        warm_up(settings[env])
        for name in DISCRETISATIONS:
            actions = f"{name}:{n}"
            hooks.enter(f"exp2 {env} {actions}")
            found = run_search(settings[env], actions, hooks)
            row = found.row()
            row["discretisation"] = name
            row["episode_length"] = max(episode_lengths(found.result))
            rows.append(row)
    plots = {
        "exp2-seconds.png": _bars(rows, chosen, "seconds", "runtime (s)"),
        "exp2-trees.png": _bars(rows, chosen, "trees_considered", "trees considered"),
    }
    markdown = (
        f"# Experiment 2: uniform and geometric action sets ({n} actions)\n\n"
        "The paper's Table 1 beside ours. The paper prints Pendulum scores without the "
        "10000 the variant starts from; the column *as printed* applies that offset to ours. "
        "Episode length: actions the optimal tree takes (the paper's cart-pole 10^4 counts states, "
        "actions + 1).\n\n"
        + "\n".join(_section(env, [r for r in rows if r["env"] == env], n) for env in chosen)
    )
    return Report("exp2", COLUMNS, tuple(rows), markdown, plots)


def _bars(rows: list[dict[str, Any]], envs: tuple[str, ...], key: str, label: str) -> bytes:
    bars = [
        (
            name,
            [
                next(r[key] for r in rows if r["env"] == env and r["discretisation"] == name)
                for env in envs
            ],
        )
        for name in DISCRETISATIONS
    ]
    return bar_chart(f"Experiment 2: {label}", list(envs), bars, label, log=True)


def _section(env: str, rows: list[dict[str, Any]], n: int) -> str:
    paper = {(p.env, p.discretisation): p for p in _paper.TABLE_1}
    offset = _paper.PAPER_SCORE_OFFSET.get(env, 0.0)
    table = []
    for row in rows:
        point = paper.get((env, row["discretisation"])) if n == 9 else None
        table.append(
            [
                row["discretisation"],
                number(row["score"]),
                number(row["score"] + offset),
                number(row["trees_considered"]),
                number(row["seconds"], 4),
                row["episode_length"],
                *(
                    ["-"] * 4
                    if point is None
                    else [
                        number(point.score),
                        number(point.trees_considered),
                        number(point.seconds, 5),
                        point.episode_length,
                    ]
                ),
            ]
        )
    header = [
        "discretisation",
        "score",
        "as printed",
        "trees",
        "seconds",
        "episode length",
        "paper score",
        "paper trees",
        "paper seconds",
        "paper episode length",
    ]
    return f"## {env}\n\n" + markdown_table(header, table)
