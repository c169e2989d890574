"""pendubot-gym: the pendubot with friction (Eom & Chwa, IEEE T-RO 2015) as Gymnasium environments.

Importing the package registers four ids, each with 10 s episodes (1000 steps of 10 ms):

* ``pendubot_gym/PendubotSwingUp-v0`` — start hanging with small noise, swing up and balance;
* ``pendubot_gym/PendubotBalance-v0`` — start near upright, balance (ends when the arm falls);
* ``pendubot_gym/PendubotSwingUpRandomized-v0`` and ``pendubot_gym/PendubotBalanceRandomized-v0``
  — the same with the shoulder friction randomised per episode (each coefficient scaled
  log-uniformly in [0.5, 2]).

``gym.make("pendubot_gym:pendubot_gym/PendubotSwingUp-v0")`` imports the package first.
``gym.make_vec(id, num_envs=N)`` builds the batched :class:`PendubotVectorEnv` (compiled loops
step all ``N``); ``pendubot_gym.sb3.make_sb3_vec_env(id, n_envs=N)`` presents it to
Stable-Baselines3.
"""

from __future__ import annotations

import gymnasium as gym

from pendubot_gym.env import PendubotEnv
from pendubot_gym.friction import PAPER_LIKE
from pendubot_gym.params import PRESETS, PendubotParams
from pendubot_gym.randomize import DEFAULT_RANDOMIZATION
from pendubot_gym.vector_env import PendubotVectorEnv

__all__ = [
    "PendubotEnv",
    "PendubotVectorEnv",
    "PendubotParams",
    "PRESETS",
    "PAPER_LIKE",
    "ENV_IDS",
    "DEFAULT_RANDOMIZATION",
]
__version__ = "0.1.0"

#: Registered ids and the keyword arguments they pass to :class:`PendubotEnv`.
ENV_IDS: dict[str, dict] = {
    "pendubot_gym/PendubotSwingUp-v0": {"task": "swing_up"},
    "pendubot_gym/PendubotBalance-v0": {"task": "balance"},
    "pendubot_gym/PendubotSwingUpRandomized-v0": {"task": "swing_up", "randomize": True},
    "pendubot_gym/PendubotBalanceRandomized-v0": {"task": "balance", "randomize": True},
}


def _register() -> None:
    for env_id, kwargs in ENV_IDS.items():
        if env_id not in gym.registry:
            gym.register(
                id=env_id,
                entry_point="pendubot_gym.env:PendubotEnv",
                vector_entry_point="pendubot_gym.vector_env:PendubotVectorEnv",
                max_episode_steps=1000,
                kwargs=dict(kwargs),
            )


_register()
