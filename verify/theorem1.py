"""The Theorem 1 check of a cheap-trees result.

The cheap-trees discretiser (the paper's Algorithm 1) runs cheap searches
with sampled action sets, takes the union of the actions its top trees use
and runs the final search over that union. Theorem 1: when the final search
space contains every top tree, the final tree scores at least as well as the
best sampled tree. The result JSON records the evidence under
``discretiser``::

    "samples": [{"actions": [...], "tree": TREE_DOCUMENT, "score": S}, ...],
    "top": [I, ...],
    "certificate": {"best_sample_score": S, "final_score": S,
                    "precondition_holds": true, "holds": true}

``top`` lists the indices of the top trees among ``samples``; it must be
the best ``len(top)`` samples by their re-evaluated scores (ties by sample
order), so a record cannot keep a better sample out of the final space by
not naming it. Without ``top`` every sample is a top tree. Only the top
trees must lie in the final search space, but every sample's score is
re-checked. The cheap searches share the final search's environment, grid,
initial states and horizon (only their actions differ), so each sampled
tree's score is re-evaluated in the final configuration with the reference
rollout and must equal the recorded score bit for bit. Scores
compare by the search's order: reaching the goal first, then the score.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any

from romanesco.envs import make
from romanesco.errors import RomanescoError, SpecError
from romanesco.search import Result, SearchConfig, aggregate, better, evaluate
from romanesco.tree import Leaf, Node, Split, TreeDocument

__all__ = ["SampleCheck", "Theorem1Check", "check_theorem1", "read_theorem1"]


@dataclass(frozen=True, slots=True)
class SampleCheck:
    """One sampled tree: its recorded and re-evaluated score, and whether the final space holds it.

    ``outside`` lists why the final space does not contain the tree (empty when it does);
    only a ``top`` tree must lie in it.
    """

    index: int
    recorded_score: float
    score: float
    goal: bool
    outside: tuple[str, ...]
    top: bool = True

    @property
    def score_matches(self) -> bool:
        return _same(self.recorded_score, self.score)


@dataclass(frozen=True, slots=True)
class Theorem1Check:
    """The computed certificate and every disagreement with the recorded one.

    ``ok`` is True when Theorem 1 holds (precondition and bound) and every
    recorded number and flag equals the computed one.
    """

    samples: tuple[SampleCheck, ...]
    best_sample_score: float
    best_sample_goal: bool
    final_score: float
    final_goal: bool
    precondition_holds: bool
    holds: bool
    problems: tuple[str, ...]

    @property
    def ok(self) -> bool:
        return self.holds and not self.problems


def read_theorem1(path: str) -> tuple[Result, dict[str, Any]]:
    """Read a result JSON file and its ``discretiser`` record; errors name the file."""
    result = Result.read(path)
    discretiser = result.discretiser
    if discretiser is None:
        raise SpecError(
            f"result {path!r} has no Theorem 1 certificate: expected a 'discretiser' object "
            f"(written by the cheap-trees discretiser), got {discretiser!r}"
        )
    return result, discretiser


def check_theorem1(result: Result, discretiser: dict[str, Any]) -> Theorem1Check:
    """Recompute the Theorem 1 certificate of ``result`` from its samples and compare.

    Raises :class:`SpecError` when the record is malformed (the message names
    the JSON path); a false certificate is not an error but a failed check.
    """
    samples = _field(discretiser, "samples", list, "$.discretiser")
    certificate = _field(discretiser, "certificate", dict, "$.discretiser")
    if not samples:
        raise SpecError("$.discretiser.samples: expected at least one sampled tree, got none")
    config = result.config
    env = make(config.env)
    trees: list[Node] = []
    recorded: list[float] = []
    sample_actions: list[set[str]] = []
    for index, sample in enumerate(samples):
        where = f"$.discretiser.samples[{index}]"
        if not isinstance(sample, dict):
            raise SpecError(f"{where}: expected an object, got {sample!r}")
        actions = [
            _score(a, f"{where}.actions[{i}]")
            for i, a in enumerate(_field(sample, "actions", list, where))
        ]
        try:
            document = TreeDocument.from_json(_field(sample, "tree", dict, where))
        except RomanescoError as error:
            raise SpecError(f"{where}.tree: {error}") from error
        if document.root.n_features_required > len(env.spec.features):
            raise SpecError(
                f"{where}.tree: reads feature {document.root.n_features_required - 1}, but "
                f"{env.spec.id} has {len(env.spec.features)} features"
            )
        trees.append(document.root)
        sample_actions.append({a.hex() for a in actions})
        recorded.append(_score(sample.get("score"), f"{where}.score"))
    evaluation = evaluate(
        env, [*trees, result.tree.root], config.initial_state_array, config.horizon
    )
    mean = config.aggregate == "mean"
    scores = [aggregate(row, mean) for row in evaluation.returns]
    goals = [bool(row.all()) and env.spec.goal for row in evaluation.terminated]
    top = _top(discretiser, len(samples))
    checks = tuple(
        SampleCheck(
            index,
            recorded[index],
            scores[index],
            goals[index],
            _outside(tree, config),
            top=index in top,
        )
        for index, tree in enumerate(trees)
    )
    best = checks[0]
    for check in checks[1:]:
        if better(check.goal, check.score, best.goal, best.score):
            best = check
    final_score, final_goal = scores[-1], goals[-1]
    precondition = all(not checks[index].outside for index in top)
    holds = precondition and not better(best.goal, best.score, final_goal, final_score)

    problems = []
    for index, tree in enumerate(trees):
        for node in tree.nodes():
            if isinstance(node, Leaf) and node.action.hex() not in sample_actions[index]:
                problems.append(
                    f"$.discretiser.samples[{index}].tree: action {node.action!r} is not in "
                    "the sample's own action set"
                )
    if "top" in discretiser:
        ranked = _ranked(checks)[: len(top)]
        if set(ranked) != set(top):
            problems.append(
                f"$.discretiser.top: recorded {sorted(top)!r}, but the {len(top)} best "
                f"samples (goal, then score, ties by order) are {sorted(ranked)!r}"
            )
    for check in checks:
        if not check.score_matches:
            problems.append(
                f"$.discretiser.samples[{check.index}].score: recorded {check.recorded_score!r}, "
                f"but the tree scores {check.score!r} in the final configuration"
            )
    if not _same(final_score, result.score) or final_goal != result.goal:
        problems.append(
            f"$.score: recorded {result.score!r} (goal {result.goal}), but the final tree "
            f"scores {final_score!r} (goal {final_goal})"
        )
    for key, computed in (("best_sample_score", best.score), ("final_score", final_score)):
        value = _score(certificate.get(key), f"$.discretiser.certificate.{key}")
        if not _same(value, computed):
            problems.append(
                f"$.discretiser.certificate.{key}: recorded {value!r}, computed {computed!r}"
            )
    for key, flag in (("precondition_holds", precondition), ("holds", holds)):
        value = certificate.get(key)
        if not isinstance(value, bool):
            raise SpecError(
                f"$.discretiser.certificate.{key}: expected true or false, got {value!r}"
            )
        if value != flag:
            problems.append(
                f"$.discretiser.certificate.{key}: recorded {json.dumps(value)}, "
                f"computed {json.dumps(flag)}"
            )
    return Theorem1Check(
        samples=checks,
        best_sample_score=best.score,
        best_sample_goal=best.goal,
        final_score=final_score,
        final_goal=final_goal,
        precondition_holds=precondition,
        holds=holds,
        problems=tuple(problems),
    )


def _ranked(checks: tuple[SampleCheck, ...]) -> list[int]:
    """Sample indices best first by their re-evaluated scores: goal, then score (NaN worst)."""

    def key(check: SampleCheck) -> tuple[bool, bool, float, int]:
        nan = math.isnan(check.score)
        return (not check.goal, nan, 0.0 if nan else -check.score, check.index)

    return [check.index for check in sorted(checks, key=key)]


def _top(discretiser: dict[str, Any], count: int) -> list[int]:
    """The indices of the top trees: ``$.discretiser.top``, or every sample without it."""
    if "top" not in discretiser:
        return list(range(count))
    top = _field(discretiser, "top", list, "$.discretiser")
    if not top:
        raise SpecError("$.discretiser.top: expected at least one sample index, got none")
    for position, index in enumerate(top):
        if isinstance(index, bool) or not isinstance(index, int) or not 0 <= index < count:
            raise SpecError(
                f"$.discretiser.top[{position}]: expected a sample index in 0..{count - 1}, "
                f"got {index!r}"
            )
    if len(set(top)) != len(top):
        raise SpecError(f"$.discretiser.top: expected distinct sample indices, got {top!r}")
    return top


def _outside(tree: Node, config: SearchConfig) -> tuple[str, ...]:
    """Why the final search space does not contain ``tree`` (nothing when it does)."""
    reasons = []
    actions = {value.hex() for value in config.actions.values}
    for node in tree.nodes():
        if isinstance(node, Leaf) and node.action.hex() not in actions:
            reasons.append(f"action {node.action!r} is not in the final action set")
        if isinstance(node, Split):
            if node.feature >= config.grid.n_features:
                reasons.append(f"feature {node.feature} is not in the final grid")
            elif node.threshold.hex() not in {
                t.hex() for t in config.grid.thresholds[node.feature]
            }:
                reasons.append(
                    f"threshold {node.threshold!r} of feature {node.feature} "
                    "is not in the final grid"
                )
    if tree.depth > config.depth:
        reasons.append(f"depth {tree.depth} exceeds the final depth {config.depth}")
    if tree.size > config.max_nodes:
        reasons.append(f"size {tree.size} exceeds the final max_nodes {config.max_nodes}")
    return tuple(reasons)


def _field(record: dict[str, Any], key: str, kind: type, where: str) -> Any:
    value = record.get(key)
    if not isinstance(value, kind):
        raise SpecError(f"{where}.{key}: expected a JSON {kind.__name__}, got {value!r}")
    return value


def _score(value: object, where: str) -> float:
    # Scores are JSON numbers, or the strings "nan", "inf", "-inf" (JSON has no such numbers).
    if isinstance(value, bool) or not isinstance(value, int | float | str):
        raise SpecError(f"{where}: expected a number, got {value!r}")
    try:
        return float(value)
    except ValueError as error:
        raise SpecError(f"{where}: expected a number, got {value!r}") from error


def _same(a: float, b: float) -> bool:
    """Bit for bit, except that every NaN is the same score."""
    return (math.isnan(a) and math.isnan(b)) or a.hex() == b.hex()
