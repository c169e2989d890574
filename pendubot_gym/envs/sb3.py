"""Stable-Baselines3 on the batched env: an SB3 ``VecEnv`` over :class:`PendubotVectorEnv`.

SB3 does not take Gymnasium vector envs; :class:`PendubotSB3VecEnv` presents the batched env as
an SB3 :class:`~stable_baselines3.common.vec_env.VecEnv`, with SB3's conventions:

* same-step autoreset: a finished sub-env is reset within the step that ends its episode; the
  returned observation is the new episode's first, the last one is in
  ``infos[i]["terminal_observation"]``, and ``infos[i]["TimeLimit.truncated"]`` is true when
  the episode was cut by the time limit and not terminated;
* ``seed()`` and ``set_options()`` take effect at the next ``reset()``: sub-env ``i`` is reset
  with ``seed + i``, as in SB3's ``make_vec_env``, so the two give the same episodes;
* rewards as float32, dones as bool, one info dict per sub-env (empty except at episode ends,
  where the final step's info values are added, unless ``info_keys`` asks for more). Reward
  weights with which a step's reward, or an episode's return (``VecMonitor`` sums the float32
  rewards), could overflow float32 are refused at construction, naming the weight
  (:data:`FLOAT32_REWARD_MAX`): no reward SB3 sees is ever infinite or NaN.

:func:`make_sb3_vec_env` builds it in one call (wrapped in ``VecMonitor`` by default, like
``make_vec_env``'s ``Monitor``); ``VecNormalize`` goes on top as usual::

    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize
    from pendubot_gym.envs.sb3 import make_sb3_vec_env

    env = VecNormalize(make_sb3_vec_env("pendubot_gym/PendubotSwingUp-v0", n_envs=64, seed=0))
    PPO("MlpPolicy", env).learn(100_000)
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import VecEnv, VecMonitor
from stable_baselines3.common.vec_env.base_vec_env import VecEnvIndices, VecEnvStepReturn

from pendubot_gym.envs.settings import check_reward_bound
from pendubot_gym.envs.task import REWARD_INFO_KEYS
from pendubot_gym.envs.vector_env import PendubotVectorEnv

__all__ = ["PendubotSB3VecEnv", "make_sb3_vec_env", "STEP_INFO_KEYS", "FLOAT32_REWARD_MAX", "MAX_N_ENVS"]

#: Most sub-envs :func:`make_sb3_vec_env` builds (each keeps a few kB of state; SB3's rollout
#: buffers hold ``n_steps x n_envs`` rows on top).
MAX_N_ENVS = 1_000_000

#: Largest float32 a reward or an episode's return may reach here: SB3 keeps rewards (and
#: ``VecMonitor`` the returns) as float32; 1e-3 of float32's largest value leaves room for
#: ``VecNormalize``'s running sums.
FLOAT32_REWARD_MAX = float(np.finfo(np.float32).max) * 1e-3

#: The batched env's info keys present at every step, which ``info_keys`` may ask for.
STEP_INFO_KEYS = ("state", "time", "upright", "diverged", "torque", "external_torque", *REWARD_INFO_KEYS)


class PendubotSB3VecEnv(VecEnv):
    """An SB3 ``VecEnv`` stepping a :class:`PendubotVectorEnv` (see the module docstring).

    Args:
        venv: the batched env (``gym.make_vec(id, num_envs=N)`` of a pendubot id, unwrapped).
        info_keys: keys of the batched env's step infos (``"upright"``, ``"state"``, ...) to copy
            into every sub-env's info dict every step; by default only episode ends carry them.

    ``get_attr``, ``set_attr`` and ``env_method`` act on the batched env once: ``get_attr``
    returns its attribute for each index asked for, ``env_method`` calls the method once and
    returns the result for each index.
    """

    def __init__(self, venv: PendubotVectorEnv, info_keys: Sequence[str] = ()) -> None:
        if not isinstance(venv, PendubotVectorEnv):
            raise TypeError(
                f"PendubotSB3VecEnv takes a PendubotVectorEnv (gym.make_vec of a pendubot id), got {type(venv)!r}"
            )
        if isinstance(info_keys, (str, bytes)) or not isinstance(info_keys, Sequence) or any(
                not isinstance(k, str) or k not in STEP_INFO_KEYS for k in info_keys):
            raise ValueError(f"info_keys must be a sequence of {list(STEP_INFO_KEYS)}, got {info_keys!r}")
        # the return of an episode of at most 1e9 steps (a longer one would run for days)
        steps = min(venv.max_episode_steps or 1, 10**9)
        check_reward_bound(venv.config.reward.weights, venv.config.plant.max_velocity, FLOAT32_REWARD_MAX / steps,
                           f" (float32 rewards: {FLOAT32_REWARD_MAX:.3g} over an episode of {steps} steps)")
        self.venv = venv
        self.info_keys = tuple(info_keys)
        self._actions: np.ndarray | None = None
        super().__init__(venv.num_envs, venv.single_observation_space, venv.single_action_space)

    # -- SB3 VecEnv API ----------------------------------------------------------------------------

    def reset(self) -> np.ndarray:
        n = self.num_envs
        options = [opts or None for opts in self._options]
        self.venv.reset_subenvs(np.arange(n), list(self._seeds), options)
        self._reset_seeds()
        self._reset_options()
        self.reset_infos = [{} for _ in range(n)]
        return self.venv.observations

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self) -> VecEnvStepReturn:
        if self._actions is None:
            raise RuntimeError("step_wait() without step_async()")
        actions, self._actions = self._actions, None
        obs, reward, terminated, truncated, info = self.venv.step(actions)
        dones = terminated | truncated
        n = self.num_envs
        infos: list[dict[str, Any]] = [{} for _ in range(n)]
        for key in self.info_keys:
            values = info[key]
            for i in range(n):
                infos[i][key] = _item(values[i])
        if dones.any():
            rows = np.flatnonzero(dones)
            for i in rows.tolist():
                final = infos[i]
                for key, values in info.items():
                    if not key.startswith("_") and info.get(f"_{key}", dones)[i]:
                        final[key] = _item(values[i])
                final["terminal_observation"] = obs[i].copy()
                final["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
                self.reset_infos[i] = {}
            self.venv.reset_subenvs(rows)
            obs[rows] = self.venv.observations[rows]
        return obs, reward.astype(np.float32), dones, infos

    def close(self) -> None:
        self.venv.close()

    def get_images(self) -> Sequence[np.ndarray | None]:
        if self.venv.render_mode != "rgb_array":
            return [None] * self.num_envs
        return list(self.venv.render())

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        value = getattr(self.venv, attr_name)
        return [value for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        setattr(self.venv, attr_name, value)

    def env_method(self, method_name: str, *method_args, indices: VecEnvIndices = None, **method_kwargs) -> list[Any]:
        result = getattr(self.venv, method_name)(*method_args, **method_kwargs)
        return [result for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]


def _item(value: Any) -> Any:
    """One sub-env's entry of a batched info value, detached from the batch array."""
    if isinstance(value, np.ndarray):
        return value.copy()
    if isinstance(value, np.generic):
        return value.item()
    return value


