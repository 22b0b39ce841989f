"""Initial-state specs: ``list:x,v;x,v`` and ``gym-seeds:A-B``."""

from __future__ import annotations

import re
from typing import TYPE_CHECKING

import numpy as np

from romanesco.errors import SpecError

if TYPE_CHECKING:
    from romanesco.envs._base import Environment

__all__ = ["MAX_SEEDS", "parse_initial_states"]

# A guard against typos such as gym-seeds:0-1000000 that would build a huge array.
MAX_SEEDS = 100_000

_SEEDS = re.compile(r"(\d+)(?:-(\d+))?")


def parse_initial_states(env: Environment, spec: str) -> np.ndarray:
    """The initial states a spec names, as state rows of ``env``.

    Parameters
    ----------
    env : Environment
        The environment the states belong to.
    spec : str
        ``list:V,V,...;V,V,...`` gives each state's ``env.spec.state_variables``
        (states separated by ``;``); ``gym-seeds:A-B`` (or ``gym-seeds:A``)
        gives the states ``reset(seed=s)`` produces for ``s`` in ``A..B``.

    Examples
    --------
    >>> from romanesco.envs import make
    >>> parse_initial_states(make("broccoli/mcc"), "list:-0.5,0;-0.45,0").tolist()
    [[-0.5, 0.0], [-0.45, 0.0]]
    """
    if not isinstance(spec, str):
        raise SpecError(f"initial_states must be a spec string, got {spec!r}")
    kind, sep, body = spec.partition(":")
    if not sep:
        raise SpecError(
            f"initial_states must look like 'list:...' or 'gym-seeds:A-B', got {spec!r}"
        )
    if kind == "list":
        return _parse_list(env, spec, body)
    if kind == "gym-seeds":
        return _parse_seeds(env, spec, body)
    raise SpecError(f"initial_states kind must be 'list' or 'gym-seeds', got {kind!r} in {spec!r}")


def _parse_list(env: Environment, spec: str, body: str) -> np.ndarray:
    rows = []
    for index, chunk in enumerate(body.split(";")):
        try:
            values = tuple(float(part) for part in chunk.split(","))
        except ValueError:
            raise SpecError(
                f"initial_states state {index} must be comma-separated numbers, "
                f"got {chunk!r} in {spec!r}"
            ) from None
        try:
            rows.append(env.make_state(values))
        except SpecError as error:
            raise SpecError(f"initial_states state {index} in {spec!r}: {error}") from None
    return np.array(rows, dtype=np.float64)


def _parse_seeds(env: Environment, spec: str, body: str) -> np.ndarray:
    match = _SEEDS.fullmatch(body)
    if match is None:
        raise SpecError(
            f"initial_states gym-seeds must be 'A-B' with integers A <= B, got {spec!r}"
        )
    first = int(match.group(1))
    last = int(match.group(2)) if match.group(2) is not None else first
    if last < first:
        raise SpecError(f"initial_states gym-seeds needs A <= B, got {spec!r}")
    if last - first + 1 > MAX_SEEDS:
        raise SpecError(
            f"initial_states gym-seeds names at most {MAX_SEEDS} seeds, "
            f"got {last - first + 1} in {spec!r}"
        )
    return np.array([env.reset_state(seed) for seed in range(first, last + 1)], dtype=np.float64)
