"""The warning of initial states that end the episode before the first action.

The library refuses a state outside the state space
(:func:`romanesco.search.check_initial_states`); a state that ends the
episode at once (a cart pole past its angle limit) is allowed by its
environment, so the commands only warn about it.
"""

from __future__ import annotations

import sys

import numpy as np

from romanesco.envs import Environment
from romanesco.search import check_initial_states

__all__ = ["warn_of_ended_states"]


def warn_of_ended_states(environment: Environment, states: np.ndarray, command: str) -> None:
    """Check ``states`` (SpecError naming ``initial_states``); warn of those that end at once."""
    spec = environment.spec
    for row in check_initial_states(environment, states):
        values = ", ".join(
            f"{name} = {float(states[row, column])!r}"
            for column, name in enumerate(spec.state_variables)
        )
        print(
            f"romanesco {command}: warning: initial state {row} ({values}) ends the episode "
            "before the first action",
            file=sys.stderr,
        )
