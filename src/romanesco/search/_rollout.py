"""Rolling trees out in an environment, written for clarity.

This is the reference the naive search and the result checks use: batches
of rows (one per tree and initial state) stepped together through the
environment's batched ``step``, each row acting with its own tree.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from romanesco.envs import Environment, KernelEnvironment, roll_out
from romanesco.search._kernel import better
from romanesco.search._space import Shape
from romanesco.tree import Leaf, Node, Split

__all__ = [
    "Evaluation",
    "aggregate",
    "evaluate",
    "evaluate_block",
    "evaluate_tree",
    "first_best",
    "tree_arrays",
]


@dataclass(frozen=True, slots=True)
class Evaluation:
    """Per tree: the return and goal flag from each initial state, and the steps taken."""

    returns: np.ndarray  # [trees, initial states]
    terminated: np.ndarray  # [trees, initial states]
    steps: int


def evaluate(
    env: Environment, trees: Sequence[Node], initial_states: np.ndarray, horizon: int
) -> Evaluation:
    """Roll every tree out from every initial state for at most ``horizon`` actions."""

    def act(rows: np.ndarray, observations: np.ndarray) -> np.ndarray:
        return np.array([trees[row].act(obs) for row, obs in zip(rows, observations, strict=True)])

    return _roll_out(env, len(trees), act, initial_states, horizon)


def evaluate_tree(
    env: Environment, tree: Node, initial_states: np.ndarray, horizon: int
) -> Evaluation:
    """:func:`evaluate` of one tree, the loop compiled for an environment with kernels.

    The same values as :func:`evaluate` (its rows are independent, and each
    step is the environment's own ``observe`` and ``step`` of the row); an
    environment without kernels is rolled out by :func:`evaluate`. Written
    for the check of a search's result, which at cart-pole's horizon of
    99,999 steps took longer than the search in the batched loop.

    >>> import numpy as np
    >>> from romanesco.envs import make
    >>> from romanesco.tree import Leaf
    >>> env = make("broccoli/mcc")
    >>> states = env.initial_states("list:-0.5,0")
    >>> a, b = evaluate_tree(env, Leaf(1.0), states, 50), evaluate(env, [Leaf(1.0)], states, 50)
    >>> a.returns.tolist() == b.returns.tolist(), a.steps == b.steps
    (True, True)
    """
    if not isinstance(env, KernelEnvironment):
        return evaluate(env, [tree], initial_states, horizon)
    states = np.array(initial_states, dtype=np.float64, order="C")
    returns, done = env.start(states)
    obs = np.empty(len(env.spec.features))
    steps = env.kernels().roll_out_tree(
        env.params, *tree_arrays(tree), states, horizon, returns, done, obs
    )
    return Evaluation(returns.reshape(1, -1), done.reshape(1, -1), int(steps))


def tree_arrays(tree: Node) -> tuple[np.ndarray, ...]:
    """``(feature, threshold, le, gt, action)``: the tree's nodes in preorder, as arrays.

    A leaf has feature -1 and its action; a split its feature, threshold and
    the positions of its children (:func:`romanesco.envs.kernel.roll_out_tree`).

    >>> [a.tolist() for a in tree_arrays(Split(1, 0.0, Leaf(-1.0), Leaf(1.0)))]
    [[1, -1, -1], [0.0, 0.0, 0.0], [1, 0, 0], [2, 0, 0], [0.0, -1.0, 1.0]]
    """
    nodes = list(tree.nodes())
    where = {id(node): n for n, node in enumerate(nodes)}
    size = len(nodes)
    feature = np.full(size, -1, dtype=np.int64)
    threshold, action = np.zeros(size), np.zeros(size)
    le, gt = np.zeros(size, dtype=np.int64), np.zeros(size, dtype=np.int64)
    for n, node in enumerate(nodes):
        if isinstance(node, Split):
            feature[n], threshold[n] = node.feature, node.threshold
            le[n], gt[n] = where[id(node.le)], where[id(node.gt)]
        else:
            assert isinstance(node, Leaf)
            action[n] = node.action
    return feature, threshold, le, gt, action


def evaluate_block(
    env: Environment,
    shape: Shape,
    features: Sequence[int],
    thresholds: np.ndarray,
    actions: np.ndarray,
    initial_states: np.ndarray,
    horizon: int,
) -> Evaluation:
    """Roll out many trees of one shape and split features at once.

    Tree ``n`` has thresholds ``thresholds[n]`` (one per split, preorder) and
    leaf actions ``actions[n]`` (left to right).
    """
    le = np.array(shape.le, dtype=np.int64)
    gt = np.array(shape.gt, dtype=np.int64)
    feature = np.array(features, dtype=np.int64)

    def act(trees: np.ndarray, observations: np.ndarray) -> np.ndarray:
        node = np.zeros(trees.size, dtype=np.int64) if shape.size else np.full(trees.size, -1)
        while True:
            inside = np.flatnonzero(node >= 0)
            if inside.size == 0:
                break
            split = node[inside]
            values = observations[inside, feature[split]]
            goes_le = values <= thresholds[trees[inside], split]
            node[inside] = np.where(goes_le, le[split], gt[split])
        return actions[trees, -node - 1]

    return _roll_out(env, actions.shape[0], act, initial_states, horizon)


def _roll_out(
    env: Environment,
    n_trees: int,
    act: Callable[[np.ndarray, np.ndarray], np.ndarray],
    initial_states: np.ndarray,
    horizon: int,
) -> Evaluation:
    n_initial = initial_states.shape[0]
    states = np.tile(initial_states, (n_trees, 1))
    returns, done = env.start(states)
    tree_of_row = np.repeat(np.arange(n_trees), n_initial)

    def decide(rows: np.ndarray, observations: np.ndarray) -> np.ndarray:
        return act(tree_of_row[rows], observations)

    steps = roll_out(env, decide, states, returns, done, horizon)
    return Evaluation(returns.reshape(n_trees, n_initial), done.reshape(n_trees, n_initial), steps)


def aggregate(returns: np.ndarray, mean: bool) -> float:
    """One tree's score: the worst return (NaN if any is NaN), or the mean in order."""
    values = [float(v) for v in returns]
    if mean:
        total = 0.0
        for value in values:
            total += value
        return total / len(values)
    worst = math.inf
    for value in values:
        if math.isnan(value):
            return math.nan
        worst = min(worst, value)
    return worst


def first_best(scores: Sequence[float], goals: Sequence[bool]) -> int:
    """Index of the first tree that no later tree beats (the total order's winner)."""
    best = 0
    for i in range(1, len(scores)):
        if better(goals[i], scores[i], goals[best], scores[best]):
            best = i
    return best
