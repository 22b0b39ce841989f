"""Experiment 1 (the paper's Figure 4): uniform sets of growing size, pruned and naive.

For each size the pruned search runs, then the naive one (every tree rolled
out in the same compiled kernel, ``prune=False``), and the two must return
the same tree with the same score bit for bit. The naive search grows fast:
a naive run whose predicted time (the space's size at the last naive run's
rate) exceeds ``naive_cap`` seconds is skipped and recorded as skipped.
"""

from __future__ import annotations

from typing import Any

from romanesco.experiments import _paper
from romanesco.experiments._plots import line_panels
from romanesco.experiments._report import Hooks, Report, markdown_table, number
from romanesco.experiments._runs import Run, run_search, warm_up
from romanesco.experiments._settings import PAPER, PAPER_QUICK, Setting
from romanesco.search import SearchSpace, resolve_config

__all__ = ["COLUMNS", "DEFAULT_ENVS", "FULL_SIZES", "QUICK_SIZES", "run"]

DEFAULT_ENVS = ("broccoli/mcc",)
FULL_SIZES = (4, 5, 6, 7, 8, 9)  # the paper's Figure 4
QUICK_SIZES = (2, 3, 4)
NAIVE_CAP_SECONDS = 600.0

COLUMNS = (
    "env",
    "actions",
    "n_actions",
    "action_values",
    "search",
    "prune",
    "score",
    "score_hex",
    "goal",
    "trees_considered",
    "rollouts",
    "env_steps",
    "seconds",
    "same_as_pruned",
    "skipped",
    "tree",
)


def run(
    envs: tuple[str, ...] | None,
    quick: bool,
    hooks: Hooks,
    *,
    naive_cap: float | None = None,
) -> Report:
    """Run experiment 1 on ``envs`` (default broccoli/mcc) and report it."""
    settings = PAPER_QUICK if quick else PAPER
    sizes = QUICK_SIZES if quick else FULL_SIZES
    cap = (None if quick else NAIVE_CAP_SECONDS) if naive_cap is None else naive_cap
    rows: list[dict[str, Any]] = []
    failures: list[str] = []
    plots: dict[str, bytes] = {}
    sections = []
    for env in envs or DEFAULT_ENVS:
        setting = settings[env]
        warm_up(setting)
        env_rows = _one_env(setting, sizes, cap, hooks, failures)
        rows += env_rows
        # The paper's points only match the full settings.
        paper = not quick and env == "broccoli/mcc"
        plots[f"exp1-{_slug(env)}.png"] = _plot(env, env_rows, paper)
        sections.append(_section(env, env_rows, paper))
    markdown = (
        "# Experiment 1: uniform action sets, pruned against naive search\n\n"
        "The paper's Figure 4 (depth 2, up to 3 predicates). Both searches must find the "
        "same tree with the same score (bit for bit); rollouts are trees times initial "
        f"states. {_cap_text(cap)}\n\n" + "\n".join(sections) + _failures_text(failures)
    )
    return Report("exp1", COLUMNS, tuple(rows), markdown, plots, failures=tuple(failures))


def _one_env(
    setting: Setting,
    sizes: tuple[int, ...],
    cap: float | None,
    hooks: Hooks,
    failures: list[str],
) -> list[dict[str, Any]]:
    rows: list[dict[str, Any]] = []
    rate: float | None = None  # naive seconds per tree, from the last naive run
    for n in sizes:
        actions = f"uniform:{n}"
        hooks.enter(f"exp1 {setting.env} {actions} pruned")
        pruned = run_search(setting, actions, hooks, prune=True)
        rows.append(_row(pruned, "pruned"))
        size = _space_size(setting, actions)
        predicted = None if rate is None else size * rate
        if cap is not None and predicted is not None and predicted > cap:
            rows.append(
                {
                    "env": setting.env,
                    "actions": actions,
                    "n_actions": n,
                    "search": "naive",
                    "skipped": f"predicted {predicted:.0f} s > cap {cap:.0f} s",
                }
            )
            continue
        hooks.enter(f"exp1 {setting.env} {actions} naive")
        naive = run_search(setting, actions, hooks, prune=False)
        rate = naive.result.stats.seconds / max(naive.result.stats.trees_considered, 1)
        same = _same(pruned, naive)
        if not same:
            failures.append(
                f"{setting.env} {actions}: pruned found score {pruned.result.score!r} with tree "
                f"{pruned.tree_json}, naive {naive.result.score!r} with tree {naive.tree_json}"
            )
        rows.append({**_row(naive, "naive"), "same_as_pruned": same})
    return rows


