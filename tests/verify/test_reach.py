"""``check_reach``: proved boxes are sound, refuted ones really fail, failing trees are not proved.

Every claim is checked against exact rollouts with the real kernels and the
tree IR (and the recorded traces of the counterexamples), never against the
reachability code itself.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from romanesco.envs import make
from romanesco.errors import SpecError
from romanesco.tree import Leaf, Node, Split, TreeDocument
from romanesco.verify import record_trace
from romanesco.verify.reach import ReachBox, ReachReport, check_reach, reach_names
from romanesco.verify.reach_safe import parse_safe, safe_holds

# What `romanesco synth` finds by default for MountainCarContinuous-v0 (gym-seeds:0-9).
SYNTH_TREE = Split(1, 0.0, Leaf(0.0), Split(0, -0.1200000000000001, Leaf(1.0), Leaf(0.0)))
MC = "MountainCarContinuous-v0"


NAMES = [
    "mc-goal",
    "mc-mutant",
    "bmc-goal",
    "pendulum-safe",
    "penc-safe",
    "cpc-safe",
    "cartpole-safe",
]


def document(env: str, root: Node) -> TreeDocument:
    return TreeDocument(root, make(env).spec.features)


@functools.cache
def reports() -> dict[str, ReachReport]:
    """A few reports, computed once: goal and safe properties over six environments.

    Every report but the mutant's finishes by itself well inside its budget; the
    mutant's is cut by a box limit, so the reports do not depend on the machine's load.
    """
    return {
        "mc-goal": check_reach(
            document(MC, SYNTH_TREE), MC, (-0.6, 0.0), (-0.58, 0.0), goal=True, budget=600
        ),
        # Horizon 130 is too short from part of the box (the tree needs 115 to 154 actions).
        "mc-mutant": check_reach(
            document(MC, SYNTH_TREE),
            MC,
            (-0.6, 0.0),
            (-0.4, 0.0),
            goal=True,
            horizon=130,
            budget=600,
            max_boxes=100,  # deterministic: the same boxes however loaded the machine
        ),
        "bmc-goal": check_reach(
            document(
                "broccoli/mcc", Split(1, 0.0, Leaf(0.0), Split(0, -0.12, Leaf(1.0), Leaf(0.0)))
            ),
            "broccoli/mcc",
            (-0.52, 0.0),
            (-0.5, 0.0),
            goal=True,
            budget=600,
        ),
        "pendulum-safe": check_reach(
            document("Pendulum-v1", Split(2, 0.0, Leaf(2.0), Leaf(-2.0))),
            "Pendulum-v1",
            (0.1, 0.5),
            (0.11, 0.51),
            safe="theta_dot <= 3 and theta_dot >= -3 and cos_theta > 0.9",
            horizon=15,
            budget=600,
        ),
        # A safe set the bang-bang pendulum leaves from part of the box.
        "penc-safe": check_reach(
            document("broccoli/penc", Split(1, 0.0, Leaf(2.0), Leaf(-2.0))),
            "broccoli/penc",
            (0.3, 0.0),
            (0.301, 0.001),
            safe="theta_dot <= 3 and theta_dot >= -3 and theta <= 1",
            horizon=20,
            budget=600,
        ),
        "cpc-safe": check_reach(
            document("broccoli/cpc", Split(3, 0.0, Leaf(-1.0), Leaf(1.0))),
            "broccoli/cpc",
            (-0.001,) * 4,
            (0.001,) * 4,
            safe="theta <= 0.05 and theta >= -0.05",
            horizon=20,
            budget=600,
        ),
        "cartpole-safe": check_reach(
            document("CartPoleContinuous-v1", Split(3, 0.0, Leaf(-1.0), Leaf(1.0))),
            "CartPoleContinuous-v1",
            (-0.001,) * 4,
            (0.001,) * 4,
            safe="pole_angle <= 0.05 and pole_angle >= -0.05",
            horizon=20,
            budget=600,
        ),
    }


def failure(report: ReachReport, point: tuple[float, ...]) -> str | None:
    """How the exact rollout from ``point`` fails the report's property (None: it holds).

    Independent of the reachability code: the trace recorder's rollout and
    the property evaluated on every recorded state.
    """
    env = make(report.env)
    trace = record_trace(report.tree, report.env, [env.make_state(point)], report.horizon)
    episode = trace.episodes[0]
    if report.goal:
        return None if episode.terminated else "no goal"
    names = reach_names(env)
    formula = parse_safe(report.safe or "", names)
    states = [episode.initial_state] + [step.state for step in episode.steps]
    observations = env.observe(np.array(states))
    flags = [episode.initial_terminated] + [step.terminated for step in episode.steps]
    extra = [k for k, name in enumerate(env.spec.features) if name not in env.spec.state_variables]
    count = len(env.spec.state_variables)
    for state, observation, flag in zip(states, observations, flags, strict=True):
        values = tuple(state[:count]) + tuple(float(observation[k]) for k in extra)
        if not safe_holds(formula, values):
            return "unsafe"
        if flag and not env.spec.goal:
            return "terminated"
    return None


def proved_boxes(name: str) -> list[ReachBox]:
    return [box for box in reports()[name].boxes if box.verdict == "proved"]


@pytest.mark.parametrize("name", NAMES)
def test_each_report_proves_something_and_covers_the_box(name: str) -> None:
    report = reports()[name]
    assert proved_boxes(name), report.text()
    assert {box.verdict for box in report.boxes} <= {"proved", "refuted", "unknown"}
    # The boxes tile the initial box: disjoint, ordered, and their shares add up.
    assert math.isclose(math.fsum(box.fraction for box in report.boxes), 1.0, rel_tol=1e-9)
    for box in report.boxes:
        assert all(
            a <= lo <= hi <= b
            for a, lo, hi, b in zip(report.lo, box.lo, box.hi, report.hi, strict=True)
        )


@pytest.mark.parametrize("name", NAMES)
@settings(max_examples=25, deadline=None)
@given(choice=st.integers(0, 10**6), where=st.lists(st.floats(0.0, 1.0), min_size=4, max_size=4))
def test_every_initial_state_in_a_proved_box_satisfies_the_property(
    name: str, choice: int, where: list[float]
) -> None:
    boxes = proved_boxes(name)
    box = boxes[choice % len(boxes)]
    point = tuple(
        min(max(lo + w * (hi - lo), lo), hi)
        for lo, hi, w in zip(box.lo, box.hi, where, strict=False)
    )
    assert failure(reports()[name], point) is None


@pytest.mark.parametrize("name", NAMES)
def test_the_corners_of_every_proved_box_satisfy_the_property(name: str) -> None:
    for box in proved_boxes(name):
        assert failure(reports()[name], box.lo) is None
        assert failure(reports()[name], box.hi) is None


@pytest.mark.parametrize("name", ["mc-mutant", "penc-safe"])
def test_every_counterexample_really_fails_and_lies_in_its_box(name: str) -> None:
    report = reports()[name]
    refuted = [box for box in report.boxes if box.verdict == "refuted"]
    assert refuted, report.text()
    for box in refuted:
        assert box.counterexample is not None
        assert all(
            lo <= v <= hi for lo, v, hi in zip(box.lo, box.counterexample, box.hi, strict=True)
        )
        assert failure(report, box.counterexample) == ("no goal" if report.goal else "unsafe")
        replayed = "ir and gymnasium" if report.env == MC else "ir"
        assert box.reason.endswith(f"replayed by {replayed}")


def test_a_tree_failing_from_part_of_the_box_is_never_proved_there() -> None:
    """Mutation: a horizon too short for part of the box; no failing start is in a proved box."""
    report = reports()["mc-mutant"]
    env = make(MC)
    xs = np.linspace(-0.6, -0.4, 801)
    states = np.array([env.make_state((float(x), 0.0)) for x in xs])
    done = np.zeros(len(xs), dtype=bool)
    for _ in range(report.horizon):
        actions = SYNTH_TREE.act_batch(env.observe(states))
        stepped = env.step(states, actions)
        states = np.where(done[:, None], states, stepped.states)
        done |= stepped.terminated
    failing = xs[~done]
    assert 0 < failing.size < xs.size  # the mutant really fails from part of the box
    for box in proved_boxes("mc-mutant"):
        assert not np.any((box.lo[0] <= failing) & (failing <= box.hi[0]))


def test_a_tree_that_never_reaches_the_goal_is_refuted_everywhere_it_is_looked_at() -> None:
    report = check_reach(
        document(MC, Leaf(0.0)), MC, (-0.6, 0.0), (-0.4, 0.0), goal=True, max_boxes=8, budget=600
    )
    assert report.proved_fraction == 0.0
    # Every box examined within the 8-box budget is refuted; the rest stay unknown.
    refuted = [box for box in report.boxes if box.verdict == "refuted"]
    assert refuted
    assert {box.verdict for box in report.boxes} <= {"refuted", "unknown"}
    for box in refuted:
        assert box.counterexample is not None
        assert all(
            lo <= value <= hi
            for lo, hi, value in zip(box.lo, box.hi, box.counterexample, strict=True)
        )


def test_a_degenerate_box_is_measured_by_its_length_and_a_point_by_itself() -> None:
    point = check_reach(
        document(MC, SYNTH_TREE), MC, (-0.5, 0.0), (-0.5, 0.0), goal=True, budget=600
    )
    assert point.proved_fraction == 1.0 and len(point.boxes) == 1
    assert "of the point" in point.text()
    assert "of the length" in reports()["mc-goal"].text()
    assert "of the volume" in reports()["cartpole-safe"].text()


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"env": "Acrobot-v1"}, "--env: verify reach supports .* got 'Acrobot-v1'"),
        ({"lo": (-0.6,), "hi": (-0.4,)}, "--box: MountainCarContinuous-v0 has 2 state variables"),
        (
            {"lo": (-0.4, 0.0), "hi": (-0.6, 0.0)},
            r"--box: position needs finite LO <= HI, got -0.4:-0.6",
        ),
        ({"goal": False}, "exactly one of --goal and --safe"),
        ({"safe": "position > 0"}, "exactly one of --goal and --safe"),
        ({"horizon": -1}, "--horizon must be a whole number >= 0, got -1"),
        ({"budget": 0.0}, "--budget must be a number of seconds > 0, got 0.0"),
        ({"max_boxes": 0}, "--max-boxes must be a whole number >= 1, got 0"),
        ({"max_boxes": 2.5}, "--max-boxes must be a whole number >= 1, got 2.5"),
    ],
)
def test_bad_arguments_name_the_parameter_and_the_value(
    kwargs: dict[str, object], message: str
) -> None:
    arguments: dict[str, object] = {"env": MC, "lo": (-0.6, 0.0), "hi": (-0.4, 0.0), "goal": True}
    arguments.update(kwargs)
    env = arguments.pop("env")
    lo, hi = arguments.pop("lo"), arguments.pop("hi")
    with pytest.raises(SpecError, match=message):
        check_reach(document(MC, SYNTH_TREE), env, lo, hi, **arguments)  # type: ignore[arg-type]


def test_goal_needs_an_environment_with_a_goal_and_safe_a_state_expression() -> None:
    tree = document("Pendulum-v1", Leaf(0.0))
    with pytest.raises(SpecError, match="--goal: Pendulum-v1 has no goal"):
        check_reach(tree, "Pendulum-v1", (0.0, 0.0), (0.1, 0.0), goal=True)
    with pytest.raises(SpecError, match="--safe: 'action' is not a state variable"):
        check_reach(tree, "Pendulum-v1", (0.0, 0.0), (0.1, 0.0), safe="action > 0")
    with pytest.raises(SpecError, match=r"--safe: unknown feature 'x' .*\n.*\n\s*\^"):
        check_reach(tree, "Pendulum-v1", (0.0, 0.0), (0.1, 0.0), safe="x > 0")


def test_a_box_limit_gives_the_same_report_whatever_the_time() -> None:
    arguments: dict[str, object] = {"goal": True, "horizon": 130, "max_boxes": 12}
    first = check_reach(document(MC, SYNTH_TREE), MC, (-0.6, 0.0), (-0.4, 0.0), **arguments)
    again = check_reach(document(MC, SYNTH_TREE), MC, (-0.6, 0.0), (-0.4, 0.0), **arguments)
    assert [b.to_json() for b in first.boxes] == [b.to_json() for b in again.boxes]
    assert any(box.reason == "box limit reached" for box in first.boxes)
    assert first.to_json()["max_boxes"] == 12


def test_progress_reports_the_phases_and_ends_with_the_whole_box_decided() -> None:
    seen: list = []
    document = TreeDocument(SYNTH_TREE, ("position", "velocity"))
    report = check_reach(
        document, MC, (-0.5, 0.0), (-0.4999, 0.0), goal=True, budget=60,
        on_progress=seen.append, progress_every=0.0,
    )  # fmt: skip
    assert report.proved
    assert "affine sets" in {progress.phase for progress in seen}
    last = seen[-1]
    assert last.phase == "done" and last.boxes == len(report.boxes)
    assert (last.proved, last.refuted, last.unknown, last.open) == (1.0, 0.0, 0.0, 0.0)
    assert [p.seconds for p in seen] == sorted(p.seconds for p in seen)
    assert all(0 <= p.remaining <= 60 for p in seen)


CARTPOLE_FEATURES = ("cart_position", "cart_velocity", "pole_angle", "pole_angular_velocity")
POLE_TREE = Split(
    2, 0.0, Split(3, 0.0, Leaf(-1.0), Leaf(0.0)), Split(3, -0.2, Leaf(-1.0), Leaf(1.0))
)


@pytest.mark.parametrize(
    ("phase", "env", "tree", "lo", "hi", "options"),
    [
        ("affine sets", MC, SYNTH_TREE, (-0.6, 0.0), (-0.4, 0.0), {"goal": True}),
        (
            "exhaustion", MC, Leaf(0.0), (-0.6, 0.0), (-0.5999999999999, 0.0),
            {"goal": True, "horizon": 300},
        ),
        (
            "building cells", "CartPoleContinuous-v1", POLE_TREE, (-0.05,) * 4, (0.05,) * 4,
            {"safe": "x >= -2.4 and x <= 2.4", "horizon": 60, "cells": 9},
        ),
        (
            "pushing cells", "CartPoleContinuous-v1", POLE_TREE, (-0.05,) * 4, (0.05,) * 4,
            {"safe": "x >= -2.4 and x <= 2.4", "horizon": 60, "cells": 9},
        ),
    ],
)  # fmt: skip
def test_a_ctrl_c_in_any_phase_reports_what_is_decided_and_the_rest_unknown(
    phase: str, env: str, tree: Node, lo: tuple, hi: tuple, options: dict
) -> None:
    features = CARTPOLE_FEATURES if "cells" in phase else ("position", "velocity")

    def interrupt(progress: object) -> None:
        if getattr(progress, "phase", None) == phase:
            raise KeyboardInterrupt

    report = check_reach(
        TreeDocument(tree, features), env, lo, hi, budget=600, on_progress=interrupt,
        progress_every=0.0, **options,
    )  # fmt: skip
    assert report.interrupted
    assert math.isclose(math.fsum(box.fraction for box in report.boxes), 1.0, rel_tol=1e-12)
    assert any(box.reason == "interrupted" for box in report.boxes)
