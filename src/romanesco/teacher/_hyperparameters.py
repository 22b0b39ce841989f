"""The TD3 hyperparameters of the shipped teachers, one documented set per environment.

``Pendulum-v1`` uses RL Baselines3 Zoo's tuned TD3 settings
(``hyperparams/td3.yml``, listed there as ``Pendulum-v0``/``Pendulum-v1``).
The other two are romanesco's own choices, made to train in a few minutes of
CPU (the paper trained for about 1000 seconds):

- ``CartPoleContinuous-v1``: the paper says it used settings similar to the
  Pendulum's; so do we, with a smaller network ([64, 64]), earlier learning
  (after 1,000 steps) and 50,000 steps: a mean return of 231 of 500 (the
  pole stays up, the cart drifts out). 20,000 steps gave 116; gamma 0.99
  with 60,000 steps gave 187. The paper's teacher balanced all the way.
- ``MountainCarContinuous-v0``: RL Zoo's TD3 entry needs 300,000 steps of
  Ornstein-Uhlenbeck exploration (sigma 0.5, sb3's theta 0.15, dt 0.01), too
  long here, and TD3 often never finds the goal (the paper fell back on a
  pre-trained model); with it for 30,000 steps our teacher learnt to stand
  still. That noise varies over ~700 steps and swings the car up in about 11%
  of episodes; OU noise with theta 2 and sigma 1.6 (per step: decay 0.02,
  kick 0.16, so ~50-step pushes of size ~0.8) does in about 88%, so the
  replay buffer holds goal episodes from the start.

The JSON beside each shipped model records what it reached.
"""

from __future__ import annotations

from typing import Any

__all__ = ["HYPERPARAMETERS", "hyperparameters_for"]

# romanesco env ID -> TD3 settings; "timesteps", "noise_type" and "noise_std" are ours,
# the rest go to stable_baselines3.TD3 unchanged.
HYPERPARAMETERS: dict[str, dict[str, Any]] = {
    "Pendulum-v1": {
        "source": "rl-baselines3-zoo hyperparams/td3.yml",
        "timesteps": 20000,
        "gamma": 0.98,
        "buffer_size": 200000,
        "learning_starts": 10000,
        "noise_type": "normal",
        "noise_std": 0.1,
        "gradient_steps": -1,
        "train_freq": [1, "episode"],
        "learning_rate": 1e-3,
        "net_arch": [400, 300],
    },
    "CartPoleContinuous-v1": {
        "source": "romanesco: Pendulum-v1's RL Zoo settings, smaller network, earlier start",
        "timesteps": 50000,
        "gamma": 0.98,
        "buffer_size": 200000,
        "learning_starts": 1000,
        "noise_type": "normal",
        "noise_std": 0.1,
        "gradient_steps": -1,
        "train_freq": [1, "episode"],
        "learning_rate": 1e-3,
        "net_arch": [64, 64],
    },
    "MountainCarContinuous-v0": {
        "source": "romanesco: faster Ornstein-Uhlenbeck exploration, small network",
        "timesteps": 30000,
        "gamma": 0.99,
        "buffer_size": 100000,
        "learning_starts": 1000,
        "noise_type": "ornstein-uhlenbeck",
        "noise_std": 1.6,
        "noise_theta": 2.0,
        "gradient_steps": -1,
        "train_freq": [1, "episode"],
        "learning_rate": 1e-3,
        "net_arch": [64, 64],
    },
}

# For environments without their own entry (the paper variants): Pendulum's RL Zoo settings.
_DEFAULT = "Pendulum-v1"


def hyperparameters_for(env_id: str) -> dict[str, Any]:
    """A copy of the TD3 settings used for ``env_id`` (Pendulum-v1's when it has none)."""
    chosen = HYPERPARAMETERS.get(env_id, HYPERPARAMETERS[_DEFAULT])
    return {key: list(value) if isinstance(value, list) else value for key, value in chosen.items()}
