"""The environment tests run on the built-in environments and on one a test adds."""

from __future__ import annotations

from collections.abc import Iterator

import gymnasium
import pytest

from romanesco.envs import ENVIRONMENTS, register_gymnasium

from .registry import ADDED


@pytest.fixture(scope="package", autouse=True)
def seventh_environment() -> Iterator[None]:
    """Register the test's environment (and its gymnasium ID) while tests/envs runs."""
    ENVIRONMENTS.update(ADDED)
    register_gymnasium()
    try:
        yield
    finally:
        for env_id, cls in ADDED.items():
            del ENVIRONMENTS[env_id]
            if cls.gymnasium_id is not None:
                gymnasium.registry.pop(cls.gymnasium_id, None)
