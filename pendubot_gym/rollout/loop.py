"""Lockstep rollouts: ``B`` single envs from ``gym.make`` stepped together, one batched ``predict``.

The policy sees an ``(B, obs_dim)`` batch per step (one controller state per row), the envs step
one by one, so each episode is exactly a single env's (the comparison protocol uses the batched
env instead). Episodes that end early (divergence, or a fall with ``terminate_on_fall``)
stop stepping and are scored as they are.

Success: the true state is in the upright region (the env's ``info["upright"]``, the
switching region of section V-B) at the end and at every step of the last ``hold`` seconds.
Time to balance: the start of the final uninterrupted upright stretch of a successful episode.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

from agents.policy import Policy, as_policy
from pendubot_gym.dynamics.friction import friction_torque
from pendubot_gym.rollout.metrics import time_to_stay

__all__ = ["Rollout", "run_lockstep", "success_and_time", "true_omega_a"]


@dataclass
class Rollout:
    """What happened in ``B`` episodes of ``T`` steps (rows past an episode's end repeat its last step)."""

    dt: float
    seeds: list[int]
    upright: np.ndarray  # (B, T) bool
    length: np.ndarray  # (B,) steps actually taken
    diverged: np.ndarray  # (B,) bool
    friction: np.ndarray  # (B, 2, 6) true friction of each episode
    states: np.ndarray | None = None  # (B, T, 4) true state after each step
    torque: np.ndarray | None = None  # (B, T) applied torque (N m)
    external: np.ndarray | None = None  # (B, T, 2) external torques (N m)
    policy_state: np.ndarray | None = None  # (B, T, S) the policy's state after each predict
    theta: np.ndarray | None = None  # (B, 5) true lumped parameters
    final_policy_state: np.ndarray | None = None  # (B, S) the policy's state after its last predict
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def times(self) -> np.ndarray:
        """Time (s) after each step."""
        return self.dt * np.arange(1, self.upright.shape[1] + 1)


def success_and_time(rollout: Rollout, hold: float = 2.0) -> tuple[np.ndarray, np.ndarray]:
    """Per episode: success (upright for the final ``hold`` s and at the end, full length, no
    divergence) and the time to balance (s; NaN for failures)."""
    b, t = rollout.upright.shape
    k = max(1, int(round(hold / rollout.dt)))
    full = (rollout.length == t) & ~rollout.diverged
    success = full & rollout.upright[:, t - k:].all(axis=1)
    # the time at the start of the step that begins the final upright stretch
    stay = time_to_stay(rollout.dt * np.arange(t), rollout.upright)
    return success, np.where(success, stay, np.nan)


def true_omega_a(states: np.ndarray, friction: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """The true disturbance on the actuated channel, ``Omega_a = -Ga fa(dqa)`` (friction on the
    actuated joint only; rad/s^2), from the env's ``info`` (state, friction, params)."""
    th1, th2, th3 = theta[..., 0], theta[..., 1], theta[..., 2]
    xi = th1 * th2 - th3**2 * np.cos(states[..., 1]) ** 2
    return -(th2 / xi) * friction_torque(states[..., 2], friction[0])


def run_lockstep(
    make_env: Callable[[], gym.Env] | str,
    policy: Policy | Any,
    seeds: Sequence[int],
    n_steps: int | None = None,
    options: Mapping[str, Any] | Sequence[Mapping[str, Any] | None] | None = None,
    env_kwargs: Mapping[str, Any] | None = None,
    record: bool = False,
) -> Rollout:
    """Run one episode per seed, all envs in lockstep, with one batched ``predict`` per step.

    ``make_env`` is an env id (made with ``gym.make(id, **env_kwargs)``) or a factory. ``n_steps``
    defaults to the env's ``max_episode_steps``. ``options`` is one reset-options mapping for all
    episodes or one per episode. ``record`` keeps the states, torques and policy states.
    """
    policy = as_policy(policy)
    if isinstance(make_env, str):
        env_id, kwargs = make_env, dict(env_kwargs or {})

        def factory() -> gym.Env:
            return gym.make(env_id, **kwargs)
    else:
        factory = make_env
    seeds = [int(s) for s in seeds]
    b = len(seeds)
    if options is None or isinstance(options, Mapping):
        per_episode = [options] * b
    else:
        per_episode = list(options)
        if len(per_episode) != b:
            raise ValueError(f"options: got {len(per_episode)} mappings for {b} seeds")
    envs = [factory() for _ in range(b)]
    try:
        if n_steps is None:
            n_steps = envs[0].spec.max_episode_steps if envs[0].spec is not None else None
            if n_steps is None:
                raise ValueError("n_steps is required for an env without max_episode_steps")
        dt = float(envs[0].unwrapped.config.control_dt)
        obs_list, friction, theta = [], np.empty((b, 2, 6)), np.empty((b, 5))
        for i, env in enumerate(envs):
            obs, info = env.reset(seed=seeds[i], options=per_episode[i])
            obs_list.append(obs)
            friction[i] = info["friction"]
            theta[i] = info["params"].theta
        obs = np.stack(obs_list).astype(np.float64)
        upright = np.zeros((b, n_steps), dtype=bool)
        length = np.zeros(b, dtype=int)
        diverged = np.zeros(b, dtype=bool)
        active = np.ones(b, dtype=bool)
        states = np.zeros((b, n_steps, 4)) if record else None
        torque = np.zeros((b, n_steps)) if record else None
        external = np.zeros((b, n_steps, 2)) if record else None
        pstates = None
        final_state = None
        policy.reset()
        state = None
        episode_start = np.ones(b, dtype=bool)
        for k in range(n_steps):
            actions, state = policy.predict(obs, state=state, episode_start=episode_start, deterministic=True)
            episode_start = np.zeros(b, dtype=bool)
            actions = np.asarray(actions, dtype=np.float32).reshape(b, -1)
            if isinstance(state, np.ndarray) and state.ndim == 2 and state.shape[0] == b:
                final_state = np.where(active[:, None], state, final_state) if final_state is not None else state
                if record:
                    if pstates is None:
                        pstates = np.zeros((b, n_steps, state.shape[1]))
                    pstates[:, k] = state
            for i in np.flatnonzero(active):
                o, _, terminated, truncated, info = envs[i].step(actions[i])
                obs[i] = o
                upright[i, k] = info["upright"]
                length[i] = k + 1
                if record:
                    states[i, k] = info["state"]
                    torque[i, k] = info["torque"]
                    external[i, k] = info["external_torque"]
                if info["diverged"]:
                    diverged[i] = True
                if terminated or (truncated and k + 1 < n_steps):
                    active[i] = False
            if record:
                done = ~active
                if np.any(done) and k + 1 < n_steps:
                    # Keep the arrays readable: ended rows repeat their last values.
                    for arr in (states, torque, external):
                        arr[done, k + 1] = arr[done, k]
            if not active.any():
                break
    finally:
        for env in envs:
            env.close()
    return Rollout(dt, seeds, upright, length, diverged, friction, states, torque, external, pstates, theta,
                   final_state)
