"""A learned residual on top of a controller: ``tau = clip(tau_base + scale * r, -6, 6)``.

:class:`ResidualPolicy`: ``tau_base`` the base controller's torque (e.g. ``models/realaigym_trajopt_tvlqr``)
and ``r`` in ``[-1, 1]`` a small network's output, recomputed every ``hold`` control steps and held in
between, from :func:`features` of the measured state, the episode's phase and ``tau_base``. It is
trained by :mod:`pendubot_gym.training.residual` on RealAIGym's robustness benchmark's imperfections.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from agents.policy import Policy, as_batch, as_policy
from pendubot_gym.dynamics.realaigym_params import DT

__all__ = ["N_FEATURES", "ResidualPolicy", "features", "smoothing"]

N_FEATURES = 10
_TAU_MAX = 6.0



def features(obs: np.ndarray, k: np.ndarray, n_traj: int, tau_base: np.ndarray, r_now: np.ndarray) -> np.ndarray:
    """The residual's input ``(B, 10)`` float32: the observation ``(cos qa, sin qa, cos qu, sin qu)``,
    the measured speeds / 10 (rad/s), the phase ``min(k / n_traj, 2)`` and ``1[k < n_traj]`` (``k``
    the control step of the episode, ``n_traj`` the base trajectory's steps), ``tau_base / 6`` and
    the residual applied now (units of the scale)."""
    obs = np.asarray(obs, dtype=np.float64)
    out = np.empty((obs.shape[0], N_FEATURES), dtype=np.float32)
    out[:, :4] = obs[:, :4]
    out[:, 4:6] = obs[:, 4:6] / 10.0
    out[:, 6] = np.minimum(k / float(n_traj), 2.0)
    out[:, 7] = k < n_traj
    out[:, 8] = np.asarray(tau_base, dtype=np.float64).reshape(-1) / _TAU_MAX
    out[:, 9] = np.asarray(r_now, dtype=np.float64).reshape(-1)
    return out


def smoothing(tau: float) -> float:
    """The first-order filter's gain per control step for time constant ``tau`` s (0: none, 1)."""
    if not (math.isfinite(tau) and tau >= 0):
        raise ValueError(f"smooth must be a finite time constant >= 0 (s), got {tau!r}")
    return 1.0 if tau == 0 else 1.0 - math.exp(-DT / tau)


class ResidualPolicy(Policy):
    """``base`` plus ``scale`` N m times ``residual``'s output (see the module docstring).

    ``residual``: anything with SB3's ``predict`` on :func:`features` (an
    :class:`pendubot_gym.policies.sb3.SB3ModelPolicy`, or ``None`` for the base alone); ``n_traj``: the
    base trajectory's length in control steps (phase feature); ``hold``: control steps per
    residual; ``smooth``: the applied residual follows the network's through a first-order
    filter of this time constant (s; 0: held as is). Per-row state: the step counter, the
    network's last residual and the applied one."""

    def __init__(self, base: Any, residual: Any, scale: float, hold: int, n_traj: int, smooth: float = 0.0) -> None:
        if not (math.isfinite(scale) and scale >= 0):
            raise ValueError(f"scale must be a finite number >= 0 (N m), got {scale!r}")
        if int(hold) < 1 or int(n_traj) < 1:
            raise ValueError(f"hold and n_traj must be >= 1, got {hold}, {n_traj}")
        self.base = as_policy(base)
        self.residual = residual
        self.scale, self.hold, self.n_traj = float(scale), int(hold), int(n_traj)
        self.smooth, self.alpha = float(smooth), smoothing(smooth)
        self._k: np.ndarray | None = None
        self._r: np.ndarray | None = None
        self._r_now: np.ndarray | None = None

    def reset(self) -> None:
        self.base.reset()
        self._k = self._r = self._r_now = None

    def residual_of(self, feats: np.ndarray) -> np.ndarray:
        """The residual ``(B,)`` in ``[-1, 1]`` for :func:`features` ``(B, 9)``."""
        if self.residual is None:
            return np.zeros(feats.shape[0])
        r, _ = self.residual.predict(feats, deterministic=True)
        return np.clip(np.asarray(r, dtype=np.float64).reshape(feats.shape[0]), -1.0, 1.0)

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        batch, single = as_batch(obs)
        n = batch.shape[0]
        if self._k is None or self._k.shape != (n,):
            self._k, self._r, self._r_now = np.zeros(n, dtype=np.int64), np.zeros(n), np.zeros(n)
        if episode_start is not None:
            start = np.broadcast_to(np.asarray(episode_start, dtype=bool).reshape(-1), (n,))
            self._k[start] = 0
            self._r[start] = self._r_now[start] = 0.0
        a_base, _ = self.base.predict(batch, episode_start=episode_start, deterministic=True)
        tau_base = np.asarray(a_base, dtype=np.float64).reshape(n) * _TAU_MAX
        due = self._k % self.hold == 0
        if due.any():
            self._r[due] = self.residual_of(features(batch[due], self._k[due], self.n_traj, tau_base[due],
                                                     self._r_now[due]))
        self._r_now = self._r_now + self.alpha * (self._r - self._r_now)
        tau = np.clip(tau_base + self.scale * self._r_now, -_TAU_MAX, _TAU_MAX)
        self._k += 1
        action = (tau / _TAU_MAX).astype(np.float32)[:, None]
        return (action[0] if single else action), None
