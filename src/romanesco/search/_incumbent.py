"""A known tree of the space as the search's starting bound (a warm start).

A tree that lies in the search space (its shape within the depth and size
limits, its split features usable, its thresholds in the grid and its
actions in the action set) has a result ``(goal, score)`` that the optimum
reaches or beats. The pruned search may therefore start with it as its
*bound*, exactly the bound the shards share (:mod:`romanesco.search._parallel`):
a pruning rule abandons only trees strictly worse than the bound, and the
bound never stands in for the incumbent, so ties still go to the first tree
in canonical order and the answer is the same tree and score. What changes
is how many trees, rollouts and steps the search spends before its own
incumbent gets that good.

Examples
--------
>>> from romanesco.search import resolve_config
>>> from romanesco.search._problem import Problem
>>> from romanesco.tree import Leaf, Split
>>> env, config = resolve_config("broccoli/mcc", depth=1, actions="uniform:2",
...                              grid="list:;0.0", initial_states="list:-0.5,0")
>>> known = incumbent_found(Problem(env, config), Split(1, 0.0, Leaf(-1.0), Leaf(1.0)))
>>> known.goal, known.block, known.codes
(True, 1, (1, 0))
"""

from __future__ import annotations

from romanesco._parameters import naming
from romanesco.errors import SpecError
from romanesco.search._problem import Found, Problem
from romanesco.search._rollout import aggregate, evaluate
from romanesco.search._space import Shape
from romanesco.tree import Leaf, Node, Split

__all__ = ["incumbent_found"]


def incumbent_found(problem: Problem, tree: Node) -> Found:
    """:func:`_found`, its errors naming the parameter ``incumbent``."""
    with naming("incumbent"):
        return _found(problem, tree)


def _found(problem: Problem, tree: Node) -> Found:
    """``tree``'s place in ``problem``'s space and its result, rolled out as the search would.

    The tree rolled out is the space's own (its actions and thresholds are
    the space's floats, so ``-0.0`` given for ``0.0`` changes nothing).

    Raises
    ------
    SpecError
        Naming what of the tree lies outside the space (``incumbent ...``).
    """
    if not isinstance(tree, Leaf | Split):
        raise SpecError(f"incumbent must be a tree (Leaf or Split), got {tree!r}")
    config = problem.config
    space = problem.space
    if tree.depth > config.depth:
        raise SpecError(f"incumbent has depth {tree.depth}, over the search's depth {config.depth}")
    if tree.size > config.max_nodes:
        raise SpecError(
            f"incumbent has {tree.size} splits, over the search's max_nodes {config.max_nodes}"
        )
    splits: list[Split] = []
    leaves: list[Leaf] = []
    shape = _shape(tree, splits, leaves)
    if shape not in space.shapes:
        raise SpecError(f"incumbent's shape (le {shape.le}, gt {shape.gt}) is not in the space")
    features = tuple(split.feature for split in splits)
    threshold_codes = []
    for index, split in enumerate(splits):
        thresholds = config.grid.thresholds
        grid = thresholds[split.feature] if split.feature < len(thresholds) else ()
        if split.threshold not in grid:
            raise SpecError(
                f"incumbent split {index} (preorder) has threshold {split.threshold!r} on "
                f"feature {split.feature}, which is not in the grid {config.grid.spec or ''} "
                f"({len(grid)} thresholds for that feature)"
            )
        threshold_codes.append(grid.index(split.threshold))
    values = config.actions.values
    code = 0
    for index, leaf in enumerate(leaves):
        if leaf.action not in values:
            raise SpecError(
                f"incumbent leaf {index} (left to right) has action {leaf.action!r}, which is not "
                f"in the action set {list(values)}"
            )
        code = code * len(values) + values.index(leaf.action)
    block = next(
        b for b in problem.blocks if b.shape == shape and b.features == features
    )  # every usable feature assignment of a space's shape has its block
    candidate = Found(False, 0.0, block.index, (code, *threshold_codes))
    own = problem.tree(candidate)
    check = evaluate(problem.env, [own], problem.initial, config.horizon)
    score = aggregate(check.returns[0], config.aggregate == "mean")
    goal = bool(check.terminated[0].all()) and problem.env.spec.goal
    return Found(goal, score, block.index, candidate.codes)


def _shape(tree: Node, splits: list[Split], leaves: list[Leaf]) -> Shape:
    """The tree's skeleton as a :class:`Shape`, its splits in preorder and its leaves in order."""
    le: list[int] = []
    gt: list[int] = []

    def visit(node: Node) -> int:
        if isinstance(node, Leaf):
            leaves.append(node)
            return -len(leaves)
        index = len(splits)
        splits.append(node)
        le.append(0)
        gt.append(0)
        le[index] = visit(node.le)
        gt[index] = visit(node.gt)
        return index

    visit(tree)
    return Shape(tuple(le), tuple(gt))
