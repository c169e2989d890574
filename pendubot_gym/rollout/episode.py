"""One episode of a policy on a single env, traced step by step (``pendubot rollout``): times,
states, torques, the upright flag, a few rendered frames and how it ended."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pendubot_gym.rollout.batch import LockstepEnvs
from pendubot_gym.rollout.loop import run_batch

__all__ = ["EpisodeTrace", "trace_episode"]


@dataclass
class EpisodeTrace:
    """What one episode did, per control step ``k``: ``times`` (T,) s, ``states`` (T, 4) the true
    state ``(qa, qu, dqa, dqu)`` after the step (``qa`` from the horizontal, ``qu`` relative to
    link 1; rad, rad/s), ``torques`` (T,) N m, ``upright`` (T,) the env's ``info["upright"]``;
    ``frames``: rendered RGB arrays at the steps ``frame_steps``; ``end``: ``time``, ``diverged``,
    ``terminated`` or ``truncated``; ``model``: the episode's model vector
    (:func:`pendubot_gym.dynamics.kernel.model_vector`)."""

    dt: float
    times: np.ndarray
    states: np.ndarray
    torques: np.ndarray
    upright: np.ndarray
    total_reward: float
    end: str
    model: np.ndarray
    frames: list[np.ndarray] = field(default_factory=list)
    frame_steps: list[int] = field(default_factory=list)

    @property
    def height(self) -> np.ndarray:
        """(T,) the tip's height over the arm's length ``l1 + l2`` (1: upright, -1: hanging)."""
        l1, l2 = self.model[3], self.model[4]
        return (l1 * np.sin(self.states[:, 0]) + l2 * np.sin(self.states[:, 0] + self.states[:, 1])) / (l1 + l2)


def trace_episode(env: Any, policy: Any, seed: int, seconds: float, frames: int = 0) -> EpisodeTrace:
    """Run ``policy`` on ``env`` (a ``gym.make`` env; with ``render_mode="rgb_array"`` for
    ``frames`` > 0) from ``reset(seed=seed)`` for ``seconds`` s or until the episode ends, through
    the one rollout loop (:func:`pendubot_gym.rollout.loop.run_batch`), rendering ``frames``
    frames spread evenly over the run. ``env`` is closed at the end."""
    dt = float(env.unwrapped.config.control_dt)
    n_steps = max(1, int(round(seconds / dt)))
    keep = set(np.linspace(0, n_steps - 1, frames).round().astype(int).tolist()) if frames else set()
    shots, shot_steps = [], []

    def on_step(k: int) -> None:
        if k in keep:
            shots.append(env.render())
            shot_steps.append(k)

    batch = LockstepEnvs(lambda: env, [seed], [None])
    try:
        r = run_batch(batch, policy, n_steps, ("state", "time", "torque", "returns"), [seed], on_step=on_step)
        p = env.unwrapped.episode.p.copy()  # the model in force: rotors and Coulomb form included
    finally:
        batch.close()
    steps = int(r.length[0])
    end = "time"
    if r.terminated[0] or r.truncated[0]:
        end = "diverged" if r.diverged[0] else ("terminated" if r.terminated[0] else "truncated")
    return EpisodeTrace(dt, r.extra["time"][0, :steps], r.states[0, :steps], r.torque[0, :steps],
                        r.upright[0, :steps], float(r.returns[0]), end, p,
                        shots, shot_steps)
