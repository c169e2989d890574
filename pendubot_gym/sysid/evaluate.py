"""How well a model predicts recordings: rollout angle error against the horizon, torque residuals.

* :func:`rollout_errors`: windows of every recording, started from the filtered state at their
  first sample, replayed (:mod:`pendubot_gym.sysid.replay`) with the recorded torques; the error
  at horizon ``h`` is the wrapped angle difference between the replay and the recorded angle at
  the sample nearest ``t0 + h``, and its RMS is over all windows and both joints. A window that
  diverges counts ``pi`` (the largest wrapped error) from then on.
* :func:`torque_residuals`: the recorded (filtered, delayed) torque minus the model's inverse
  dynamics (:func:`pendubot_gym.dynamics.kernel.inverse_dynamics_batch`) at the filtered states, RMS per
  joint (N m).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from pendubot_gym.dynamics import kernel
from pendubot_gym.dynamics.angles import wrap
from pendubot_gym.dynamics.model_file import ModelFile
from pendubot_gym.sysid.derivatives import Smoothed
from pendubot_gym.sysid.replay import Windows, replay_windows, window_starts

__all__ = ["HORIZONS", "RolloutErrors", "rollout_errors", "torque_residuals"]

#: Horizons (s) of the rollout error reported.
HORIZONS: tuple[float, ...] = (0.1, 0.25, 0.5, 1.0)


@dataclass(frozen=True)
class RolloutErrors:
    """``rms[h]`` (rad, both joints pooled) and ``rms_joint[h]`` ``(2,)`` at each horizon ``h``
    (s); ``n_windows``; ``diverged`` windows; ``curve`` ``(K,)`` the RMS at every sample of the
    windows (pooled), ``curve_t`` its times (s)."""

    rms: dict[float, float]
    rms_joint: dict[float, np.ndarray]
    n_windows: int
    diverged: int
    curve_t: np.ndarray
    curve: np.ndarray


def _windows(smoothed: Sequence[Smoothed], horizon: float, stride: float, margin: float) -> Windows:
    return window_starts([s.rec for s in smoothed], duration=horizon, stride=stride, margin=margin)


def window_errors(model: ModelFile, smoothed: Sequence[Smoothed], torque: str, horizon: float, stride: float,
                  margin: float = 0.05, delay: float | None = None, sim_dt: float = 1e-3) -> tuple[Windows, np.ndarray]:
    """Wrapped angle errors ``(W, K, 2)`` of ``model`` replaying windows of ``horizon`` s every
    ``stride`` s (``pi`` after a divergence); ``delay`` defaults to the model's replay delay."""
    recs = [s.rec for s in smoothed]
    windows = _windows(smoothed, horizon, stride, margin)
    x0 = np.array([smoothed[r].state_at([recs[r].t[s]])[0] for r, s in zip(windows.rec, windows.start, strict=True)])
    d = model.replay_delay if delay is None else delay
    sim = replay_windows(model.model_vector(), recs, windows, x0, torque=torque, delay=d, sim_dt=sim_dt)
    meas = np.stack([recs[r].q[s:s + windows.length] for r, s in zip(windows.rec, windows.start, strict=True)])
    err = np.abs(wrap(sim.states[:, :, :2] - meas))
    err[~np.isfinite(err)] = np.pi
    return windows, err


def rollout_errors(model: ModelFile, smoothed: Sequence[Smoothed], torque: str = "commanded",
                   horizons: Sequence[float] = HORIZONS, stride: float = 0.1, margin: float = 0.05,
                   delay: float | None = None) -> RolloutErrors:
    """See the module docstring; windows every ``stride`` s, each as long as the largest horizon."""
    h_max = max(horizons)
    windows, err = window_errors(model, smoothed, torque, h_max, stride, margin, delay)
    dt = float(np.median(np.concatenate([np.diff(s.rec.t) for s in smoothed])))
    rms, rms_joint = {}, {}
    for h in horizons:
        k = min(int(round(h / dt)), windows.length - 1)
        e = err[:, k]
        rms[float(h)] = float(np.sqrt(np.mean(e**2)))
        rms_joint[float(h)] = np.sqrt(np.mean(e**2, axis=0))
    curve = np.sqrt(np.mean(err**2, axis=(0, 2)))
    diverged = int(np.sum(np.any(err[:, -1] >= np.pi - 1e-12, axis=1)))
    return RolloutErrors(rms, rms_joint, len(windows), diverged, dt * np.arange(windows.length), curve)


def torque_residuals(model: ModelFile, smoothed: Sequence[Smoothed], torque: str = "commanded",
                     edge: float = 0.05, delay: float | None = None) -> np.ndarray:
    """RMS per joint ``(2,)`` (N m) of recorded minus predicted torque over the recordings (the
    first and last ``edge`` seconds of each left out: the filter's edge)."""
    p = model.model_vector()
    d = model.replay_delay if delay is None else delay
    sq, n = np.zeros(2), 0
    for s in smoothed:
        keep = (s.t >= s.t[0] + edge) & (s.t <= s.t[-1] - edge)
        x = np.column_stack([s.q, s.dq])[keep]
        pred = kernel.inverse_dynamics_batch(x, s.ddq[keep], p)
        sq += np.sum((s.torque(torque, d)[keep] - pred) ** 2, axis=0)
        n += int(keep.sum())
    return np.sqrt(sq / n)
