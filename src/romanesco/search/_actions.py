"""Action sets: the actions a search may put in the leaves."""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

from romanesco.envs import EnvSpec
from romanesco.errors import SpecError

__all__ = ["ACTION_SPECS", "ActionSet", "uniform_actions"]


@dataclass(frozen=True, slots=True)
class ActionSet:
    """A sorted tuple of distinct finite actions.

    Examples
    --------
    >>> from romanesco.envs import make
    >>> ActionSet.parse("uniform:5", make("broccoli/penc").spec).values
    (-2.0, -1.0, 0.0, 1.0, 2.0)
    """

    values: tuple[float, ...]
    spec: str | None = None

    def __post_init__(self) -> None:
        if not self.values:
            raise SpecError("actions must hold at least one action, got none")
        for value in self.values:
            if not (isinstance(value, float) and math.isfinite(value)):
                raise SpecError(f"actions must be finite floats, got {value!r}")
        if any(a >= b for a, b in itertools.pairwise(self.values)):
            raise SpecError(f"actions must be sorted and distinct, got {list(self.values)}")

    @classmethod
    def of(cls, values: Iterable[float], env: EnvSpec, spec: str | None = None) -> ActionSet:
        """Sort, check the bounds of ``env`` and build the set."""
        actions = [float(v) for v in values]
        for value in actions:
            if not math.isfinite(value):
                raise SpecError(f"actions must be finite, got {value!r}")
            if not env.action_low <= value <= env.action_high:
                raise SpecError(
                    f"actions must lie in [{env.action_low}, {env.action_high}] for {env.id}, "
                    f"got {value!r}"
                )
        if len(set(actions)) != len(actions):
            raise SpecError(f"actions must be distinct, got {actions}")
        return cls(tuple(sorted(actions)), spec=spec)

    @classmethod
    def parse(cls, spec: str, env: EnvSpec) -> ActionSet:
        """Build the set a spec names (``uniform:n``, ``list:a,b,...``)."""
        if not isinstance(spec, str):
            raise SpecError(f"actions must be a spec string, got {spec!r}")
        kind, sep, body = spec.partition(":")
        make = ACTION_SPECS.get(kind) if sep else None
        if make is None:
            raise SpecError(
                f"actions must look like {' or '.join(repr(k + ':...') for k in ACTION_SPECS)}, "
                f"got {spec!r}"
            )
        return cls.of(make(body, spec, env), env, spec=spec)

    def to_json(self) -> dict[str, Any]:
        return {"spec": self.spec, "values": list(self.values)}


def uniform_actions(n: int, low: float, high: float) -> list[float]:
    """The paper's uniform sets: 0 and ``+-k/m`` of the bound for odd ``n``, ``+-k/m`` for even.

    ``m = (n - 1) / 2`` for odd ``n`` and ``n / 2`` for even ``n``, ``k = 1..m``;
    the negative side scales ``|low|`` and the positive side ``high``.
    """
    m = (n - 1) // 2 if n % 2 else n // 2
    values = [0.0] if n % 2 else []
    for k in range(1, m + 1):
        values.append(low * k / m)
        values.append(high * k / m)
    return sorted(values)


def _uniform(body: str, spec: str, env: EnvSpec) -> list[float]:
    try:
        n = int(body)
    except ValueError:
        raise SpecError(f"actions uniform:n needs a whole number n, got {spec!r}") from None
    if n < 1:
        raise SpecError(f"actions uniform:n needs n >= 1, got {spec!r}")
    if n == 1:
        return [0.0]
    return uniform_actions(n, env.action_low, env.action_high)


def _list(body: str, spec: str, env: EnvSpec) -> list[float]:
    try:
        return [float(part) for part in body.split(",")]
    except ValueError:
        raise SpecError(f"actions list must be comma-separated numbers, got {spec!r}") from None


# Spec kind -> function of (body, whole spec, env spec) giving the action values.
ACTION_SPECS: dict[str, Callable[[str, str, EnvSpec], list[float]]] = {
    "uniform": _uniform,
    "list": _list,
}