def make_sb3_vec_env(
    env_id: str,
    n_envs: int = 1,
    seed: int | None = None,
    monitor: bool = True,
    monitor_kwargs: dict[str, Any] | None = None,
    info_keys: Sequence[str] = (),
    **kwargs: Any,
) -> VecEnv:
    """The batched env of ``env_id`` with ``n_envs`` sub-envs as an SB3 ``VecEnv``.

    ``kwargs`` go to the env (as to ``gym.make``; ``max_episode_steps`` too). With ``seed``,
    sub-env ``i`` is reset with ``seed + i`` at the first ``reset()`` and the action space is
    seeded with ``seed``, as SB3's ``make_vec_env`` does. ``monitor`` wraps the result in
    ``VecMonitor`` (episode returns and lengths in ``infos[i]["episode"]``; ``monitor_kwargs``
    are its arguments). ``ValueError`` naming the field for ``n_envs`` outside
    ``[1, MAX_N_ENVS]``, a ``seed`` that is not an integer >= 0, reward weights whose float32
    rewards could overflow, and every argument the batched env refuses.
    """
    if isinstance(n_envs, bool) or not isinstance(n_envs, (int, np.integer)) or not 1 <= n_envs <= MAX_N_ENVS:
        raise ValueError(f"n_envs must be an integer in [1, {MAX_N_ENVS}], got {n_envs!r}")
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0):
        raise ValueError(f"seed must be None or an integer >= 0, got {seed!r}")
    venv = gym.make_vec(env_id, num_envs=n_envs, vectorization_mode="vector_entry_point", **kwargs)
    if not isinstance(venv, PendubotVectorEnv):
        raise ValueError(f"{env_id!r} does not build a PendubotVectorEnv (got {type(venv).__name__})")
    vec_env: VecEnv = PendubotSB3VecEnv(venv, info_keys=info_keys)
    if seed is not None:
        vec_env.seed(int(seed))
        vec_env.action_space.seed(int(seed))
    if monitor:
        vec_env = VecMonitor(vec_env, **(monitor_kwargs or {}))
    return vec_env
