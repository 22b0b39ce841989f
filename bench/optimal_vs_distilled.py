"""The optimal tree against the distilled tree (and the teacher), measured the RL user's way.

For each faithful environment and depth 1 and 2:

- the optimal tree: ``romanesco.synthesise`` with ``romanesco synth``'s
  defaults (actions ``uniform:3``, grid ``count:9``, initial states
  ``gym-seeds:0-9``, worst-case return, full trees of the depth);
- the distilled tree: ``romanesco.distil.distil`` from the shipped TD3
  teacher with the same size limits (8 DAgger rounds of 10 episodes,
  beta 0.5, 10 held-out episodes, seed 0);
- the shipped TD3 teacher itself (its stable-baselines3 policy).

All three are evaluated by ``stable_baselines3.common.evaluation.evaluate_policy``
over the same 100 episodes of the real gymnasium environment: a
``make_vec_env`` of 100 envs seeded 1000..1099, one episode each (start
states held out from the search's seeds 0-9). Each tree's returns are
checked against romanesco's own rollouts from ``gym-seeds:1000-1099``, bit
for bit after Monitor's summing and rounding to 6 decimals. Both trees are
written to ``bench/results/optimal_vs_distilled/`` and checked with
``romanesco verify exports``.

Then the warm start: each depth-2 search again with ``incumbent=`` the
depth-1 optimum, with the depth-2 distilled tree moved into the search
space (each threshold to the nearest grid threshold of its feature, each
action to the nearest action of the set) and, as the most a warm start can
give, with the depth-2 optimum itself; the figures are the incumbent's
score, trees, rollouts and steps with and without, and the check that tree
and score are identical.

Writes ``bench/results/optimal_vs_distilled.json`` and ``.md``, with the
machine and the load average around each step.

Run: ``python bench/optimal_vs_distilled.py [--env ID ...] [--episodes N]``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.evaluation import evaluate_policy

import romanesco
from romanesco._atomic import write_text_atomic
from romanesco.distil import distil
from romanesco.envs import gymnasium_id_of, make
from romanesco.experiments._machine import machine
from romanesco.policy import TreePolicy
from romanesco.search import ActionSet, PredicateGrid, Result
from romanesco.search import evaluate as tree_returns
from romanesco.teacher import SHIPPED, shipped_teacher
from romanesco.tree import Leaf, Node, Split, TreeDocument, format_tree, write_tree
from romanesco.verify import record_trace

RESULTS = Path(__file__).parent / "results"
TREES = RESULTS / "optimal_vs_distilled"
SEARCH = {"actions": "uniform:3", "grid": "count:9", "initial_states": "gym-seeds:0-9"}
DISTIL = {"rounds": 8, "episodes": 10, "validation": 10, "beta": 0.5, "seed": 0}
FIRST_SEED = 1000


def load() -> float:
    return float(Path("/proc/loadavg").read_text().split()[0])


def evaluate(model: Any, env_id: str, episodes: int) -> dict[str, Any]:
    """``evaluate_policy`` over ``episodes`` envs seeded FIRST_SEED.., one episode each."""
    gym_id = gymnasium_id_of(env_id)
    venv = make_vec_env(gym_id, n_envs=episodes, seed=FIRST_SEED)
    started = time.perf_counter()
    returns, lengths = evaluate_policy(
        model, venv, n_eval_episodes=episodes, return_episode_rewards=True
    )
    seconds = time.perf_counter() - started
    venv.close()
    horizon = make(env_id).spec.horizon
    return {
        "mean": float(np.mean(returns)),
        "std": float(np.std(returns)),
        "min": float(np.min(returns)),
        "max": float(np.max(returns)),
        "episodes": len(returns),
        "ended_before_horizon": int(sum(1 for n in lengths if n < horizon)),
        "seconds": seconds,
        "returns_and_lengths": sorted(zip(map(float, returns), map(int, lengths), strict=True)),
    }


def own_rollouts(document: TreeDocument, env_id: str, episodes: int) -> list[tuple[float, int]]:
    """romanesco's rollouts from the same starts, summed and rounded as Monitor does."""
    env = make(env_id)
    states = env.initial_states(f"gym-seeds:{FIRST_SEED}-{FIRST_SEED + episodes - 1}")
    trace = record_trace(document, env_id, [tuple(s) for s in states], env.spec.horizon)
    return sorted(
        (round(sum(step.reward for step in e.steps), 6), len(e.steps)) for e in trace.episodes
    )


