"""A swing-up trajectory tracked by time-varying LQR, then the discrete LQR of the top.

:class:`TrajectoryPolicy` on RealAIGym's plant (its nominal model: :func:`nominal_model`); the
trajectory is optimised for the simulation leaderboard's v2 score by
:mod:`pendubot_gym.training.trajopt`. RealAIGym's iLQR/TVLQR entries have this structure.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from agents.balance import LQRBalancer, balance_error
from agents.model import NominalModel
from agents.policy import Policy, as_batch
from pendubot_gym.dynamics.angles import wrap
from pendubot_gym.dynamics.realaigym_params import LEADERBOARD, RealAIGymParams

__all__ = ["TrajectoryPolicy", "nominal_model"]


def nominal_model(params: RealAIGymParams = LEADERBOARD, torque_limit: float = 6.0,
                  control_dt: float = 0.002) -> NominalModel:
    """The controllers' frictionless nominal model of RealAIGym's plant."""
    return NominalModel(params.theta, torque_limit, control_dt)


class TrajectoryPolicy(Policy):
    """A swing-up trajectory tracked by time-varying LQR, then LQR at the top.

    For the ``k``-th step of an episode (``k < n``): ``u = u*_k - K_k (x - x*_k)`` (angle errors
    wrapped), with ``u* (n,)`` N m, ``x* (n + 1, 4)`` (paper coordinates) and ``K (n, 4)`` from
    :func:`pendubot_gym.training.trajopt.tvlqr`; from step ``n`` on, the discrete LQR of the top
    (``Q``, ``R``, ``control.dlqr`` at 2 ms). Saturated at the torque limit. The trajectory comes
    from :func:`pendubot_gym.training.trajopt.optimize` (``scripts/realaigym_optimize.py``).
    """

    def __init__(self, u: np.ndarray, x: np.ndarray, K: np.ndarray, Q: Sequence[float] = (10.0, 10.0, 1.0, 1.0),
                 R: float = 1.0, model: NominalModel | None = None, R_strong: float | None = None,
                 strong_above: float = np.inf) -> None:
        # Q, R: the top's LQR (the TVLQR gains K come with the trajectory); R_strong: a stiffer LQR
        # for when an angle is more than strong_above rad off upright (recovering from a push)
        self.u = np.asarray(u, dtype=np.float64)
        self.x = np.asarray(x, dtype=np.float64)
        self.K = np.asarray(K, dtype=np.float64)
        n = self.u.size
        if self.u.ndim != 1 or self.x.shape != (n + 1, 4) or self.K.shape != (n, 4):
            raise ValueError(f"trajectory shapes: u (n,), x (n + 1, 4), K (n, 4); got {self.u.shape}, "
                             f"{self.x.shape}, {self.K.shape}")
        for name, arr in (("u", self.u), ("x", self.x), ("K", self.K)):
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"trajectory {name} has non-finite values")
        self.model = model or nominal_model()
        self.Q, self.R = tuple(float(q) for q in Q), float(R)
        self.balancer = LQRBalancer(self.model, Q=self.Q, R=self.R, discrete=True)
        self.R_strong = None if R_strong is None else float(R_strong)
        self.strong_above = float(strong_above)
        self.strong = None if R_strong is None else LQRBalancer(self.model, Q=self.Q, R=self.R_strong, discrete=True)
        self._state: np.ndarray | None = None
        #: per row, the largest wrapped angle error from the trajectory at the last step (rad; 0 after it)
        self.last_deviation: np.ndarray | None = None

    def reset(self) -> None:
        self._state = None
        self.last_deviation = None

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        batch, single = as_batch(obs)
        n = batch.shape[0]
        st = self._state if state is None else np.array(state, dtype=np.float64, copy=True)
        if st is None or st.shape != (n, 1):
            st = np.zeros((n, 1))
        if episode_start is not None:
            st[np.broadcast_to(np.asarray(episode_start, dtype=bool).reshape(-1), (n,))] = 0.0
        x = np.empty((n, 4))
        x[:, 0] = np.arctan2(batch[:, 1], batch[:, 0])
        x[:, 1] = np.arctan2(batch[:, 3], batch[:, 2])
        x[:, 2:] = batch[:, 4:6]
        k = st[:, 0].astype(np.int64)
        on = k < self.u.size
        kk = np.minimum(k, self.u.size - 1)
        e = x - self.x[kk]
        e[:, :2] = wrap(e[:, :2])
        self.last_deviation = np.where(on, np.abs(e[:, :2]).max(axis=1), 0.0)
        track = self.u[kk] - np.einsum("ij,ij->i", self.K[kk], e)
        eb = balance_error(x)
        top = -(eb @ self.balancer.K)
        if self.strong is not None:
            top = np.where(np.abs(eb[:, :2]).max(axis=1) > self.strong_above, -(eb @ self.strong.K), top)
        lim = self.model.torque_limit
        tau = np.clip(np.where(on, track, top), -lim, lim)
        st[:, 0] += 1
        self._state = st
        action = (tau / lim).astype(np.float32)[:, None]
        return (action[0] if single else action), st.copy()

    # -- saving ----------------------------------------------------------------------------------

    def save(self, folder: str | Path, **meta: Any) -> None:
        """``trajectory.npz`` (``u``, ``x``, ``K``) and ``controller.yaml`` in ``folder``."""
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(folder / "trajectory.npz", u=self.u, x=self.x, K=self.K)
        cfg = {"type": "trajectory_tvlqr", "trajectory": "trajectory.npz", "Q": list(self.Q), "R": self.R,
               "R_strong": self.R_strong, "strong_above": None if self.strong is None else self.strong_above,
               "steps": int(self.u.size), "dt": self.model.control_dt, **meta}
        (folder / "controller.yaml").write_text(yaml.safe_dump(cfg, sort_keys=False))

    @classmethod
    def load(cls, folder: str | Path) -> TrajectoryPolicy:
        folder = Path(folder)
        path = folder / "controller.yaml"
        if not path.is_file():
            raise FileNotFoundError(f"no controller.yaml in {folder}")
        cfg = yaml.safe_load(path.read_text())
        if cfg.get("type") != "trajectory_tvlqr":
            raise ValueError(f"{path}: not a trajectory_tvlqr controller (type {cfg.get('type')!r})")
        data = np.load(folder / cfg["trajectory"])
        strong = cfg.get("strong_above")
        return cls(data["u"], data["x"], data["K"], cfg.get("Q", (10.0, 10.0, 1.0, 1.0)), cfg.get("R", 1.0),
                   R_strong=cfg.get("R_strong"), strong_above=np.inf if strong is None else float(strong))
