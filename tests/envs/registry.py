"""The environments every environment test runs on: the registry's and the one a test adds.

``tests/envs/conftest.py`` adds :data:`ADDED` to ``romanesco.envs.ENVIRONMENTS``
while the environment tests run, so that a new environment is one module and
one registry entry, and every test parametrised over :data:`ENV_IDS` picks it up.
"""

from __future__ import annotations

from romanesco.envs import ENVIRONMENTS, KernelEnvironment

from .double_integrator import DoubleIntegrator

__all__ = [
    "ADDED",
    "ENV_IDS",
    "REGISTERED_WITH_GYMNASIUM",
    "REPLAYED_BY_GYMNASIUM",
]

#: The registry entry the seventh environment needs.
ADDED: dict[str, type[KernelEnvironment]] = {DoubleIntegrator.spec.id: DoubleIntegrator}
_ALL = {**ENVIRONMENTS, **ADDED}

ENV_IDS = list(_ALL)
#: Those gymnasium's own environment replays bit for bit.
REPLAYED_BY_GYMNASIUM = [env_id for env_id, cls in _ALL.items() if cls.gymnasium_replay is not None]


def _registered_by_romanesco(gym_id: str) -> bool:
    import gymnasium

    spec = gymnasium.registry.get(gym_id)
    return spec is None or spec.entry_point == "romanesco.envs:KernelGymEnv"


#: (env ID, gymnasium ID) of those romanesco registers with gymnasium.
REGISTERED_WITH_GYMNASIUM = [
    (env_id, cls.gymnasium_id)
    for env_id, cls in _ALL.items()
    if cls.gymnasium_id is not None and _registered_by_romanesco(cls.gymnasium_id)
]
