"""``--min-return``: proved boxes collect at least the return, refuted ones really collect less.

Every claim is checked with exact rollouts recorded by the trace recorder
(the kernel's own float64 return) and replayed with the IR and gymnasium,
never with the reachability code itself.
"""

from __future__ import annotations

import functools
import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from romanesco.cli import main
from romanesco.envs import make
from romanesco.errors import SpecError
from romanesco.tree import Leaf, Split, TreeDocument, write_tree
from romanesco.verify import record_trace
from romanesco.verify.reach import ReachReport, check_reach
from romanesco.verify.reach_safe import parse_safe, safe_holds
from romanesco.verify.replay import replay_trace

MC = "MountainCarContinuous-v0"
SYNTH_TREE = Split(1, 0.0, Leaf(0.0), Split(0, -0.1200000000000001, Leaf(1.0), Leaf(0.0)))
PENDULUM_TREE = Split(2, 0.0, Leaf(2.0), Leaf(-1.5))


def document(env: str, root: Split) -> TreeDocument:
    return TreeDocument(root, make(env).spec.features)


def outcome(report: ReachReport, points: list[tuple[float, ...]]) -> list[tuple[bool, float]]:
    """(property without the return holds, the episode's return) of each point's exact rollout.

    The rollouts are recorded as a trace and replayed bit for bit with the IR
    and, for the faithful environments, gymnasium.
    """
    env = make(report.env)
    rows = np.array([env.make_state(p) for p in points])
    trace = record_trace(report.tree, report.env, rows, report.horizon)
    for result in replay_trace(trace, ["ir", "gymnasium"]):
        assert result.status in ("ok", "not applicable"), result
    results = []
    for episode in trace.episodes:
        if report.goal:
            holds = episode.terminated
        else:
            formula = parse_safe(report.safe or "", report.names)
            states = [episode.initial_state] + [step.state for step in episode.steps]
            observed = env.observe(np.array(states))
            count = len(env.spec.state_variables)
            extra = [
                k for k, n in enumerate(env.spec.features) if n not in env.spec.state_variables
            ]
            holds = all(
                safe_holds(formula, tuple(s[:count]) + tuple(float(o[k]) for k in extra))
                for s, o in zip(states, observed, strict=True)
            )
        results.append((holds, episode.final_return))
    return results


@functools.cache
def reports() -> dict[str, ReachReport]:
    tree = document(MC, SYNTH_TREE)
    return {
        # From here the tree collects 94.8 (48 pushes of 0.1 each, then the flag's 100).
        "proved": check_reach(
            tree, MC, (-0.5, 0.0), (-0.4999, 0.0), goal=True, min_return=90.0, budget=600
        ),
        "refuted": check_reach(
            tree,
            MC,
            (-0.5, 0.0),
            (-0.4999, 0.0),
            goal=True,
            min_return=94.9,
            budget=600,
            max_boxes=4,
        ),
    }


def test_the_return_bound_is_proved_where_every_rollout_collects_it() -> None:
    report = reports()["proved"]
    assert report.proved and report.min_return == 90.0
    assert "with a return >= 90.0" in report.text()
    assert report.to_json()["property"]["min_return"] == 90.0
    rng = np.random.default_rng(0)
    points = [(float(rng.uniform(-0.5, -0.4999)), 0.0) for _ in range(20)]
    for holds, ret in outcome(report, [*points, (-0.5, 0.0), (-0.4999, 0.0)]):
        assert holds and ret >= 90.0


def test_a_return_bound_above_what_the_tree_collects_is_refuted_with_replayed_rollouts() -> None:
    report = reports()["refuted"]
    refuted = [box for box in report.boxes if box.verdict == "refuted"]
    assert refuted and not any(box.verdict == "proved" for box in report.boxes)
    points = [box.counterexample for box in refuted if box.counterexample is not None]
    for box in refuted:
        assert "< 94.9" in box.reason and "gymnasium" in box.reason
    for (holds, ret), point in zip(outcome(report, points), points, strict=True):
        # It does reach the goal: only the return fails.
        assert holds and ret < 94.9, point


@settings(max_examples=8, deadline=None)
@given(
    theta=st.floats(-0.3, 0.3),
    size=st.sampled_from([0.0, 1e-6, 1e-3, 0.02]),
    horizon=st.integers(1, 12),
    bound=st.floats(-6.0, 0.0),
)
def test_proved_pendulum_boxes_collect_the_return_and_refuted_ones_do_not(
    theta: float, size: float, horizon: int, bound: float
) -> None:
    report = check_reach(
        document("Pendulum-v1", PENDULUM_TREE),
        "Pendulum-v1",
        (theta, -0.1),
        (theta + size, -0.1 + size),
        safe="theta_dot <= 100",
        horizon=horizon,
        min_return=bound,
        budget=600,
        max_boxes=6,
    )
    rng = np.random.default_rng(1)
    for box in report.boxes:
        if box.verdict == "proved":
            points = [tuple(float(v) for v in rng.uniform(box.lo, box.hi)) for _ in range(4)]
            for holds, ret in outcome(report, [*points, box.lo, box.hi]):
                assert holds and ret >= bound, (box, ret)
        elif box.verdict == "refuted":
            assert box.counterexample is not None
            [(holds, ret)] = outcome(report, [box.counterexample])
            assert ret < bound


def test_a_non_finite_return_bound_is_refused() -> None:
    with pytest.raises(SpecError, match="--min-return"):
        check_reach(
            document(MC, SYNTH_TREE), MC, (-0.5, 0.0), (-0.5, 0.0), goal=True, min_return=np.inf
        )


def test_the_cli_takes_min_return_and_refuses_a_bad_one(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    tree = tmp_path / "tree.json"
    write_tree(document(MC, SYNTH_TREE), tree)
    out = tmp_path / "out"
    base = ["verify", "reach", str(tree), "--env", MC, "--box", "-0.5:-0.5,0:0", "--goal"]
    assert main([*base, "--min-return", "94", "--out", str(out)]) == 0
    data = json.loads((out / "reach.json").read_text(encoding="utf-8"))
    assert data["property"]["min_return"] == 94.0 and data["proved_fraction"] == 1.0
    assert main([*base, "--min-return", "95", "--out", str(out)]) == 1
    assert "ends with the return 94.8" in capsys.readouterr().out
    for bad in ("nan", "inf", "lots"):
        with pytest.raises(SystemExit) as stop:
            main([*base, "--min-return", bad, "--out", str(tmp_path / "bad")])
        assert stop.value.code == 2
        assert "--min-return must be a finite number" in capsys.readouterr().err
    assert not (tmp_path / "bad").exists()