def verify_exports(path: Path) -> dict[str, Any]:
    command = [sys.executable, "-m", "romanesco", "verify", "exports", str(path)]
    done = subprocess.run(command, capture_output=True, text=True, check=False)
    return {"exit_code": done.returncode, "report": done.stdout.strip().splitlines()}


def snapped(tree: Node, grid: PredicateGrid, actions: ActionSet) -> Node:
    """The tree moved into the space: nearest grid threshold, nearest action (lower on ties)."""
    if isinstance(tree, Leaf):
        values = np.array(actions.values)
        return Leaf(float(values[np.argmin(np.abs(values - tree.action))]))
    thresholds = np.array(grid.thresholds[tree.feature])
    nearest = float(thresholds[np.argmin(np.abs(thresholds - tree.threshold))])
    return Split(
        tree.feature, nearest, snapped(tree.le, grid, actions), snapped(tree.gt, grid, actions)
    )


def stats(result: Result) -> dict[str, Any]:
    s = result.stats
    return {
        "trees": s.trees_considered,
        "rollouts": s.rollouts,
        "steps": s.env_steps,
        "seconds": s.seconds,
        "load": load(),
    }


def search(env_id: str, depth: int, incumbent: Node | None = None) -> Result:
    return romanesco.synthesise(env_id, depth=depth, workers=1, incumbent=incumbent, **SEARCH)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--env", action="append", choices=SHIPPED, default=None)
    parser.add_argument("--episodes", type=int, default=100)
    args = parser.parse_args()
    TREES.mkdir(parents=True, exist_ok=True)
    rows: list[dict[str, Any]] = []
    warm: list[dict[str, Any]] = []
    began = time.perf_counter()
    for env_id in args.env or SHIPPED:
        teacher = shipped_teacher(env_id)
        teacher_figures = evaluate(teacher.policy, env_id, args.episodes)
        print(f"{env_id} teacher: mean {teacher_figures['mean']:.6g}", flush=True)
        optima: dict[int, Result] = {}
        distilled: dict[int, TreeDocument] = {}
        for depth in (1, 2):
            row: dict[str, Any] = {"env": env_id, "depth": depth, "teacher": teacher_figures}
            load_before = load()
            started = time.perf_counter()
            optimum = search(env_id, depth)
            optima[depth] = optimum
            row["optimal"] = {
                "actions": list(optimum.config.actions.values),
                "action_spec": SEARCH["actions"],
                "grid": SEARCH["grid"],
                "search_initial_states": SEARCH["initial_states"],
                "search_score": optimum.score,
                "search_goal": optimum.goal,
                "search": {**stats(optimum), "load_before": load_before},
                "seconds_with_compile": time.perf_counter() - started,
                "tree": format_tree(optimum.tree.root, optimum.tree.features),
            }
            started = time.perf_counter()
            load_before = load()
            made = distil(env_id, depth=depth, **DISTIL)
            distilled[depth] = made.tree
            row["distilled"] = {
                "settings": {
                    k: v for k, v in made.settings.items() if k != "held_out_initial_states"
                },
                "chosen_round": made.chosen_round,
                "samples": made.rounds[made.chosen_round]["samples"],
                "seconds": time.perf_counter() - started,
                "load_before": load_before,
                "load_after": load(),
                "tree": format_tree(made.tree.root, made.tree.features),
            }
            for kind, document in (("optimal", optimum.tree), ("distilled", made.tree)):
                path = TREES / f"{env_id.replace('/', '-')}-depth{depth}-{kind}.json"
                write_tree(document, path)
                figures = evaluate(TreePolicy(document), env_id, args.episodes)
                ours = own_rollouts(document, env_id, args.episodes)
                figures["equals_own_rollouts"] = ours == [
                    tuple(p) for p in figures["returns_and_lengths"]
                ]
                figures["verify_exports"] = verify_exports(path)
                figures["file"] = str(path.relative_to(RESULTS.parent.parent))
                row[kind].update({"evaluation": figures})
            rows.append(row)
            print(
                f"{env_id} depth {depth}: optimal {row['optimal']['evaluation']['mean']:.6g}, "
                f"distilled {row['distilled']['evaluation']['mean']:.6g}, "
                f"teacher {teacher_figures['mean']:.6g}",
                flush=True,
            )
        config = optima[2].config
        plain = stats(optima[2])
        for name, incumbent in (
            ("depth-1 optimum", optima[1].tree.root),
            ("distilled depth 2, snapped", snapped(distilled[2].root, config.grid, config.actions)),
            ("the depth-2 optimum itself", optima[2].tree.root),
        ):
            env = make(env_id)
            returns = tree_returns(env, [incumbent], config.initial_state_array, config.horizon)
            seeded = search(env_id, 2, incumbent)
            same = (seeded.tree == optima[2].tree) and (seeded.score == optima[2].score)
            warm.append({
                "env": env_id,
                "depth": 2,
                "incumbent": name,
                "incumbent_tree": format_tree(incumbent, config_features(env_id)),
                "incumbent_score": float(np.min(returns.returns[0])),
                "optimum_score": optima[2].score,
                "without": plain,
                "with": stats(seeded),
                "identical_tree_and_score": same,
            })  # fmt: skip
            print(f"{env_id} incumbent {name}: {warm[-1]['with']} vs {plain}; same {same}")
        write(args.episodes, rows, warm, time.perf_counter() - began)


