"""A warm start (``incumbent=``) returns the same tree and score, and refuses trees outside."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import romanesco
from romanesco.errors import SpecError
from romanesco.search import ShardPool, resolve_config, search_naive, search_pruned
from romanesco.search._incumbent import incumbent_found
from romanesco.search._problem import Problem
from romanesco.tree import Leaf, Node, Split
from romanesco.verify.search_checks import check_same_result

from .strategies import Instance, instances


@pytest.fixture(scope="module")
def pool() -> Iterator[ShardPool]:
    with ShardPool(2, search_here=False) as shards:
        yield shards


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(instance=instances(), pick=st.sampled_from(["random", "optimum", "last tie"]),
       index=st.integers(0, 10**9))  # fmt: skip
def test_incumbent_changes_neither_tree_nor_score(
    pool: ShardPool, instance: Instance, pick: str, index: int
) -> None:
    env, config = instance.env, instance.config
    every: list[tuple[bool, float]] = []
    naive = search_naive(env, config, scores=every)
    trees = list(Problem(env, config).space.trees())
    if pick == "random":
        chosen = trees[index % len(trees)]
    elif pick == "optimum":
        chosen = naive.tree.root
    else:  # the bound then ties the answer from a tree far later in canonical order
        best = (naive.goal, naive.score)
        ties = [i for i, outcome in enumerate(every) if outcome == best]
        chosen = trees[ties[-1]]
    seeded = search_pruned(env, config, incumbent=chosen)
    check_same_result(seeded, naive, label="with incumbent")
    check_same_result(seeded, search_pruned(env, config), label="with incumbent")
    pool.search_here = index % 2 == 0
    sharded = search_pruned(env, config, pool=pool, unit_trees=1 + index % 7, incumbent=chosen)
    check_same_result(sharded, naive, label="sharded with incumbent")


def test_incumbent_is_evaluated_as_the_search_scores() -> None:
    env, config = resolve_config("broccoli/mcc", depth=1, actions="uniform:2", grid="list:;0.0",
                                 initial_states="list:-0.5,0")  # fmt: skip
    problem = Problem(env, config)
    tree = Split(1, 0.0, Leaf(-1.0), Leaf(1.0))
    known = incumbent_found(problem, tree)
    result = search_pruned(env, config)
    assert result.tree.root == tree
    assert (known.goal, known.score) == (result.goal, result.score)
    assert problem.tree(known) == tree


def test_incumbent_through_synthesise_and_fewer_steps() -> None:
    options = {"depth": 2, "actions": "uniform:3", "grid": "count:5",
               "initial_states": "list:-0.5,0;-0.4,0", "horizon": 300, "workers": 1}  # fmt: skip
    depth_one = romanesco.synthesise("broccoli/mcc", **{**options, "depth": 1})
    # The block kernel, which takes the incumbent (the lazy search, the default, does not).
    plain = romanesco.synthesise("broccoli/mcc", **options, strategy="blocks")
    seeded = romanesco.synthesise("broccoli/mcc", **options, incumbent=depth_one.tree.root)
    check_same_result(seeded, plain, label="with incumbent")
    assert seeded.stats.env_steps <= plain.stats.env_steps


MCC = {"depth": 2, "max_nodes": 2, "actions": "uniform:3", "grid": "count:3",
       "initial_states": "list:-0.5,0"}  # fmt: skip


@pytest.mark.parametrize(
    ("tree", "message"),
    [
        (Split(0, 0.125, Leaf(0.0), Leaf(1.0)),
         r"incumbent split 0 \(preorder\) has threshold 0.125 on feature 0, which is not in "
         r"the grid count:3 \(3 thresholds for that feature\)"),
        (Split(1, 0.0, Leaf(0.5), Leaf(1.0)),
         r"incumbent leaf 0 \(left to right\) has action 0.5, which is not in the action set "
         r"\[-1.0, 0.0, 1.0\]"),
        (Split(1, 0.0, Split(1, 0.0, Split(1, 0.0, Leaf(0.0), Leaf(1.0)), Leaf(1.0)), Leaf(1.0)),
         "incumbent has depth 3, over the search's depth 2"),
        (Split(1, 0.0, Split(1, 0.0, Leaf(0.0), Leaf(1.0)), Split(1, 0.0, Leaf(0.0), Leaf(1.0))),
         "incumbent has 3 splits, over the search's max_nodes 2"),
        (Split(5, 0.0, Leaf(0.0), Leaf(1.0)), "threshold 0.0 on feature 5, which is not in"),
        ("Leaf(1.0)", "incumbent must be a tree"),
    ],
)  # fmt: skip
def test_trees_outside_the_space_are_refused(tree: Node, message: str) -> None:
    with pytest.raises(SpecError, match=message):
        romanesco.synthesise("broccoli/mcc", **MCC, incumbent=tree)


def test_incumbent_with_the_naive_or_a_searching_discretiser_is_refused() -> None:
    with pytest.raises(
        SpecError, match="incumbent works with a single pruned search, not strategy 'oracle'"
    ) as refused:
        romanesco.synthesise("broccoli/mcc", **MCC, naive=True, incumbent=Leaf(0.0))
    assert refused.value.parameter == "incumbent"
    with pytest.raises(SpecError, match="incumbent works with a single pruned search, not the "
                       "searching discretiser 'cheap-trees:n=2,k=1,m=1'"):  # fmt: skip
        romanesco.synthesise("broccoli/mcc", **{**MCC, "actions": "cheap-trees:n=2,k=1,m=1"},
                             incumbent=Leaf(0.0))  # fmt: skip


def test_a_minus_zero_action_is_the_space_s_zero() -> None:
    env, config = resolve_config("broccoli/mcc", **MCC)
    problem = Problem(env, config)
    known = incumbent_found(problem, Split(1, 0.0, Leaf(-0.0), Leaf(1.0)))
    assert problem.tree(known) == Split(1, 0.0, Leaf(0.0), Leaf(1.0))
