"""The discretiser comparison: every discretiser at the same number of actions.

On the three faithful environments: the score of the optimal tree, the time
of its search and the time to build the action set (the sample searches of
``cheap-trees``, a teacher's rollouts and solver for ``td3`` and ``critic``;
about nothing for the static sets). ``cheap-trees`` draws ``k`` actions per
sample; its final set is the union of its top trees' actions, so its count
is recorded rather than fixed. A discretiser missing from the registry is
recorded as not available, not left out.
"""

from __future__ import annotations

from typing import Any

from romanesco.discretise import DISCRETISERS
from romanesco.errors import SpecError
from romanesco.experiments._plots import bar_chart
from romanesco.experiments._report import Hooks, Report, markdown_table, number
from romanesco.experiments._runs import run_search, warm_up
from romanesco.experiments._settings import FAITHFUL, FAITHFUL_QUICK, PAPER, PAPER_QUICK

__all__ = ["COLUMNS", "DEFAULT_ENVS", "FULL_ACTIONS", "QUICK_ACTIONS", "discretiser_specs", "run"]

DEFAULT_ENVS = ("MountainCarContinuous-v0", "Pendulum-v1", "CartPoleContinuous-v1")
FULL_ACTIONS, QUICK_ACTIONS = 5, 3

COLUMNS = (
    "env",
    "discretiser",
    "actions",
    "available",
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
    "note",
)


def discretiser_specs(k: int, quick: bool) -> dict[str, str]:
    """The five discretisers' specs at ``k`` actions (cheap trees: ``k`` per sample)."""
    samples = "k=3,m=2" if quick else "k=8,m=3"
    # Quick: 2 teacher states are too few for representative sets of 3 (the default is 8).
    teacher = "states=2,sets=2" if quick else f"actions={k},states=10,sets=5"
    return {
        "uniform": f"uniform:{k}",
        "geo-progression": f"geo-progression:{k}",
        "geo-recession": f"geo-recession:{k}",
        "cheap-trees": f"cheap-trees:n={k},{samples},seed=0",
        "td3": f"td3:teacher=shipped,seed=0,{teacher}",
        "critic": f"critic:k={k}",
    }


def run(envs: tuple[str, ...] | None, quick: bool, hooks: Hooks) -> Report:
    """Compare the discretisers on ``envs`` (default the faithful environments)."""
    k = QUICK_ACTIONS if quick else FULL_ACTIONS
    settings = {**(PAPER_QUICK if quick else PAPER), **(FAITHFUL_QUICK if quick else FAITHFUL)}
    chosen = envs or DEFAULT_ENVS
    rows: list[dict[str, Any]] = []
    for env in chosen:
        warm_up(settings[env])
        for name, spec in discretiser_specs(k, quick).items():
            if name not in DISCRETISERS:
                rows.append(
                    {
                        "env": env,
                        "discretiser": name,
                        "actions": spec,
                        "available": False,
                        "note": f"{name} discretiser not available in this build",
                    }
                )
                continue
            hooks.enter(f"compare {env} {spec}")
            try:
                found = run_search(settings[env], spec, hooks)
            except SpecError as error:
                if name in ("td3", "critic"):
                    # A teacher missing for this environment is a finding of the comparison.
                    rows.append(
                        {
                            "env": env,
                            "discretiser": name,
                            "actions": spec,
                            "available": False,
                            "note": str(error),
                        }
                    )
                    continue
                raise
            row = found.row()
            row.update(
                discretiser=name, available=True, build_seconds=round(found.build_seconds, 4)
            )
            rows.append(row)
    plots = {
        "compare-scores.png": _bars(rows, chosen, "score", "score of the optimal tree"),
        "compare-seconds.png": _bars(rows, chosen, "wall_seconds", "seconds (build + search)"),
    }
    return Report("compare", COLUMNS, tuple(rows), _markdown(rows, chosen, k, settings), plots)


def _bars(rows: list[dict[str, Any]], envs: tuple[str, ...], key: str, label: str) -> bytes:
    names = list(dict.fromkeys(r["discretiser"] for r in rows))
    bars = [
        (
            name,
            [
                next(
                    (r.get(key) for r in rows if r["env"] == env and r["discretiser"] == name), None
                )
                for env in envs
            ],
        )
        for name in names
    ]
    return bar_chart(f"Discretisers: {label}", list(envs), bars, label)


def _markdown(
    rows: list[dict[str, Any]], envs: tuple[str, ...], k: int, settings: dict[str, Any]
) -> str:
    sections = []
    for env in envs:
        setting = settings[env]
        table = []
        for row in (r for r in rows if r["env"] == env):
            if not row["available"]:
                table.append([row["discretiser"], "-", "-", "-", "-", row["note"]])
                continue
            table.append(
                [
                    row["discretiser"],
                    row["n_actions"],
                    number(row["score"]),
                    number(row["seconds"], 4),
                    number(row["build_seconds"], 4),
                    row["action_values"],
                ]
            )
        sections.append(
            f"## {env}\n\nhorizon {setting.horizon}, grid `{setting.grid}`, initial states "
            f"`{setting.initial_states}`, depth {setting.depth}, up to {setting.max_nodes} "
            "splits\n\n"
            + markdown_table(
                ["discretiser", "actions", "score", "search s", "build s", "action values"],
                table,
            )
        )
    return (
        f"# Action discretisers at {k} actions\n\n"
        "Score of the optimal tree, the seconds of its search and the seconds to build the "
        "action set. cheap-trees draws k actions per sample search; its final count is the "
        "union of its top trees' actions.\n\n" + "\n".join(sections)
    )
