"""Whether a tree lies in a search's space, and whether a config's spec text says its values.

Both compare floats bit for bit (:meth:`float.hex`), so ``-0.0`` is not
``0.0``: a leaf of action ``-0.0`` is outside an action set of ``0.0``.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from romanesco.envs import make
from romanesco.errors import SpecError
from romanesco.search import ActionSet, PredicateGrid, SearchConfig
from romanesco.tree import Leaf, Node, Split

__all__ = ["outside_space", "spec_problems"]


def outside_space(
    tree: Node, config: SearchConfig, *, path: str = "$.tree.root", which: str = ""
) -> tuple[tuple[str, str], ...]:
    """Where and why ``config``'s space does not contain ``tree`` (nothing when it does).

    ``which`` qualifies the space in the messages (``"final "``).
    """
    reasons = []
    actions = {value.hex() for value in config.actions.values}
    for where, node in _walk(tree, path):
        if isinstance(node, Leaf) and node.action.hex() not in actions:
            reasons.append(
                (f"{where}.action", f"action {node.action!r} is not in the {which}action set")
            )
        if isinstance(node, Split):
            if node.feature >= config.grid.n_features:
                reasons.append(
                    (f"{where}.feature", f"feature {node.feature} is not in the {which}grid")
                )
            elif node.threshold.hex() not in {
                t.hex() for t in config.grid.thresholds[node.feature]
            }:
                reasons.append(
                    (
                        f"{where}.threshold",
                        f"threshold {node.threshold!r} of feature {node.feature} "
                        f"is not in the {which}grid",
                    )
                )
    if tree.depth > config.depth:
        reasons.append((path, f"depth {tree.depth} exceeds the {which}depth {config.depth}"))
    if tree.size > config.max_nodes:
        reasons.append((path, f"size {tree.size} exceeds the {which}max_nodes {config.max_nodes}"))
    return tuple(reasons)


def _walk(node: Node, path: str) -> Iterator[tuple[str, Node]]:
    yield path, node
    if isinstance(node, Split):
        yield from _walk(node.le, f"{path}.le")
        yield from _walk(node.gt, f"{path}.gt")


def spec_problems(config: SearchConfig, path: str = "$.config") -> list[tuple[str, str]]:
    """Where the config's spec text (grid, actions, initial states) does not give its values.

    A spec of null says nothing and is not checked; a spec that does not
    parse for the environment is a problem of its own.
    """
    env = make(config.env)
    problems = []
    features = len(env.spec.features)
    if config.grid.n_features != features:
        problems.append(
            (
                f"{path}.grid.thresholds",
                f"{config.grid.n_features} lists, {config.env} has {features} features",
            )
        )
    for index, row in enumerate(config.initial_states):
        if len(row) != env.state_size:
            problems.append(
                (
                    f"{path}.initial_states.states[{index}]",
                    f"{len(row)} values, a state of {config.env} has {env.state_size}",
                )
            )
    checks = (
        (
            "grid",
            config.grid.spec,
            lambda spec: PredicateGrid.parse(spec, env.spec).thresholds,
            config.grid.thresholds,
        ),
        (
            "actions",
            config.actions.spec,
            lambda spec: (ActionSet.parse(spec, env.spec).values,),
            (config.actions.values,),
        ),
        (
            "initial_states",
            config.initial_states_spec,
            lambda spec: np.asarray(env.initial_states(spec), dtype=np.float64).tolist(),
            config.initial_states,
        ),
    )
    for key, spec, parse, values in checks:
        if spec is None:
            continue
        try:
            parsed = parse(spec)
        except SpecError as error:
            problems.append((f"{path}.{key}.spec", f"{spec!r} does not parse: {error}"))
            continue
        if _bits(parsed) != _bits(values):
            problems.append(
                (f"{path}.{key}", f"the spec {spec!r} gives other values than the document lists")
            )
    return problems


def _bits(rows: object) -> list[list[str]]:
    return [[float(v).hex() for v in row] for row in rows]  # type: ignore[attr-defined]
