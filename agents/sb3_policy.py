"""A saved Stable-Baselines3 model (plus its ``VecNormalize`` statistics) as a project policy.

A model folder, as written by ``scripts/train.py`` (or by hand), holds ``model.zip``, optionally
``vecnormalize.pkl`` and ``record.json`` (whose ``algo`` names the algorithm; without it the
algorithm is read from the zip's ``data``). :class:`SB3ModelPolicy` normalises the observation with
the frozen statistics (no env needed) and calls the model's deterministic ``predict``::

    policy = SB3ModelPolicy.load("models/ppo_PendubotBalanceRandomized-v0")
    action, _ = policy.predict(obs)          # obs (6,) -> (1,), or (N, 6) -> (N, 1)
"""

from __future__ import annotations

import json
import pickle
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from agents.policy import Policy, as_batch

__all__ = ["SB3ModelPolicy", "load_sb3_model", "model_algo"]

_ALGOS = ("ppo", "sac", "td3", "a2c", "ddpg", "tqc")


def model_algo(path: str | Path) -> str:
    """The algorithm of a model folder or zip: ``record.json``'s ``algo``, else the zip's policy class."""
    path = Path(path)
    folder = path if path.is_dir() else path.parent
    record = folder / "record.json"
    if record.exists():
        algo = json.loads(record.read_text()).get("algo")
        if algo:
            return str(algo).lower()
    zip_path = path / "model.zip" if path.is_dir() else path
    with zipfile.ZipFile(zip_path) as zf:
        data = json.loads(zf.read("data"))
    module = data.get("policy_class", {}).get("__module__", "")
    for algo in _ALGOS:
        if f".{algo}." in f"{module}.":
            return algo
    if module.endswith("common.policies"):  # the on-policy algorithms share ActorCriticPolicy
        return "ppo" if "clip_range" in data else "a2c"
    raise ValueError(f"cannot tell the algorithm of {zip_path}; add record.json with an 'algo' key")


def _algo_class(algo: str):
    if algo == "tqc":
        from sb3_contrib import TQC

        return TQC
    import stable_baselines3 as sb3

    return getattr(sb3, algo.upper())


def load_sb3_model(path: str | Path, file: str = "model.zip"):
    """``(model, vecnormalize_or_None)`` from a model folder (``file``: ``model.zip`` or ``best_model.zip``)."""
    path = Path(path)
    zip_path = path / file if path.is_dir() else path
    folder = zip_path.parent
    model = _algo_class(model_algo(folder if (folder / "record.json").exists() else zip_path)).load(
        zip_path, device="cpu"
    )
    stats_name = "best_vecnormalize.pkl" if zip_path.name.startswith("best") else "vecnormalize.pkl"
    stats_path = folder / stats_name
    if not stats_path.exists() and stats_name != "vecnormalize.pkl":
        stats_path = folder / "vecnormalize.pkl"
    vecnorm = None
    if stats_path.exists():
        with open(stats_path, "rb") as f:
            vecnorm = pickle.load(f)
        vecnorm.training = False
        vecnorm.norm_reward = False
    return model, vecnorm


class SB3ModelPolicy(Policy):
    """A trained SB3 model with frozen observation normalisation, behind the project's interface.

    Stateless (MLP policies): ``state`` is passed through to the model and ``episode_start`` is
    forwarded, so recurrent models from ``sb3_contrib`` work too.
    """

    def __init__(self, model: Any, vecnormalize: Any = None, name: str = "sb3") -> None:
        self.model = model
        self.vecnormalize = vecnormalize
        self.name = name
        self.obs_dim = int(np.prod(model.observation_space.shape))

    @classmethod
    def load(cls, path: str | Path, file: str = "model.zip") -> SB3ModelPolicy:
        model, vecnorm = load_sb3_model(path, file)
        return cls(model, vecnorm, name=Path(path).name)

    def normalize(self, obs: np.ndarray) -> np.ndarray:
        """The observation as the model saw it in training (``VecNormalize``'s frozen statistics)."""
        if self.vecnormalize is None or not getattr(self.vecnormalize, "norm_obs", True):
            return obs.astype(np.float32)
        return self.vecnormalize.normalize_obs(obs.astype(np.float32)).astype(np.float32)

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        batch, single = as_batch(obs, min_dim=self.obs_dim)
        batch = batch[:, : self.obs_dim]
        action, state = self.model.predict(
            self.normalize(batch), state=state, episode_start=episode_start, deterministic=deterministic
        )
        action = np.clip(np.asarray(action, dtype=np.float32).reshape(batch.shape[0], -1), -1.0, 1.0)
        return (action[0] if single else action), state
