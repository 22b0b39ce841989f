"""The discretiser registry and the static action sets."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TypeAlias

from romanesco.discretise._cheap_trees import CheapTrees
from romanesco.discretise._critic import CriticActions
from romanesco.discretise._spec import parse_parameters
from romanesco.discretise._td3 import TD3Sets
from romanesco.envs import EnvSpec
from romanesco.errors import SpecError
from romanesco.search import ACTION_SPECS, ActionSet

__all__ = [
    "DISCRETISERS",
    "Discretiser",
    "SearchingDiscretiser",
    "StaticDiscretiser",
    "geo_progression_actions",
    "geo_recession_actions",
    "parse_parameters",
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


def geo_progression_actions(n: int, low: float, high: float) -> list[float]:
    """Halving toward zero from the bound: magnitudes ``bound / 2**k``, ``k = 0..n//2 - 1``.

    Odd ``n`` adds 0. The negative side scales ``|low|``, the positive side ``high``.

    >>> geo_progression_actions(9, -1.0, 1.0)
    [-1.0, -0.5, -0.25, -0.125, 0.0, 0.125, 0.25, 0.5, 1.0]
    """
    fractions = [0.5**k for k in range(n // 2)]
    return _mirror(fractions, n, low, high)


def geo_recession_actions(n: int, low: float, high: float) -> list[float]:
    """Dense near the bound: magnitudes ``bound * (1 - 2**-k)``, ``k = 1..n//2 - 1``, and the bound.

    Odd ``n`` adds 0. The negative side scales ``|low|``, the positive side ``high``.

    >>> geo_recession_actions(9, -1.0, 1.0)
    [-1.0, -0.875, -0.75, -0.5, 0.0, 0.5, 0.75, 0.875, 1.0]
    """
    m = n // 2
    fractions = [1.0 - 0.5**k for k in range(1, m)] + ([1.0] if m else [])
    return _mirror(fractions, n, low, high)


def _mirror(fractions: list[float], n: int, low: float, high: float) -> list[float]:
    values = [0.0] if n % 2 else []
    values += [low * f for f in fractions] + [high * f for f in fractions]
    return sorted(values)


def _count(spec: str, body: str) -> int:
    name = spec.partition(":")[0]
    parameters = parse_parameters(spec, body, positional="n")
    unknown = set(parameters) - {"n"}
    if unknown or "n" not in parameters:
        raise SpecError(f"actions {name}:n needs exactly the parameter n, got {spec!r}")
    try:
        n = int(parameters["n"])
    except ValueError:
        raise SpecError(f"actions {name}:n needs a whole number n, got {spec!r}") from None
    if n < 1:
        raise SpecError(f"actions {name}:n needs n >= 1, got {spec!r}")
    return n


def _uniform(spec: str, body: str) -> StaticDiscretiser:
    n = _count(spec, body)
    return StaticDiscretiser(spec, lambda env: ACTION_SPECS["uniform"](str(n), spec, env))


def _geometric(
    actions: Callable[[int, float, float], list[float]],
) -> Callable[..., StaticDiscretiser]:
    def factory(spec: str, body: str) -> StaticDiscretiser:
        n = _count(spec, body)
        return StaticDiscretiser(spec, lambda env: actions(n, env.action_low, env.action_high))

    return factory


def _list(spec: str, body: str) -> StaticDiscretiser:
    return StaticDiscretiser(spec, lambda env: ACTION_SPECS["list"](body, spec, env))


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


# Name -> factory of (whole spec, the text after "name:") giving the discretiser.
DISCRETISERS: dict[str, Callable[[str, str], Discretiser]] = {
    "uniform": _uniform,
    "geo-progression": _geometric(geo_progression_actions),
    "geo-recession": _geometric(geo_recession_actions),
    "list": _list,
    "cheap-trees": CheapTrees.parse,
    "td3": TD3Sets.parse,
    "critic": CriticActions.parse,
}
