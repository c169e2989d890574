"""The batches the rollout loop steps: ``B`` episodes behind one ``step(actions)``.

A batch (:class:`Batch`) holds ``B`` rows, each one episode, and steps them all with one
``(B, ...)`` array of actions. What it returns after a step is the Gymnasium vector convention
without the masks: ``obs (B, D)``, ``reward (B,)``, ``terminated (B,)``, ``truncated (B,)`` and
an ``info`` mapping of ``(B, ...)`` arrays with at least ``state`` (true ``(qa, qu, dqa, dqu)``
after the step; paper coordinates: ``qa`` from the horizontal, ``qu`` relative; rad, rad/s),
``upright`` and ``diverged`` (bool). A row's entries after its episode ended are not read.

* :class:`LockstepEnvs`: ``B`` single envs (``gym.make``), each stepped while its episode lasts:
  every episode is exactly a single env's.
* :class:`BatchedRows`: batched envs (:class:`~pendubot_gym.envs.vector_env.PendubotVectorEnv`),
  each for some rows of the batch, stepped together (a row past its episode's end is restarted
  by its env's autoreset; the loop no longer reads it).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any, Protocol

import gymnasium as gym
import numpy as np

__all__ = ["Batch", "LockstepEnvs", "BatchedRows", "STEP_KEYS"]

#: The per-step info of the pendubot envs every batch here reports.
STEP_KEYS = ("state", "time", "torque", "external_torque", "upright", "diverged")


class Batch(Protocol):
    """What :func:`pendubot_gym.rollout.loop.run_batch` steps."""

    num_envs: int
    dt: float  # control period (s)
    obs: np.ndarray  # (B, D) the latest observations (after reset: the first)
    state: np.ndarray  # (B, 4) the latest true states

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, np.ndarray]]:
        ...


class LockstepEnvs:
    """``B`` single envs stepped in lockstep; a row whose episode ended is not stepped again.

    ``make_env`` is a factory of envs (``gym.make``); row ``i`` is reset with ``seeds[i]`` and
    ``options[i]``. Observations are float64 (the float32 observations, exactly).
    """

    def __init__(self, make_env: Callable[[], gym.Env], seeds: Sequence[int],
                 options: Sequence[Mapping[str, Any] | None]) -> None:
        b = len(seeds)
        if len(options) != b:
            raise ValueError(f"options: got {len(options)} mappings for {b} seeds")
        self.num_envs = b
        self.envs: list[gym.Env] = []
        try:
            for _ in range(b):
                self.envs.append(make_env())
            first = [env.reset(seed=int(s), options=o) for env, s, o in zip(self.envs, seeds, options, strict=True)]
        except BaseException:
            self.close()
            raise
        self.dt = float(self.envs[0].unwrapped.config.control_dt)
        spec = self.envs[0].spec
        self.max_episode_steps = spec.max_episode_steps if spec is not None else None
        self.obs = np.stack([o for o, _ in first]).astype(np.float64)
        self.state = np.stack([np.asarray(i["state"], dtype=np.float64) for _, i in first])
        self.friction = np.stack([i["friction"] for _, i in first]).astype(np.float64)
        self.theta = np.stack([i["params"].theta for _, i in first]).astype(np.float64)
        self._live = np.ones(b, dtype=bool)
        self._live_rows = list(range(b))
        self._reward = np.zeros(b)
        self._terminated = np.zeros(b, dtype=bool)
        self._truncated = np.zeros(b, dtype=bool)
        self._info = {"state": self.state.copy(), "time": np.zeros(b), "torque": np.zeros(b),
                      "external_torque": np.zeros((b, 2)), "upright": np.zeros(b, dtype=bool),
                      "diverged": np.zeros(b, dtype=bool)}

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, np.ndarray]]:
        actions = np.asarray(actions, dtype=np.float32).reshape(self.num_envs, -1)
        info_out = self._info
        for i in self._live_rows:
            o, r, terminated, truncated, info = self.envs[i].step(actions[i])
            self.obs[i] = o
            self._reward[i] = r
            self._terminated[i] = terminated
            self._truncated[i] = truncated
            info_out["state"][i] = info["state"]
            info_out["time"][i] = info["time"]
            info_out["torque"][i] = info["torque"]
            info_out["external_torque"][i] = info["external_torque"]
            info_out["upright"][i] = info["upright"]
            info_out["diverged"][i] = info["diverged"]
            if terminated or truncated:
                self._live[i] = False
                self._live_rows = np.flatnonzero(self._live).tolist()
        self.state = info_out["state"]
        return self.obs, self._reward, self._terminated, self._truncated, info_out

    def close(self) -> None:
        for env in self.envs:
            env.close()


class BatchedRows:
    """Batched envs, each for some rows (``parts``: ``(env, rows)``), stepped as one batch of
    ``B`` rows. Each env must have been reset; observations are float64, the first ``obs_dim``
    entries of each env's (the float32 observations, exactly)."""

    def __init__(self, parts: Sequence[tuple[Any, Sequence[int] | np.ndarray]], obs_dim: int | None = None) -> None:
        self.parts = [(env, np.asarray(rows, dtype=np.int64)) for env, rows in parts]
        b = sum(rows.size for _, rows in self.parts)
        self.num_envs = b
        first = self.parts[0][0]
        self.dt = float(first.config.control_dt)
        dim = first.observations.shape[1] if obs_dim is None else int(obs_dim)
        self._dim = dim
        self._single = len(self.parts) == 1
        self.obs = np.empty((b, dim))
        self.state = np.empty((b, 4))
        self.friction = np.empty((b, 2, 6))
        self.theta = np.empty((b, 5))
        for env, rows in self.parts:
            self.obs[rows] = env.observations[:, :dim]
            self.state[rows] = env.state
            self.friction[rows] = env.friction
            self.theta[rows] = np.stack([p.theta for p in env.params])
        self._reward = np.zeros(b)
        self._terminated = np.zeros(b, dtype=bool)
        self._truncated = np.zeros(b, dtype=bool)
        self._info = {"state": self.state, "time": np.zeros(b), "torque": np.zeros(b),
                      "external_torque": np.zeros((b, 2)), "upright": np.zeros(b, dtype=bool),
                      "diverged": np.zeros(b, dtype=bool)}

    @property
    def envs(self) -> list[Any]:
        return [env for env, _ in self.parts]

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, np.ndarray]]:
        a = np.asarray(actions, dtype=np.float64).reshape(self.num_envs).astype(np.float32).reshape(self.num_envs, 1)
        info_out = self._info
        for env, rows in self.parts:
            o, r, terminated, truncated, info = env.step(a if self._single else a[rows])
            sel = slice(None) if self._single else rows
            self.obs[sel] = o[:, :self._dim]
            self._reward[sel] = r
            self._terminated[sel] = terminated
            self._truncated[sel] = truncated
            for key in STEP_KEYS:
                info_out[key][sel] = info[key]
        return self.obs, self._reward, self._terminated, self._truncated, info_out

    def close(self) -> None:
        for env, _ in self.parts:
            env.close()
