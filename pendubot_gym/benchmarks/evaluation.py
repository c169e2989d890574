"""A policy over N seeded episodes of any id: success rate, return, swing-up time (``pendubot evaluate``,
and the final evaluation of ``pendubot train``).

Episode ``i`` is reset with seed ``seed + i``; all episodes run in lockstep with one batched
``predict`` per step. Success (the reference controller's definition,
:func:`pendubot_gym.rollout.loop.success_and_time`): the episode runs its full length without
diverging and the true state is in the upright region (the env's ``info["upright"]``, the paper's
switching region) at the end and at every step of the last ``hold`` seconds. Swing-up time: the
first time of the final uninterrupted upright stretch of a successful episode; the median is over
successful episodes. Return: the env's reward summed over the episode.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.wrappers import RecordVideo

from pendubot_gym.policies.spec import load_policy
from pendubot_gym.rollout.batch import BatchedRows, LockstepEnvs
from pendubot_gym.rollout.loop import Rollout, run_batch, run_lockstep, success_and_time

__all__ = ["evaluate", "run_episodes", "run_episodes_batched", "score_batched", "record_video", "load_for_env"]


def load_for_env(spec: Any, env_id: str, env_kwargs: dict[str, Any]) -> Any:
    """``spec`` loaded as a policy for ``env_id`` with ``env_kwargs`` (a policy object is returned as is)."""
    if not isinstance(spec, str):
        return spec
    env = gym.make(env_id, **env_kwargs)
    try:
        return load_policy(spec, env)
    finally:
        env.close()


def run_episodes(policy: Any, env_id: str, seeds: list[int], env_kwargs: dict[str, Any] | None = None
                 ) -> tuple[Rollout, np.ndarray]:
    """Lockstep rollouts of ``len(seeds)`` episodes (:func:`pendubot_gym.rollout.loop.run_lockstep`):
    ``(Rollout, returns (B,))``."""
    rollout = run_lockstep(env_id, policy, seeds, env_kwargs=env_kwargs, record=("returns",))
    return rollout, rollout.returns


def run_episodes_batched(policy: Any, env_id: str, seeds: list[int], env_kwargs: dict[str, Any] | None = None
                         ) -> Rollout:
    """The episodes of :func:`run_episodes` on one batched env (sub-env ``i`` reset with
    ``seeds[i]`` is the single env reset with that seed, bit for bit): one compiled step for
    all rows instead of ``len(seeds)`` Python steps, for evaluations repeated during a
    training. Runs the env's ``max_episode_steps`` (its spec's unless ``env_kwargs`` gives
    one); records the returns."""
    kwargs = dict(env_kwargs or {})
    n_steps = kwargs.get("max_episode_steps") or gym.spec(env_id).max_episode_steps
    if n_steps is None:
        raise ValueError(f"{env_id}: a batched evaluation needs episodes of a bounded length (max_episode_steps)")
    # one step past the horizon: no row is restarted by the autoreset within the episodes scored
    kwargs["max_episode_steps"] = int(n_steps) + 1
    env = gym.make_vec(env_id, num_envs=len(seeds), vectorization_mode="vector_entry_point", parallel=False,
                       **kwargs)
    try:
        env.reset(seed=[int(s) for s in seeds])
        return run_batch(BatchedRows([(env, np.arange(len(seeds)))], obs_dim=6), policy, int(n_steps),
                         ("returns",), seeds)
    finally:
        env.close()


def score_batched(policy: Any, env_id: str, episodes: int = 100, seed: int = 0,
                 env_kwargs: dict[str, Any] | None = None, hold: float = 2.0) -> tuple[float, float]:
    """The share (0..1) of ``episodes`` seeded episodes (seeds ``seed, seed+1, ...``) of
    ``env_id`` that ``policy`` (a policy object) swings up and holds, by the rule of
    :func:`evaluate`, run on one batched env (:func:`run_episodes_batched`), and the mean return."""
    rollout = run_episodes_batched(policy, env_id, [seed + i for i in range(episodes)], env_kwargs)
    success, _ = success_and_time(rollout, hold=hold)
    return float(success.mean()), float(rollout.returns.mean())


def evaluate(spec: Any, env_id: str, episodes: int = 100, seed: int = 0, env_kwargs: dict[str, Any] | None = None,
             hold: float = 2.0, video: str | None = None, video_episodes: int = 1,
             name: str | None = None) -> dict[str, Any]:
    """The report (a JSON-able dict) of ``spec`` (a policy spec or object; ``name`` for the
    report, default the spec) over ``episodes`` seeded episodes of ``env_id``; ``hold`` in s;
    ``video``: a folder for mp4 files of the first ``video_episodes`` episodes (the render extra)."""
    env_kwargs = dict(env_kwargs or {})
    policy = load_for_env(spec, env_id, env_kwargs)
    seeds = [seed + i for i in range(episodes)]
    rollout, returns = run_episodes(policy, env_id, seeds, env_kwargs)
    success, t_up = success_and_time(rollout, hold=hold)
    ok = t_up[success]
    report = {
        "policy": name or (spec if isinstance(spec, str) else type(spec).__name__),
        "env_id": env_id,
        "env_kwargs": env_kwargs,
        "episodes": episodes,
        "seeds": [seeds[0], seeds[-1]],
        "hold_s": hold,
        "success_rate": float(success.mean()),
        "successes": int(success.sum()),
        "mean_return": float(returns.mean()),
        "std_return": float(returns.std()),
        "median_swing_up_time_s": float(np.median(ok)) if ok.size else None,
        "mean_swing_up_time_s": float(np.mean(ok)) if ok.size else None,
        "diverged": int(rollout.diverged.sum()),
        "mean_length": float(rollout.length.mean()),
        "failed_seeds": [s for s, good in zip(seeds, success, strict=True) if not good][:20],
    }
    if video:
        report["video"] = record_video(policy, env_id, seeds[:video_episodes], env_kwargs, video)
    return report


def record_video(policy: Any, env_id: str, seeds: list[int], env_kwargs: dict[str, Any], folder: str) -> str:
    """Render ``seeds``' episodes to mp4 files in ``folder`` (needs moviepy and pygame)."""
    env = RecordVideo(gym.make(env_id, render_mode="rgb_array", **env_kwargs), folder,
                      episode_trigger=lambda _: True, name_prefix=env_id.split("/")[-1], disable_logger=True)
    try:
        n_steps = env.spec.max_episode_steps if env.spec is not None else None
        if n_steps is None:
            raise ValueError(f"{env_id}: a video needs episodes of a bounded length (max_episode_steps)")
        for s in seeds:  # one episode after the other on the recording env, each to its end
            run_batch(LockstepEnvs(lambda: env, [s], [None]), policy, int(n_steps))
    finally:
        env.close()
    return folder
