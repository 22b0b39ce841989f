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

from romanesco._documents import (
    NUMBER_OR_NONFINITE,
    AnyOf,
    Array,
    Boolean,
    Document,
    Integer,
    Json,
    Null,
    Number,
    Object,
    Reader,
    Text,
    document_schema,
)
from romanesco.envs import make
from romanesco.errors import CertificateFormatError, RomanescoError, SpecError
from romanesco.search import Result, aggregate, better, evaluate
from romanesco.tree import TREE_FORMAT, Leaf, Node, TreeDocument

from ._space import outside_space

__all__ = [
    "CERTIFICATE_DOCUMENT",
    "SampleCheck",
    "Theorem1Check",
    "check_theorem1",
    "read_theorem1",
]

_TREE = document_schema(TREE_FORMAT)

#: The shape of a cheap-trees result's ``discretiser`` record, its Theorem 1 certificate.
CERTIFICATE_DOCUMENT = Document(
    None,
    Object(
        {
            "samples": Array(
                Object(
                    {
                        "actions": Array(Number(), min_items=1),
                        "tree": _TREE.root,
                        "score": NUMBER_OR_NONFINITE,
                    },
                    {"goal": Boolean()},
                ),
                min_items=1,
            ),
            "certificate": Object(
                {
                    "best_sample_score": NUMBER_OR_NONFINITE,
                    "final_score": NUMBER_OR_NONFINITE,
                    "precondition_holds": Boolean(),
                    "holds": Boolean(),
                }
            ),
        },
        {
            "top": Array(Integer(minimum=0), min_items=1),
            "spec": Text(),
            "seed": AnyOf((Integer(), Null()), "an integer or null"),
            "reduction": Object(values=Json()),
        },
    ),
    "The Theorem 1 certificate of a cheap-trees result: the result's discretiser record. "
    "Each sampled action set's search gave a tree and its score; top lists the indices of "
    "the top trees (all samples without it); the certificate records the best sample's "
    "score, the final score, whether the final space holds every top tree "
    "(precondition_holds) and whether the final tree scores at least as well (holds).",
    _TREE.refs,
    name="theorem1-certificate",
)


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
    reader = Reader(CertificateFormatError, "")
    reader.check(CERTIFICATE_DOCUMENT.root, discretiser, "$.discretiser")
    samples = discretiser["samples"]
    certificate = discretiser["certificate"]
    config = result.config
    env = make(config.env)
    trees: list[Node] = []
    recorded: list[float] = []
    sample_actions: list[set[str]] = []
    for index, sample in enumerate(samples):
        where = f"$.discretiser.samples[{index}]"
        actions = [float(a) for a in sample["actions"]]
        try:
            document = TreeDocument.from_json(sample["tree"])
        except RomanescoError as error:
            # The tree's own paths start at its "$".
            path, _, message = str(error).partition(": ")
            raise reader.fail(f"{where}.tree" + path.removeprefix("$"), message) from None
        if document.root.n_features_required > len(env.spec.features):
            raise reader.fail(
                f"{where}.tree",
                f"reads feature {document.root.n_features_required - 1}, but "
                f"{env.spec.id} has {len(env.spec.features)} features",
            )
        trees.append(document.root)
        sample_actions.append({a.hex() for a in actions})
        recorded.append(float(sample["score"]))
    evaluation = evaluate(
        env, [*trees, result.tree.root], config.initial_state_array, config.horizon
    )
    mean = config.aggregate == "mean"
    scores = [aggregate(row, mean) for row in evaluation.returns]
    goals = [bool(row.all()) and env.spec.goal for row in evaluation.terminated]
    top = _top(reader, discretiser, len(samples))
    checks = tuple(
        SampleCheck(
            index,
            recorded[index],
            scores[index],
            goals[index],
            tuple(why for _, why in outside_space(tree, config, which="final ")),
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
        value = float(certificate[key])
        if not _same(value, computed):
            problems.append(
                f"$.discretiser.certificate.{key}: recorded {value!r}, computed {computed!r}"
            )
    for key, flag in (("precondition_holds", precondition), ("holds", holds)):
        value = certificate[key]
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


def _top(reader: Reader, discretiser: dict[str, Any], count: int) -> list[int]:
    """The indices of the top trees: ``$.discretiser.top``, or every sample without it."""
    if "top" not in discretiser:
        return list(range(count))
    top: list[int] = discretiser["top"]
    for position, index in enumerate(top):
        if index >= count:
            raise reader.expected(
                f"$.discretiser.top[{position}]", f"a sample index in 0..{count - 1}", repr(index)
            )
    if len(set(top)) != len(top):
        raise reader.expected("$.discretiser.top", "distinct sample indices", repr(top))
    return top


def _same(a: float, b: float) -> bool:
    """Bit for bit, except that every NaN is the same score."""
    return (math.isnan(a) and math.isnan(b)) or a.hex() == b.hex()
