"""PPO residual on top of a RealAIGym controller (``pendubot realaigym-residual``): trained in
:class:`pendubot_gym.training.residual.ResidualVecEnv`, saved as a controller folder, evaluated by
the exact protocol.

PPO (Stable-Baselines3) learns a torque residual of at most ``scale`` N m, held for ``hold``
control steps, added to the base controller's torque (:mod:`pendubot_gym.policies.residual`): the
runs are RealAIGym's simulator step on ``n_envs`` runs at once, each drawn at random from the
robustness benchmark's ranges (seeded by ``seed``), rewarded for staying on the base's trajectory
and then upright, with the torque and the residual's own size as costs. The folder receives
``residual.zip``, ``vecnormalize.pkl``, ``controller.yaml``; the evaluation is the simulation
leaderboard v2 and the robustness leaderboard v2 at ``eval_seeds``.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from pendubot_gym.benchmarks.realaigym import protocol as rp
from pendubot_gym.training import residual as rt

__all__ = ["ResidualSettings", "train_residual"]


@dataclass(frozen=True)
class ResidualSettings:
    """PPO's and the residual's settings (``scale`` N m, ``smooth`` s, ``hold`` control steps of
    2 ms; ``timesteps`` PPO steps of ``hold`` control steps each)."""

    base: str = "models/realaigym_trajopt_tvlqr"
    timesteps: int = 2_000_000
    n_envs: int = 32
    hold: int = 5
    scale: float = 2.0
    smooth: float = 0.02
    seed: int = 0
    n_steps: int = 256
    batch_size: int = 2048
    epochs: int = 5
    lr: float = 3e-4
    gamma: float = 0.99
    log_std_init: float = -1.5
    net: tuple[int, ...] = (64, 64)
    weights: rt.RewardWeights = field(default_factory=rt.RewardWeights)
    eval_seeds: tuple[int, ...] = (0, 1, 2, 3)
    threads: int = 1


def train_residual(settings: ResidualSettings, base: Any, primary: Any, out: str | Path,
                   log: Callable[[str], None] = print) -> dict[str, Any]:
    """Train the residual on ``base`` (the loaded base controller; ``primary``: its
    trajectory-tracking part, whose trajectory the reward follows), save it to ``out`` (an
    existing folder) and evaluate it. ``{"curve": per rollout: episodes, success rate per kind,
    mean return, "train_wall_time_s": s, "evaluation": evaluation.json's content}``."""
    # optional dependencies (the rl extra)
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env import VecNormalize

    out = Path(out)
    torch.set_num_threads(settings.threads)
    t0 = time.perf_counter()
    env = rt.ResidualVecEnv.make(base, primary.x, n_envs=settings.n_envs, hold=settings.hold, scale=settings.scale,
                                 seed=settings.seed, weights=settings.weights, smooth=settings.smooth)
    venv = VecNormalize(env, norm_obs=True, norm_reward=True, clip_obs=10.0, gamma=settings.gamma)
    curve: list[dict[str, Any]] = []

    class Curve(BaseCallback):
        """Per rollout: episodes finished, their success rate per kind and mean return."""

        def __init__(self) -> None:
            super().__init__()
            self.done: list[tuple[str, bool, float]] = []

        def _on_step(self) -> bool:
            for info, d in zip(self.locals["infos"], self.locals["dones"], strict=True):
                if d and info["full"]:  # a row's first episode may be cut short (desynchronising the rows)
                    self.done.append((info["kind"], info["success"], info["episode"]["r"]))
            return True

        def _on_rollout_end(self) -> None:
            if not self.done:
                return
            kinds = sorted({k for k, _, _ in self.done})
            row = {"timesteps": int(self.num_timesteps), "episodes": len(self.done),
                   "success": float(np.mean([s for _, s, _ in self.done])),
                   "return": float(np.mean([r for _, _, r in self.done])),
                   "by_kind": {k: float(np.mean([s for kk, s, _ in self.done if kk == k])) for k in kinds},
                   "wall_s": time.perf_counter() - t0}
            curve.append(row)
            log(f"{row['timesteps']:>9d} steps {row['wall_s']:6.0f} s: success {row['success']:.3f} "
                f"return {row['return']:8.2f} ({row['episodes']} episodes)")
            self.done = []

    model = PPO("MlpPolicy", venv, n_steps=settings.n_steps, batch_size=settings.batch_size,
                n_epochs=settings.epochs, learning_rate=settings.lr, gamma=settings.gamma, gae_lambda=0.95,
                clip_range=0.2, ent_coef=0.0,
                policy_kwargs={"net_arch": list(settings.net), "log_std_init": settings.log_std_init},
                seed=settings.seed, device="cpu", verbose=0)
    model.learn(settings.timesteps, callback=Curve())
    train_s = time.perf_counter() - t0
    model.save(out / "residual.zip")
    venv.save(str(out / "vecnormalize.pkl"))
    cfg = {"type": "residual", "base": str(settings.base), "scale": settings.scale, "hold": settings.hold,
           "smooth": settings.smooth, "n_traj": int(primary.u.size), "residual": "residual.zip",
           "description": "PPO residual (at most scale N m, held for hold steps of 2 ms) on the base controller, "
                          "trained on the robustness benchmark's imperfections"}
    (out / "controller.yaml").write_text(yaml.safe_dump(cfg, sort_keys=False))
    evaluation = rp.evaluate_folder(out, list(settings.eval_seeds),
                                    log=lambda seed, v: log(f"robustness v2 seed {seed}: {v:.4f}"))
    return {"curve": curve, "train_wall_time_s": train_s, "evaluation": evaluation}
