"""Predicate grids, action sets and the canonical enumeration order."""

from __future__ import annotations

import itertools

import pytest

from romanesco.envs import make
from romanesco.errors import SpecError
from romanesco.search import ActionSet, PredicateGrid, SearchSpace, shapes
from romanesco.tree import Leaf, Split, broccoli_threshold

MCC = make("broccoli/mcc").spec
PENC = make("broccoli/penc").spec
CPC = make("broccoli/cpc").spec


def test_increment_grid_reproduces_the_papers_thresholds() -> None:
    grid = PredicateGrid.parse("increment:0.1,0.014", MCC)
    # L / i is within 1e-6 of 18 and of 10, so K = 17 and 9.
    assert [len(t) for t in grid.thresholds] == [17, 9]
    assert grid.thresholds[0] == tuple(broccoli_threshold(-1.2 + k * 0.1) for k in range(1, 18))
    assert grid.thresholds[1] == tuple(broccoli_threshold(-0.07 + k * 0.014) for k in range(1, 10))
    assert grid.thresholds[1][4] == -1e-06  # Broccoli's velocity >= 0.0 test
    assert [len(t) for t in PredicateGrid.parse("increment:0.1,0.1", PENC).thresholds] == [19, 159]
    cpc = PredicateGrid.parse("increment:0.1,0.1,0.05,0.1", CPC)
    assert [len(t) for t in cpc.thresholds] == [47, 19, 16, 19]


def test_increment_that_does_not_divide_the_range_uses_floor() -> None:
    # L / i = 1.8 / 0.25 = 7.2: thresholds lo + k i for k = 1..7.
    grid = PredicateGrid.parse("increment:0.25,0", MCC)
    assert grid.thresholds == (tuple(broccoli_threshold(-1.2 + k * 0.25) for k in range(1, 8)), ())


def test_count_and_list_grids() -> None:
    grid = PredicateGrid.parse("count:3,1", MCC)
    length = 0.6 - -1.2  # 1.7999999999999998, as the grid computes it
    assert grid.thresholds == (tuple(-1.2 + length * j / 4 for j in (1, 2, 3)), (0.0,))
    assert grid.thresholds[0][1] == -0.30000000000000004
    speed = 0.07 - -0.07
    assert PredicateGrid.parse("count:2", MCC).thresholds[1] == (
        -0.07 + speed * 1 / 3,
        -0.07 + speed * 2 / 3,
    )
    assert PredicateGrid.parse("list:0.5,-0.5;", MCC).thresholds == ((-0.5, 0.5), ())
    assert PredicateGrid.parse("list:;0", MCC).usable_features == (1,)


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("steps:1,2", r"grid must look like 'increment:\.\.\.', 'count:\.\.\.' or 'list:\.\.\.', "
         r"got 'steps:1,2'"),
        ("count:1,2,3", r"grid 'count:1,2,3' must give 2 values, one per feature of broccoli/mcc "
         r"\(position, velocity\), got 3"),
        ("count:x", r"grid values must be numbers, got 'x' in 'count:x'"),
        ("count:1.5", r"grid count must be whole numbers, got 1\.5 in 'count:1\.5'"),
        ("increment:-0.1", r"grid values must be finite and >= 0, got '-0\.1'"),
        ("increment:inf", r"grid values must be finite and >= 0, got 'inf'"),
        ("list:0.1", r"grid 'list:0\.1' must give 2 ';'-separated threshold lists"),
        ("list:a;", r"grid thresholds must be numbers, got 'a' for feature 0"),
        ("list:nan;", r"grid thresholds must be finite, got 'nan'"),
        ("list:1,1;", r"grid thresholds of feature 0 repeat a value"),
    ],
)  # fmt: skip
def test_bad_grid_specs_are_refused(spec: str, message: str) -> None:
    with pytest.raises(SpecError, match=message):
        PredicateGrid.parse(spec, MCC)


