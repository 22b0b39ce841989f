"""The discretiser registry and the static action sets."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TypeAlias

from romanesco.discretise._cheap_trees import CheapTrees
from romanesco.discretise._critic import CriticActions
from romanesco.discretise._td3 import TD3Sets
from romanesco.envs import EnvSpec
from romanesco.errors import SpecError
from romanesco.search import ACTION_SPECS, ActionSet

__all__ = [
    "DISCRETISERS",
    "Discretiser",
    "SearchingDiscretiser",
    "StaticDiscretiser",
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


# The discretisers that run searches themselves (``run(env, config, ...)``).
SearchingDiscretiser: TypeAlias = CheapTrees | TD3Sets | CriticActions
Discretiser: TypeAlias = StaticDiscretiser | SearchingDiscretiser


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


# Name -> factory of (whole spec, the text after "name:") giving the discretiser:
# the static action sets of the search's one registry, then the searching ones.
DISCRETISERS: dict[str, Callable[[str, str], Discretiser]] = {
    **{name: _static(name) for name in ACTION_SPECS},
    "cheap-trees": CheapTrees.parse,
    "td3": TD3Sets.parse,
    "critic": CriticActions.parse,
}
