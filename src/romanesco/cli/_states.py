"""Initial states checked against the state space of their environment.

A state variable whose kernel keeps it within bounds (mountain car's
position and speed, the pendulum's angular speed: the environment's
``state_bounds``) must start within them; any other value is refused,
naming the variable and the range. A state that ends the episode before the
first action (a cart pole past its angle limit) is allowed by its
environment, so it is only warned about.
"""

from __future__ import annotations

import sys

import numpy as np

from romanesco.envs import Environment
from romanesco.errors import SpecError

__all__ = ["check_initial_states"]


def check_initial_states(
    environment: Environment, states: np.ndarray, flag: str, command: str
) -> None:
    """Refuse a state outside the state space (naming ``flag``); warn of one that ends at once."""
    spec = environment.spec
    for column, (name, bounds) in enumerate(
        zip(spec.state_variables, environment.state_bounds, strict=True)
    ):
        if bounds is None:
            continue
        low, high = bounds
        for row, value in enumerate(states[:, column].tolist()):
            if not low <= value <= high:
                raise SpecError(
                    f"{flag}: state {row} has {name} = {value!r}, outside [{low!r}, {high!r}], "
                    f"the range {spec.id} keeps {name} in"
                )
    _, ended = environment.start(np.array(states, dtype=np.float64))
    for row in np.flatnonzero(ended).tolist():
        values = ", ".join(
            f"{name} = {float(states[row, column])!r}"
            for column, name in enumerate(spec.state_variables)
        )
        print(
            f"romanesco {command}: warning: initial state {row} ({values}) ends the episode "
            "before the first action",
            file=sys.stderr,
        )
