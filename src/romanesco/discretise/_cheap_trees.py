"""``cheap-trees``: the paper's Algorithm 1, with its Theorem 1 certificate."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from romanesco.envs import Environment
from romanesco.errors import SpecError
from romanesco.search import (
    ActionSet,
    ProgressCallback,
    Result,
    SearchConfig,
    SearchInterrupted,
    better,
    parse_parameters,
    search_pruned,
)
from romanesco.tree import Leaf

__all__ = ["CheapTrees"]

_WHOLE = ("n", "k", "m", "seed", "round", "depth", "max_nodes")


@dataclass(frozen=True, slots=True)
class CheapTrees:
    """k sample searches on random action sets, then the final search on their top trees' actions.

    Each sample draws ``ceil(n / 2)`` actions from U(0, high) and
    ``floor(n / 2)`` from U(low, 0) with ``np.random.default_rng(seed)``,
    optionally rounded to ``round`` decimals; the samples may search
    shallower or smaller trees (``depth``, ``max_nodes``; default the final
    search's). The final action set is the union of the actions in the
    leaves of the ``m`` best sample trees (goal, then score; ties by sample
    order). Theorem 1: the final tree scores at least as well as the best
    sample tree.
    """

    spec: str
    n: int = 6
    k: int = 8
    m: int = 3
    seed: int = 0
    round: int | None = None
    depth: int | None = None
    max_nodes: int | None = None

    @classmethod
    def parse(cls, spec: str, body: str) -> CheapTrees:
        """Build from ``cheap-trees:n=6,k=8,m=3,seed=0[,round=D][,depth=D][,max_nodes=N]``."""
        values: dict[str, int] = {}
        for key, text in parse_parameters(spec, body).items():
            if key not in _WHOLE:
                raise SpecError(
                    f"actions cheap-trees has no parameter {key!r} (expected one of "
                    f"{', '.join(_WHOLE)}), got {spec!r}"
                )
            try:
                values[key] = int(text)
            except ValueError:
                raise SpecError(
                    f"actions cheap-trees parameter {key} must be a whole number, got {text!r} "
                    f"in {spec!r}"
                ) from None
        for key, least in (("n", 1), ("k", 1), ("m", 1), ("seed", 0), ("round", 0), ("depth", 0)):
            if key in values and values[key] < least:
                raise SpecError(
                    f"actions cheap-trees parameter {key} must be >= {least}, got {values[key]} "
                    f"in {spec!r}"
                )
        if "max_nodes" in values and values["max_nodes"] < 0:
            raise SpecError(
                f"actions cheap-trees parameter max_nodes must be >= 0, got {values['max_nodes']} "
                f"in {spec!r}"
            )
        cheap = cls(spec, **values)
        if cheap.m > cheap.k:
            raise SpecError(
                f"actions cheap-trees parameter m must be <= k ({cheap.k}), got {cheap.m} "
                f"in {spec!r}"
            )
        return cheap

    def sample_actions(self, low: float, high: float) -> list[list[float]]:
        """The k sampled action sets, each sorted and distinct."""
        rng = np.random.default_rng(self.seed)
        samples = []
        for _ in range(self.k):
            drawn = np.concatenate(
                [rng.uniform(0.0, high, math.ceil(self.n / 2)), rng.uniform(low, 0.0, self.n // 2)]
            )
            if self.round is not None:
                drawn = np.round(drawn, self.round)
            samples.append(sorted({float(v) for v in drawn}))
        return samples

    def run(
        self,
        env: Environment,
        config: SearchConfig,
        *,
        progress: ProgressCallback | None = None,
        stage: Callable[[str], None] | None = None,
        search: Callable[..., Result] = search_pruned,
    ) -> Result:
        """Run Algorithm 1 in ``config`` (its actions are replaced); the final search's result.

        ``stage`` is told which search starts (``"sample 1/8"``, ..., ``"final"``);
        ``search`` runs each search (``search_naive`` for the reference search).
        Ctrl-C during a sample raises :class:`SearchInterrupted` without a
        result; during the final search, with the final search's best tree
        so far (and no ``discretiser`` record).
        """
        depth = config.depth if self.depth is None else self.depth
        max_nodes = config.max_nodes if self.max_nodes is None else self.max_nodes
        if depth > config.depth:
            raise SpecError(
                f"actions cheap-trees parameter depth must be <= the search depth "
                f"({config.depth}), got {depth} in {self.spec!r}"
            )
        if max_nodes > config.max_nodes:
            raise SpecError(
                f"actions cheap-trees parameter max_nodes must be <= the search max_nodes "
                f"({config.max_nodes}), got {max_nodes} in {self.spec!r}"
            )
        spec = env.spec
        results = []
        drawn = self.sample_actions(spec.action_low, spec.action_high)
        for index, values in enumerate(drawn):
            if stage is not None:
                stage(f"sample {index + 1}/{self.k}")
            sample_config = dataclasses.replace(
                config,
                actions=ActionSet.of(values, spec, spec=_list_spec(values)),
                depth=depth,
                max_nodes=max_nodes,
            )
            try:
                results.append(search(env, sample_config, progress=progress))
            except SearchInterrupted:
                # A sample's best tree is no answer to the whole search.
                raise SearchInterrupted(
                    None,
                    f"interrupted in sample search {index + 1} of {self.k}, before the "
                    "final search; cheap-trees has no tree to report",
                ) from None
        top = _top(results, self.m)
        union = sorted(
            {
                node.action
                for i in top
                for node in results[i].tree.root.nodes()
                if isinstance(node, Leaf)
            }
        )
        if stage is not None:
            stage("final")
        final_config = dataclasses.replace(
            config, actions=ActionSet.of(union, spec, spec=_list_spec(union))
        )
        final = search(env, final_config, progress=progress)
        best = results[top[0]]
        unique = len({v for values in drawn for v in values})
        record: dict[str, Any] = {
            "spec": self.spec,
            "seed": self.seed,
            "samples": [
                {
                    "actions": list(result.config.actions.values),
                    "tree": result.tree.to_json(),
                    "score": result.to_json()["score"],
                    "goal": result.goal,
                }
                for result in results
            ],
            "top": top,
            "certificate": {
                "best_sample_score": best.to_json()["score"],
                "final_score": final.to_json()["score"],
                "precondition_holds": all(
                    results[i].tree.root.depth <= config.depth
                    and results[i].tree.root.size <= config.max_nodes
                    for i in top
                ),
                "holds": not better(best.goal, best.score, final.goal, final.score),
            },
            "reduction": {
                "unique_sampled_actions": unique,
                "final_actions": len(union),
                "reduction": 1.0 - len(union) / unique,
            },
        }
        return dataclasses.replace(final, discretiser=record)


def _top(results: list[Result], m: int) -> list[int]:
    """The indices of the m best results: goal first, then score (NaN worst); ties by order."""

    def key(index: int) -> tuple[bool, bool, float, int]:
        result = results[index]
        nan = math.isnan(result.score)
        return (not result.goal, nan, 0.0 if nan else -result.score, index)

    return sorted(range(len(results)), key=key)[:m]


def _list_spec(values: list[float]) -> str:
    # repr is the shortest text that reads back to the same float.
    return "list:" + ",".join(repr(v) for v in values)