def _row(run: Run, search: str) -> dict[str, Any]:
    row = run.row()
    row["search"] = search
    return row


def _same(pruned: Run, naive: Run) -> bool:
    """Same tree, same goal flag, same score bits."""
    a, b = pruned.result, naive.result
    same_tree = pruned.tree_json == naive.tree_json
    return same_tree and a.goal == b.goal and a.score.hex() == b.score.hex()


def _space_size(setting: Setting, actions: str) -> int:
    _, config = resolve_config(setting.env, actions=actions, **setting.search_arguments())
    return SearchSpace(config.grid, config.actions, config.depth, config.max_nodes).count()


def _plot(env: str, rows: list[dict[str, Any]], paper: bool) -> bytes:
    panels = []
    for key, label in (
        ("seconds", "runtime (s)"),
        ("rollouts", "rollouts"),
        ("trees_considered", "trees considered"),
    ):
        lines = []
        for search, style in (("pruned", "o-"), ("naive", "s-")):
            points = [r for r in rows if r["search"] == search]
            lines.append(
                (
                    f"ours {search}",
                    [r["n_actions"] for r in points],
                    [r.get(key) for r in points],
                    style,
                )
            )
        if paper and key != "rollouts":
            for prune, style in ((True, "o--"), (False, "s--")):
                figure = [p for p in _paper.FIGURE_4 if p.prune == prune]
                lines.append(
                    (
                        f"paper {'pruned' if prune else 'naive'}",
                        [p.n_actions for p in figure],
                        [float(getattr(p, key)) for p in figure],
                        style,
                    )
                )
        panels.append((label, lines))
    return line_panels(f"Experiment 1: {env}, uniform actions", "number of actions", panels)


def _section(env: str, rows: list[dict[str, Any]], with_paper: bool) -> str:
    paper = {(p.n_actions, p.prune): p for p in _paper.FIGURE_4} if with_paper else {}
    table = []
    for row in rows:
        point = paper.get((row["n_actions"], row["search"] == "pruned"))
        if row.get("skipped"):
            ours = ["skipped: " + row["skipped"], "-", "-", "-", "-"]
        else:
            same = "" if row["search"] == "pruned" else ("yes" if row["same_as_pruned"] else "NO")
            ours = [
                number(row["score"]),
                number(row["trees_considered"]),
                number(row["rollouts"]),
                number(row["seconds"], 3),
                same,
            ]
        theirs = (
            ["-", "-", "-"]
            if point is None
            else [number(point.score), number(point.trees_considered), number(point.seconds, 4)]
        )
        table.append([row["n_actions"], row["search"], *ours, *theirs])
    header = [
        "actions",
        "search",
        "score",
        "trees",
        "rollouts",
        "seconds",
        "same tree",
        "paper score",
        "paper trees",
        "paper seconds",
    ]
    return f"## {env}\n\n" + markdown_table(header, table)


def _cap_text(cap: float | None) -> str:
    if cap is None:
        return "Every naive search runs."
    return f"Naive searches predicted to take longer than {cap:.0f} s are skipped."


def _failures_text(failures: list[str]) -> str:
    if not failures:
        return "\nPruned and naive search found the same tree and score at every size run.\n"
    return "\n## CHECK FAILED: pruned differs from naive\n\n" + "".join(
        f"- {f}\n" for f in failures
    )


def _slug(env: str) -> str:
    return env.replace("/", "-")