def write(
    episodes: int, rows: list[dict[str, Any]], warm: list[dict[str, Any]], seconds: float
) -> None:
    """Write what is measured so far (after each environment), JSON and Markdown."""
    record = {
        "machine": machine(),
        "total_seconds": seconds,
        "episodes": episodes,
        "evaluation": f"evaluate_policy on make_vec_env(ID, n_envs={episodes}, "
        f"seed={FIRST_SEED}), one episode per env",
        "search": SEARCH,
        "distil": DISTIL,
        "rows": rows,
        "warm_start": warm,
        "cpu_count": os.cpu_count(),
    }
    write_text_atomic(RESULTS / "optimal_vs_distilled.json", json.dumps(record, indent=2) + "\n")
    write_text_atomic(RESULTS / "optimal_vs_distilled.md", markdown(record))


def config_features(env_id: str) -> tuple[str, ...]:
    return make(env_id).spec.features


def markdown(record: dict[str, Any]) -> str:
    lines = [
        f"# Optimal against distilled, {record['episodes']} episodes each",
        "",
        f"{record['evaluation']}; optimal: {record['search']}; distilled: {record['distil']}.",
        "",
        "| environment | depth | optimal (actions) | distilled | teacher |",
        "|---|---|---|---|---|",
    ]
    for row in record["rows"]:
        o, d, t = row["optimal"], row["distilled"], row["teacher"]
        cell = lambda e: f"{e['mean']:.2f} ± {e['std']:.2f} (min {e['min']:.2f})"  # noqa: E731
        lines.append(
            f"| {row['env']} | {row['depth']} | {cell(o['evaluation'])} "
            f"({', '.join(repr(a) for a in o['actions'])}) | {cell(d['evaluation'])} | {cell(t)} |"
        )
    lines += [
        "",
        "## Warm start (depth 2)",
        "",
        "| environment | incumbent (its score; the optimum's) | trees | rollouts | steps "
        "| identical |",
        "|---|---|---|---|---|---|",
    ]
    for w in record["warm_start"]:
        a, b = w["without"], w["with"]
        lines.append(
            f"| {w['env']} | {w['incumbent']} ({w['incumbent_score']:.6g}; "
            f"{w['optimum_score']:.6g}) | {a['trees']:,} -> {b['trees']:,} | "
            f"{a['rollouts']:,} -> {b['rollouts']:,} | {a['steps']:,} -> {b['steps']:,} | "
            f"{'yes' if w['identical_tree_and_score'] else 'NO'} |"
        )
    lines += ["", "Machine: " + ", ".join(f"{k} {v}" for k, v in record["machine"].items()), ""]
    return "\n".join(lines)


if __name__ == "__main__":
    main()
