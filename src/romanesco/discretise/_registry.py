"""The discretiser registry and the static action sets."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol, TypeAlias, runtime_checkable

from romanesco.envs import Environment, EnvSpec
from romanesco.errors import SpecError
from romanesco.search import ACTION_SPECS, ActionSet, ProgressCallback, Result, SearchConfig

__all__ = [
    "DISCRETISERS",
    "Discretiser",
    "SearchingDiscretiser",
    "StaticDiscretiser",
    "actions_for",
    "resolve_discretiser",
]


@dataclass(frozen=True, slots=True)
class StaticDiscretiser:
    """A discretiser whose actions depend only on the environment's bounds.

    ``values`` maps the environment spec to the action values.
    """

    spec: str
    values: Callable[[EnvSpec], list[float]]

    def action_set(self, env: EnvSpec) -> ActionSet:
        """The sorted action set for ``env``; SpecError when an action is out of bounds."""
        return ActionSet.of(self.values(env), env, spec=self.spec)


def _static(name: str) -> Callable[[str, str], StaticDiscretiser]:
    def factory(spec: str, body: str) -> StaticDiscretiser:
        return StaticDiscretiser(spec, ACTION_SPECS[name](body, spec))

    return factory


@runtime_checkable
class SearchingDiscretiser(Protocol):
    """A discretiser that runs searches itself to choose the actions (cheap-trees, td3, critic).

    ``run`` searches in ``config`` (whose actions it replaces) with
    ``search`` (:func:`~romanesco.search.search_pruned`, or
    :func:`~romanesco.search.search_naive` for the reference search),
    telling ``stage`` which of its searches starts, and returns the result
    that answers the whole method.
    """

    @property
    def spec(self) -> str:
        """The spec that names it, for example ``"cheap-trees:n=4,k=2"``."""

    def run(
        self,
        env: Environment,
        config: SearchConfig,
        *,
        progress: ProgressCallback | None = None,
        stage: Callable[[str], None] | None = None,
        search: Callable[..., Result] = ...,
    ) -> Result: ...


#: What a spec names: a static action set (``action_set``) or a searching method (``run``).
Discretiser: TypeAlias = StaticDiscretiser | SearchingDiscretiser


def actions_for(discretiser: Discretiser, env: EnvSpec) -> ActionSet:
    """The action set a search config for ``discretiser`` starts with.

    A static discretiser's own; for a searching one a one-action stand-in,
    which its searches replace (the config's other settings are what it
    reads).

    Examples
    --------
    >>> from romanesco.envs import make
    >>> actions_for(resolve_discretiser("uniform:3"), make("broccoli/mcc").spec).values
    (-1.0, 0.0, 1.0)
    """
    if isinstance(discretiser, StaticDiscretiser):
        return discretiser.action_set(env)
    return ActionSet.of([env.action_high], env)


def resolve_discretiser(spec: str) -> Discretiser:
    """The discretiser a spec names; SpecError naming ``actions`` and the spec otherwise."""
    if not isinstance(spec, str):
        raise SpecError(f"actions must be a spec string, got {spec!r}")
    name, _, body = spec.partition(":")
    factory = DISCRETISERS.get(name)
    if factory is None:
        raise SpecError(
            f"actions must name a discretiser ({', '.join(DISCRETISERS)}), got {spec!r}"
        )
    return factory(spec, body)


def _searching(module: str, name: str) -> Callable[[str, str], Discretiser]:
    """The factory of a searching discretiser, whose module is imported when it is asked for."""

    def parse(spec: str, body: str) -> Discretiser:
        import importlib

        found = getattr(importlib.import_module(f"romanesco.discretise.{module}"), name)
        parsed: Discretiser = found.parse(spec, body)
        return parsed

    return parse


# Name -> factory of (whole spec, the text after "name:") giving the discretiser:
# the static action sets of the search's one registry, then the searching ones.
DISCRETISERS: dict[str, Callable[[str, str], Discretiser]] = {
    **{name: _static(name) for name in ACTION_SPECS},
    "cheap-trees": _searching("_cheap_trees", "CheapTrees"),
    "td3": _searching("_td3", "TD3Sets"),
    "critic": _searching("_critic", "CriticActions"),
}
