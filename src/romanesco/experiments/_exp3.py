"""Experiment 3 (the paper's Tables 2 and 3): cheap trees, with Theorem 1 checked twice.

Each environment runs the paper's Algorithm 1 (``cheap-trees``: 8 sample
searches over 6 actions drawn uniformly, 3 on each side of 0 and rounded to
2 decimals as in the paper's scripts, then the final search over the actions
of the top 3 trees). Its Theorem 1 certificate must hold, and the verifier
(:func:`romanesco.verify.theorem1.check_theorem1`) re-checks it from the
result JSON, re-evaluating every sampled tree; ``exp3-ENV-result.json`` is
that JSON, for ``romanesco verify theorem1``.
"""

from __future__ import annotations

import json
import statistics
from typing import Any

from romanesco.experiments import _paper
from romanesco.experiments._plots import bar_chart
from romanesco.experiments._report import Hooks, Report, markdown_table, number
from romanesco.experiments._runs import run_search, warm_up
from romanesco.experiments._settings import CHEAP_TREES_GRIDS, PAPER, PAPER_QUICK
from romanesco.search import Result
from romanesco.verify.theorem1 import check_theorem1

__all__ = ["COLUMNS", "DEFAULT_ENVS", "FULL_SPEC", "QUICK_SPEC", "run"]

DEFAULT_ENVS = ("broccoli/mcc", "broccoli/penc", "broccoli/cpc")
FULL_SPEC = "cheap-trees:n=6,k=8,m=3,seed=0,round=2"
QUICK_SPEC = "cheap-trees:n=4,k=3,m=2,seed=0,round=2"

COLUMNS = (
    "env",
    "actions",
    "samples",
    "sample_scores",
    "sample_seconds",
    "sample_mean_score",
    "sample_max_score",
    "sample_mean_seconds",
    "sample_min_seconds",
    "final_actions_values",
    "score",
    "score_hex",
    "goal",
    "trees_considered",
    "seconds",
    "unique_sampled_actions",
    "final_actions",
    "reduction",
    "certificate_holds",
    "precondition_holds",
    "verifier_ok",
    "verifier_problems",
    "result_file",
    "tree",
)


def run(envs: tuple[str, ...] | None, quick: bool, hooks: Hooks) -> Report:
    """Run experiment 3 on ``envs`` (default the three paper variants) and report it."""
    spec = QUICK_SPEC if quick else FULL_SPEC
    chosen = envs or DEFAULT_ENVS
    rows, extra, failures = [], {}, []
    for env in chosen:
        setting = (PAPER_QUICK if quick else PAPER)[env]
        if not quick and env in CHEAP_TREES_GRIDS:
            setting = setting.replace(grid=CHEAP_TREES_GRIDS[env])
        warm_up(setting)
        hooks.enter(f"exp3 {env} {spec}")
        found = run_search(setting, spec, hooks)
        result = found.result
        sample_seconds = [t for name, t in found.stages if name.startswith("sample")]
        document = json.loads(result.dumps())
        name = f"exp3-{env.replace('/', '-')}-result.json"
        extra[name] = json.dumps(document, indent=2) + "\n"
        row = _row(env, spec, document, result, sample_seconds)
        check = check_theorem1(Result.from_json(document), document["discretiser"])
        row.update(
            result_file=name,
            verifier_ok=check.ok,
            verifier_problems="; ".join(check.problems),
        )
        if not row["certificate_holds"]:
            failures.append(f"{env}: the recorded Theorem 1 certificate does not hold")
        if not check.ok:
            failures.append(
                f"{env}: the verifier rejects the certificate (holds {check.holds}): "
                + ("; ".join(check.problems) or "the bound fails")
            )
        rows.append(row)
    plots = {f"exp3-{r['env'].replace('/', '-')}.png": _plot(r) for r in rows}
    markdown = _markdown(rows, spec, failures)
    return Report("exp3", COLUMNS, tuple(rows), markdown, plots, extra, tuple(failures))