def test_uniform_actions_follow_the_paper() -> None:
    values = {n: ActionSet.parse(f"uniform:{n}", MCC).values for n in (1, 2, 4, 5, 8, 9)}
    assert values[1] == (0.0,)
    assert values[2] == (-1.0, 1.0)
    assert values[4] == (-1.0, -0.5, 0.5, 1.0)
    assert values[5] == (-1.0, -0.5, 0.0, 0.5, 1.0)
    assert values[8] == (-1.0, -0.75, -0.5, -0.25, 0.25, 0.5, 0.75, 1.0)
    assert values[9] == (-1.0, -0.75, -0.5, -0.25, 0.0, 0.25, 0.5, 0.75, 1.0)
    assert ActionSet.parse("uniform:4", PENC).values == (-2.0, -1.0, 1.0, 2.0)
    assert ActionSet.parse("list:1,-1,0.5", MCC).values == (-1.0, 0.5, 1.0)


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        (
            "uniform",
            r"actions must look like 'uniform:\.\.\.', 'geo-progression:\.\.\.', "
            r"'geo-recession:\.\.\.' or 'list:\.\.\.', got 'uniform'",
        ),
        ("geo:3", r"actions must look like .* got 'geo:3'"),
        ("uniform:x", r"actions uniform:n needs a whole number n, got 'uniform:x'"),
        ("uniform:0", r"actions uniform:n needs n >= 1, got 'uniform:0'"),
        ("list:1,a", r"actions list must be comma-separated numbers, got 'list:1,a'"),
        ("list:2", r"actions must lie in \[-1\.0, 1\.0\] for broccoli/mcc, got 2\.0"),
        ("list:0,0", r"actions must be distinct, got \[0\.0, 0\.0\]"),
        ("list:nan", r"actions must be finite, got nan"),
    ],
)
def test_bad_action_specs_are_refused(spec: str, message: str) -> None:
    with pytest.raises(SpecError, match=message):
        ActionSet.parse(spec, MCC)


def test_shapes_in_canonical_order() -> None:
    listed = [(s.le, s.gt) for s in shapes(2, 3)]
    assert listed == [
        ((), ()),  # a single leaf
        ((-1,), (-2,)),  # one split
        ((-1, -2), (1, -3)),  # a split under gt
        ((1, -1), (-3, -2)),  # a split under le
        ((1, -1, -3), (2, -2, -4)),  # the full tree
    ]
    assert len(shapes(3, 7)) == 1 + 1 + 2 + 5 + 6 + 6 + 4 + 1


def test_space_lists_every_tree_in_canonical_order() -> None:
    grid = PredicateGrid(((0.0, 1.0), (5.0,)))
    actions = ActionSet((-1.0, 1.0))
    space = SearchSpace(grid, actions, depth=2, max_nodes=2)
    trees = list(space.trees())
    assert len(trees) == space.count() == 2 + 3 * 4 + 2 * 9 * 8
    assert len(set(trees)) == len(trees)
    assert trees[:3] == [Leaf(-1.0), Leaf(1.0), Split(0, 0.0, Leaf(-1.0), Leaf(-1.0))]
    # Within a shape and features: actions outer, thresholds inner.
    assert trees[2:6] == [
        Split(0, t, Leaf(a), Leaf(b))
        for (a, b), t in itertools.islice(
            itertools.product(itertools.product((-1.0, 1.0), repeat=2), (0.0, 1.0)), 4
        )
    ]


def test_bad_depth_and_nodes_are_refused() -> None:
    grid, actions = PredicateGrid(((0.0,),)), ActionSet((0.0,))
    with pytest.raises(SpecError, match=r"depth must be an integer in \[0, 64\], got -1"):
        SearchSpace(grid, actions, depth=-1, max_nodes=1)
    with pytest.raises(SpecError, match=r"max_nodes must be an integer >= 0, got -2"):
        SearchSpace(grid, actions, depth=1, max_nodes=-2)
