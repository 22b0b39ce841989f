"""The static discretisers and the spec parsing of the registry."""

from __future__ import annotations

import pytest

from romanesco.discretise import (
    DISCRETISERS,
    SearchingDiscretiser,
    StaticDiscretiser,
    actions_for,
    geo_progression_actions,
    geo_recession_actions,
    resolve_discretiser,
)
from romanesco.envs import make
from romanesco.errors import SpecError

from ..tree.strategies import exactly

MCC = make("broccoli/mcc").spec  # actions in [-1, 1]
PENC = make("broccoli/penc").spec  # actions in [-2, 2]


def values(spec: str, env: object = MCC) -> tuple[float, ...]:
    return resolve_discretiser(spec).action_set(env).values  # type: ignore[union-attr,arg-type]


def test_the_registry_names_every_discretiser() -> None:
    assert list(DISCRETISERS) == [
        "uniform",
        "geo-progression",
        "geo-recession",
        "list",
        "cheap-trees",
        "td3",
        "critic",
    ]


def test_geo_progression_halves_toward_zero() -> None:
    assert values("geo-progression:9") == (-1, -0.5, -0.25, -0.125, 0, 0.125, 0.25, 0.5, 1)
    assert values("geo-progression:8") == (-1, -0.5, -0.25, -0.125, 0.125, 0.25, 0.5, 1)
    assert values("geo-progression:n=3") == (-1, 0, 1)
    assert values("geo-progression:1") == (0,)
    assert values("geo-progression:5", PENC) == (-2, -1, 0, 1, 2)


def test_geo_recession_is_dense_near_the_bound() -> None:
    assert values("geo-recession:9") == (-1, -0.875, -0.75, -0.5, 0, 0.5, 0.75, 0.875, 1)
    assert values("geo-recession:8") == (-1, -0.875, -0.75, -0.5, 0.5, 0.75, 0.875, 1)
    assert values("geo-recession:2") == (-1, 1)
    assert values("geo-recession:9", PENC) == (-2, -1.75, -1.5, -1, 0, 1, 1.5, 1.75, 2)


def test_geometric_sides_scale_by_their_own_bound() -> None:
    assert geo_progression_actions(5, -3.0, 1.0) == [-3.0, -1.5, 0.0, 0.5, 1.0]
    assert geo_recession_actions(6, -4.0, 2.0) == [-4.0, -3.0, -2.0, 1.0, 1.5, 2.0]


def test_uniform_and_list_keep_their_forms() -> None:
    assert values("uniform:5", PENC) == (-2, -1, 0, 1, 2)
    assert values("uniform:n=4") == (-1, -0.5, 0.5, 1)
    assert values("list:0.5,-1,0") == (-1, 0, 0.5)
    assert resolve_discretiser("uniform:5").action_set(PENC).spec == "uniform:5"


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        (
            "geo:3",
            "actions must name a discretiser (uniform, geo-progression, geo-recession, list, "
            "cheap-trees, td3, critic), got 'geo:3'",
        ),
        (
            "geo-progression:x",
            "actions geo-progression:n needs a whole number n, got 'geo-progression:x'",
        ),
        ("geo-recession:0", "actions geo-recession:n needs n >= 1, got 'geo-recession:0'"),
        ("uniform", "actions uniform:n needs exactly the parameter n, got 'uniform'"),
        (
            "uniform:n=3,k=2",
            "actions uniform:n needs exactly the parameter n, got 'uniform:n=3,k=2'",
        ),
        (
            "cheap-trees:n=4,k",
            "actions parameters must look like key=value, got 'k' in 'cheap-trees:n=4,k'",
        ),
        ("cheap-trees:n=4,n=5", "actions parameter n is given twice in 'cheap-trees:n=4,n=5'"),
        (
            "cheap-trees:q=1",
            "actions cheap-trees has no parameter 'q' (expected one of n, k, m, seed, round, "
            "depth, max_nodes), got 'cheap-trees:q=1'",
        ),
        (
            "cheap-trees:k=two",
            "actions cheap-trees parameter k must be a whole number, got 'two' "
            "in 'cheap-trees:k=two'",
        ),
        (
            "cheap-trees:n=0",
            "actions cheap-trees parameter n must be >= 1, got 0 in 'cheap-trees:n=0'",
        ),
        (
            "cheap-trees:seed=-1",
            "actions cheap-trees parameter seed must be >= 0, got -1 in 'cheap-trees:seed=-1'",
        ),
        (
            "cheap-trees:k=2,m=3",
            "actions cheap-trees parameter m must be <= k (2), got 3 in 'cheap-trees:k=2,m=3'",
        ),
    ],
)
def test_bad_specs_are_refused_naming_actions_and_the_spec(spec: str, message: str) -> None:
    with pytest.raises(SpecError, match=exactly(message)):
        resolve_discretiser(spec)


def test_actions_outside_the_bounds_are_refused() -> None:
    with pytest.raises(
        SpecError, match=exactly("actions must lie in [-1.0, 1.0] for broccoli/mcc, got 2.0")
    ):
        values("list:0,2")


@pytest.mark.parametrize(
    "spec", ["uniform:5", "geo-progression:5", "geo-recession:n=5", "list:-1,1"]
)
def test_the_one_front_door_reads_the_one_static_registry(spec: str) -> None:
    # romanesco.synthesise is the only synthesise (the search package has none), and
    # its static specs resolve through the one registry, ACTION_SPECS, that the
    # search's config resolution (resolve_config) reads too.
    import romanesco
    from romanesco import search
    from romanesco.search import ACTION_SPECS, ActionSet, resolve_config, search_pruned

    assert not hasattr(search, "synthesise")
    assert spec.partition(":")[0] in ACTION_SPECS
    assert ActionSet.parse(spec, MCC).values == values(spec)
    settings = {"depth": 0, "grid": "count:1", "initial_states": "list:-0.5,0", "horizon": 5}
    library = romanesco.synthesise("broccoli/mcc", actions=spec, **settings)
    env, config = resolve_config("broccoli/mcc", actions=spec, **settings)
    searched = search_pruned(env, config)
    assert library.tree == searched.tree and library.score == searched.score
    assert library.config == config


# One spec per discretiser of the registry.
EXAMPLES = {
    "uniform": "uniform:3",
    "geo-progression": "geo-progression:3",
    "geo-recession": "geo-recession:3",
    "list": "list:0",
    "cheap-trees": "cheap-trees:n=4,k=3",
    "td3": "td3",
    "critic": "critic",
}


@pytest.mark.parametrize("name", list(DISCRETISERS))
def test_every_discretiser_is_static_or_searching(name: str) -> None:
    discretiser = resolve_discretiser(EXAMPLES[name])
    static = isinstance(discretiser, StaticDiscretiser)
    assert static != isinstance(discretiser, SearchingDiscretiser)
    assert discretiser.spec == EXAMPLES[name]
    actions = actions_for(discretiser, MCC)
    if static:
        assert actions == discretiser.action_set(MCC)
    else:  # the one-action stand-in its own searches replace
        assert actions.values == (MCC.action_high,)