def _row(
    env: str, spec: str, document: dict[str, Any], result: Result, sample_seconds: list[float]
) -> dict[str, Any]:
    record = document["discretiser"]
    scores = [float(s["score"]) for s in record["samples"]]
    certificate, reduction = record["certificate"], record["reduction"]
    return {
        "env": env,
        "actions": spec,
        "samples": len(scores),
        "sample_scores": " ".join(repr(s) for s in scores),
        "sample_seconds": " ".join(f"{s:.4f}" for s in sample_seconds),
        "sample_mean_score": statistics.fmean(scores),
        "sample_max_score": max(scores),
        "sample_mean_seconds": round(statistics.fmean(sample_seconds), 4),
        "sample_min_seconds": round(min(sample_seconds), 4),
        "final_actions_values": " ".join(repr(a) for a in result.config.actions.values),
        "score": result.score,
        "score_hex": result.score.hex(),
        "goal": result.goal,
        "trees_considered": result.stats.trees_considered,
        "seconds": round(result.stats.seconds, 4),
        "unique_sampled_actions": reduction["unique_sampled_actions"],
        "final_actions": reduction["final_actions"],
        "reduction": reduction["reduction"],
        "certificate_holds": certificate["holds"] and certificate["precondition_holds"],
        "precondition_holds": certificate["precondition_holds"],
        "tree": json.dumps(document["tree"]["root"], sort_keys=True),
    }


def _plot(row: dict[str, Any]) -> bytes:
    scores = [float(s) for s in row["sample_scores"].split()]
    labels = [f"s{i + 1}" for i in range(len(scores))] + ["final"]
    return bar_chart(
        f"Experiment 3: {row['env']}, sample trees and the final tree",
        labels,
        [("score", [*scores, row["score"]])],
        "score",
        reference=row["sample_max_score"],
        reference_label="best sample (Theorem 1 bound)",
    )


def _markdown(rows: list[dict[str, Any]], spec: str, failures: list[str]) -> str:
    table2 = {p.env: p for p in _paper.TABLE_2}
    table3 = {p.env: p for p in _paper.TABLE_3}
    full = spec == FULL_SPEC
    scores, times, actions = [], [], []
    for row in rows:
        env = row["env"]
        offset = _paper.PAPER_SCORE_OFFSET.get(env, 0.0)
        two = table2.get(env) if full else None
        three = table3.get(env) if full else None
        scores.append(
            [
                env,
                number(row["sample_mean_score"] + offset),
                number(row["sample_max_score"] + offset),
                number(row["score"] + offset),
                *(
                    ["-"] * 3
                    if two is None
                    else [
                        number(two.sample_mean_score),
                        number(two.sample_max_score),
                        number(two.final_score),
                    ]
                ),
                "yes" if row["certificate_holds"] else "NO",
                "yes" if row["verifier_ok"] else "NO",
            ]
        )
        times.append(
            [
                env,
                number(row["sample_mean_seconds"], 4),
                number(row["sample_min_seconds"], 4),
                number(row["seconds"], 4),
                *(
                    ["-"] * 3
                    if two is None
                    else [
                        number(two.sample_mean_seconds, 5),
                        number(two.sample_min_seconds, 5),
                        number(two.final_seconds, 6),
                    ]
                ),
            ]
        )
        actions.append(
            [
                env,
                row["unique_sampled_actions"],
                row["final_actions"],
                f"{100 * row['reduction']:.1f}%",
                *(
                    ["-"] * 3
                    if three is None
                    else [
                        three.unique_actions,
                        three.final_actions,
                        f"{100 * three.reduction:.1f}%",
                    ]
                ),
            ]
        )
    verdict = (
        "The Theorem 1 certificate holds on every run, and the verifier agrees."
        if not failures
        else "## CHECK FAILED\n\n" + "".join(f"- {f}\n" for f in failures)
    )
    return (
        f"# Experiment 3: cheap trees (`{spec}`)\n\n"
        "Scores as the paper prints them (Pendulum without its 10000).\n\n"
        "## Scores (Table 2)\n\n"
        + markdown_table(
            [
                "env",
                "sample mean",
                "sample max",
                "final",
                "paper mean",
                "paper max",
                "paper final",
                "certificate",
                "verifier",
            ],
            scores,
        )
        + "\n## Runtime in seconds (Table 2)\n\n"
        + markdown_table(
            ["env", "sample mean", "sample min", "final", "paper mean", "paper min", "paper final"],
            times,
        )
        + "\n## Actions (Table 3)\n\n"
        + markdown_table(
            [
                "env",
                "unique sampled",
                "final search",
                "reduction",
                "paper unique",
                "paper final",
                "paper reduction",
            ],
            actions,
        )
        + "\n"
        + verdict
        + "\n"
    )
