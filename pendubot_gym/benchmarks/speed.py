"""Steps per second of the pendubot envs, single and batched, next to Gymnasium's Acrobot-v1
(``pendubot benchmark env``).

Each figure is the best of ``repeats`` timed runs with actions drawn in advance:

* :func:`steps_per_second`: an env id stepped through ``gym.make`` (all of Gymnasium's default
  wrappers), resetting when an episode ends;
* :func:`vector_steps_per_second`: ``gym.vector.SyncVectorEnv`` of the single env (``mode="sync"``,
  the baseline for batching) or the batched env (``gym.make_vec``, :class:`PendubotVectorEnv`),
  in env-steps per second summed over sub-envs;
* :func:`bare_kernel_substep_seconds` and :func:`bare_batch_substep_seconds`: the bare compiled RK4
  loop over the same kernel, the limit (one Python call of ``kernel.integrate`` per control step,
  the single env's case; ``integrate_batch`` / ``integrate_batch_parallel`` over many rows, the
  batched env's case).

All pendubot figures use 10 ms control steps of ten 1 ms RK4 substeps with the shoulder friction on.
"""

from __future__ import annotations

import time

import gymnasium as gym
import numpy as np

from pendubot_gym.dynamics import kernel

__all__ = ["SWING_UP", "SUBSTEPS", "steps_per_second", "vector_steps_per_second", "bare_kernel_substep_seconds",
           "bare_batch_substep_seconds"]

SWING_UP = "pendubot_gym/PendubotSwingUp-v0"
SUBSTEPS = 10  # 10 ms / 1 ms


def steps_per_second(env_id: str, n_steps: int, seed: int = 0, repeats: int = 3) -> float:
    """Best of ``repeats`` timed runs of ``n_steps`` steps through ``gym.make``."""
    env = gym.make(env_id)
    env.action_space.seed(seed)
    actions = [env.action_space.sample() for _ in range(n_steps)]
    best = 0.0
    for r in range(repeats + 1):  # the first run warms up (numba, caches)
        env.reset(seed=seed + r)
        t0 = time.perf_counter()
        for a in actions:
            _, _, terminated, truncated, _ = env.step(a)
            if terminated or truncated:
                env.reset()
        rate = n_steps / (time.perf_counter() - t0)
        if r > 0:
            best = max(best, rate)
    env.close()
    return best


def vector_steps_per_second(
    env_id: str, num_envs: int, n_steps: int, mode: str = "vector_entry_point", seed: int = 0, repeats: int = 3
) -> tuple[float, object]:
    """Best of ``repeats`` runs of ``n_steps`` batched steps; env-steps per second summed over sub-envs."""
    env = gym.make_vec(env_id, num_envs=num_envs, vectorization_mode=mode)
    rng = np.random.default_rng(seed)
    # One more step than the episode: the last one is the autoreset of every sub-env.
    actions = rng.uniform(-1.0, 1.0, (n_steps + 1, num_envs, 1)).astype(np.float32)
    env.reset(seed=seed)
    for a in actions[: max(1, n_steps // 10)]:  # warm up (numba, thread pool, the parallel probe)
        env.step(a)
    best = 0.0
    for _ in range(repeats):
        env.reset(seed=seed)
        t0 = time.perf_counter()
        for a in actions:
            env.step(a)
        best = max(best, actions.shape[0] * num_envs / (time.perf_counter() - t0))
    parallel = getattr(env.unwrapped, "parallel", None)
    env.close()
    return best, parallel


def bare_kernel_substep_seconds(n_control_steps: int, h: float = 1e-3) -> float:
    """Seconds per RK4 substep of a Python loop calling ``kernel.integrate`` once per control step."""
    env = gym.make(SWING_UP).unwrapped
    env.reset(seed=0)
    p = env.episode.p.copy()
    x = env.episode.state.copy()
    kernel.integrate(x, 0.0, 0.0, p, h, SUBSTEPS, 1e9)
    best = np.inf
    for _ in range(3):
        x[:] = env.episode.state
        t0 = time.perf_counter()
        for k in range(n_control_steps):
            kernel.integrate(x, 0.5 if k % 2 else -0.5, 0.0, p, h, SUBSTEPS, 1e9)
        best = min(best, (time.perf_counter() - t0) / (n_control_steps * SUBSTEPS))
    return best


def bare_batch_substep_seconds(num_envs: int, n_control_steps: int, parallel: bool, repeats: int = 3) -> float:
    """Wall seconds per row-substep of ``integrate_batch[_parallel]`` over ``num_envs`` rows.

    The same protocol as the batched env's rows: the sub-envs' first states after
    ``reset(seed=0)``, the same random actions (times the 5 N m torque limit) and the same number
    of control steps, so the states (and the cost of ``tanh``, which depends on the speeds) are
    those the env sees; only the env's work around the kernel is missing.
    """
    env = gym.make_vec(SWING_UP, num_envs=num_envs).unwrapped
    env.reset(seed=0)
    x0, p = env.state, env.model_vectors
    hs = np.full(num_envs, 1e-3)
    ns = env.n_substeps
    uu = np.zeros(num_envs)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1.0, 1.0, (n_control_steps, num_envs, 1)).astype(np.float32)
    torques = env.config.torque_limit * actions[..., 0].astype(np.float64)
    status = np.zeros(num_envs, dtype=np.int64)
    fn = kernel.integrate_batch_parallel if parallel else kernel.integrate_batch
    x = x0.copy()
    fn(x, torques[0], uu, p, hs, ns, 1e9, status)
    best = np.inf
    for _ in range(repeats):
        x[:] = x0
        t0 = time.perf_counter()
        for ua in torques:
            fn(x, ua, uu, p, hs, ns, 1e9, status)
        best = min(best, (time.perf_counter() - t0) / (n_control_steps * num_envs * SUBSTEPS))
    return best
