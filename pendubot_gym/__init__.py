"""pendubot-gym: the pendubot with friction (Eom & Chwa, IEEE T-RO 2015) as Gymnasium environments.

Importing the package registers five ids, each with 10 s episodes:

* ``pendubot_gym/PendubotSwingUp-v0`` — start hanging with small noise, swing up and balance;
* ``pendubot_gym/PendubotBalance-v0`` — start near upright, balance (ends when the arm falls);
* ``pendubot_gym/PendubotSwingUpRandomized-v0`` and ``pendubot_gym/PendubotBalanceRandomized-v0``
  — the same with the shoulder friction randomised per episode (each coefficient scaled
  log-uniformly in [0.5, 2]);
* ``pendubot_gym/PendubotC1SwingUpFriction-v0`` — RealAIGym's pendubot C.1 (6 N m, 2 ms, 5000
  steps) with its identified friction on both joints, each coefficient x log-U[0.5, 2].

``gym.make("pendubot_gym:pendubot_gym/PendubotSwingUp-v0")`` imports the package first.
``gym.make_vec(id, num_envs=N)`` builds the batched :class:`PendubotVectorEnv` (compiled loops
step all ``N``); ``pendubot_gym.envs.sb3.make_sb3_vec_env(id, n_envs=N)`` presents it to
Stable-Baselines3.
"""

from __future__ import annotations

import importlib
from typing import Any

from pendubot_gym.envs.registry import ENV_IDS, register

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

#: Names this package hands on, and the module that defines each: imported on first use, so
#: that ``import pendubot_gym`` (which every ``gym.make`` of an id does) compiles nothing.
_LAZY = {
    "PendubotEnv": "pendubot_gym.envs.env",
    "PendubotVectorEnv": "pendubot_gym.envs.vector_env",
    "PendubotParams": "pendubot_gym.dynamics.params",
    "PRESETS": "pendubot_gym.dynamics.params",
    "PAPER_LIKE": "pendubot_gym.dynamics.friction",
    "DEFAULT_RANDOMIZATION": "pendubot_gym.envs.randomize",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'pendubot_gym' has no attribute {name!r}")


register()
