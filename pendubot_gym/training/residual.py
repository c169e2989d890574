"""A learned residual on top of a RealAIGym controller: PPO trained on the robustness benchmark's
imperfections, the result a :class:`~agents.policy.Policy` the exact protocol evaluates.

:class:`ResidualPolicy`: ``tau = clip(tau_base + scale * r, -6, 6)`` with ``tau_base`` the base
controller's torque (e.g. ``models/realaigym_trajopt_tvlqr``) and ``r`` in ``[-1, 1]`` a small
network's output, recomputed every ``hold`` control steps and held in between, from
:func:`features` of the measured state, the episode's phase and ``tau_base``.

:class:`ResidualVecEnv`: the SB3 ``VecEnv`` it is trained in. Each row is one run of RealAIGym's
simulator (:class:`~pendubot_gym.benchmarks.realaigym.protocol.Stepper`, the benchmark's own step: their
plant, noise, torque response, delay and perturbations), drawn by :class:`RunSampler` from the
robustness benchmark's ranges with *continuous* levels (the benchmark's grids and seeds are not
used for training). One env step is ``hold`` control steps of 2 ms. Reward per step (negative
cost, ``dt``-weighted sums over the held steps, true states)::

    -( w_q |e_q|^2 + w_v |e_v|^2 + w_tau tau^2 + w_res (scale r)^2 ) - w_du (scale (r_k - r_{k-1}))^2,

``e`` the error to the base controller's trajectory while it lasts (``x*_k``), to upright
after it (angles wrapped): the error that decides the benchmark's final-state success, and the
two torque terms of the v2 score's torque cost (the residual's own, so that the nominal run,
which the base already optimised for the simulation score, is changed as little as possible);
the last term (per control step, not ``dt``-weighted) stands for the v2 smoothness criterion, on
the residual's change only (on the applied torque's, it taught the residual to cancel the base's
swing-up).
A row that diverges ends with ``-w_div``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

from agents.policy import as_policy
from pendubot_gym.benchmarks.realaigym import protocol as rp
from pendubot_gym.dynamics.angles import wrap
from pendubot_gym.dynamics.realaigym_params import LEADERBOARD, RealAIGymParams
from pendubot_gym.policies.residual import _TAU_MAX, N_FEATURES, features, smoothing

__all__ = ["RewardWeights", "RunSampler", "ResidualVecEnv"]


@dataclass
class RunSampler:
    """Random runs of the robustness benchmark's kinds, levels uniform over its ranges.

    ``weights``: the probability of each kind (``"nominal"`` and the six categories of
    :data:`~pendubot_gym.benchmarks.realaigym.protocol.CATEGORIES`); ``model_parameters``: those the model
    kind varies (one per run, uniform over :func:`~pendubot_gym.benchmarks.realaigym.protocol.model_levels`'
    range). Every draw comes from ``rng``."""

    rng: np.random.Generator
    weights: dict[str, float] = field(default_factory=lambda: {
        "nominal": 0.1, "model": 0.35, "measurement_noise": 0.15, "u_noise": 0.05, "u_responsiveness": 0.05,
        "delay": 0.1, "perturbation": 0.2})
    model_parameters: Sequence[str] = rp.MODEL_PARAMETERS
    params: RealAIGymParams = LEADERBOARD

    def __post_init__(self) -> None:
        unknown = sorted(set(self.weights) - {"nominal", *rp.CATEGORIES})
        if unknown:
            raise ValueError(f"weights: unknown kinds {unknown}")
        total = sum(self.weights.values())
        if not (total > 0 and all(w >= 0 for w in self.weights.values())):
            raise ValueError(f"weights must be >= 0 with a positive sum, got {self.weights}")
        self._kinds = list(self.weights)
        self._p = np.array([self.weights[k] for k in self._kinds]) / total
        levels = rp.model_levels(self.params)
        self._ranges = {name: (float(levels[name].min()), float(levels[name].max())) for name in self.model_parameters}

    def draw(self) -> rp.Run:
        kind = self._kinds[int(self.rng.choice(len(self._kinds), p=self._p))]
        seed = int(self.rng.integers(2 ** 63))
        u = float(self.rng.random())
        if kind == "nominal":
            return rp.Run("nominal", 0.0, seed=seed, params=self.params)
        if kind == "model":
            name = self.model_parameters[int(self.rng.integers(len(self.model_parameters)))]
            lo, hi = self._ranges[name]
            value = lo + u * (hi - lo)
            return rp.Run("model", value, sub=name, seed=seed, params=rp._changed(self.params, name, value))
        if kind == "measurement_noise":
            return rp.Run(kind, 0.5 * u, seed=seed, params=self.params, meas_sigma=0.5 * u)
        if kind == "u_noise":
            return rp.Run(kind, 1.1 * u, seed=seed, params=self.params, u_sigma=1.1 * u)
        if kind == "u_responsiveness":
            k = 0.1 + 1.9 * u
            return rp.Run(kind, k, seed=seed, params=self.params, u_response=k)
        if kind == "delay":
            return rp.Run(kind, 0.04 * u, seed=seed, params=self.params, delay=0.04 * u, delay_mode="posvel")
        prof = rp.perturbation_profiles(1, seed=int(self.rng.integers(2 ** 31)))["torque"][0]
        return rp.Run("perturbation", 0.0, seed=seed, params=self.params, perturbation=prof)


@dataclass(frozen=True)
class RewardWeights:
    """Weights of :class:`ResidualVecEnv`'s cost (per second of the episode)."""

    q: tuple[float, float] = (1.0, 1.0)  # rad^-2 on (qa, qu) errors
    v: float = 0.02  # (rad/s)^-2 on both speed errors
    tau: float = 0.005  # (N m)^-2 on the applied shoulder torque
    res: float = 0.05  # (N m)^-2 on the residual torque
    du: float = 1.0  # (N m)^-2 on the residual's change per control step (not dt-weighted)
    div: float = 100.0  # once, when a row diverges


def _target(k: np.ndarray, x_traj: np.ndarray) -> np.ndarray:
    """The base trajectory's state at step ``k`` (``(n + 1, 4)`` paper coordinates), upright after it."""
    n = x_traj.shape[0] - 1
    up = np.array([0.5 * np.pi, 0.0, 0.0, 0.0])
    return np.where((k <= n)[:, None], x_traj[np.minimum(k, n)], up)


class ResidualVecEnv:
    """The SB3 ``VecEnv`` of the residual (see the module docstring); built by :meth:`make`
    (which subclasses SB3's ``VecEnv`` lazily, so this module imports without SB3).

    ``base``: the base controller (batched :class:`~agents.policy.Policy`); ``x_traj``: its
    trajectory ``(n + 1, 4)`` (paper coordinates); ``episode_steps``: control steps per episode
    (a multiple of ``hold``; 5000 = their 10 s); ``desync``: cut each row's first episode after
    :meth:`reset` at a random multiple of ``hold`` steps (``full`` is false in its end's info).
    Episode ends carry ``success`` (their final-state rule), ``kind``, ``x_final`` (their
    coordinates) and SB3's ``episode`` and ``terminal_observation``."""

    @staticmethod
    def make(base: Any, x_traj: np.ndarray, n_envs: int = 32, hold: int = 5, scale: float = 2.0,
             episode_steps: int = 5000, seed: int = 0, weights: RewardWeights | None = None,
             sampler: RunSampler | None = None, desync: bool = True, smooth: float = 0.0):
        from stable_baselines3.common.vec_env import VecEnv

        class _Env(VecEnv):
            render_mode = None

            def __init__(self) -> None:
                if episode_steps % hold:
                    raise ValueError(f"episode_steps {episode_steps} must be a multiple of hold {hold}")
                self.base = as_policy(base)
                self.x_traj = np.asarray(x_traj, dtype=np.float64)
                self.hold, self.scale, self.episode_steps = int(hold), float(scale), int(episode_steps)
                self.alpha = smoothing(smooth)
                self._r_now = np.zeros(n_envs)
                self._res_prev = np.zeros(n_envs)
                self.w = weights or RewardWeights()
                self.sampler = sampler or RunSampler(np.random.default_rng(seed))
                self.n_traj = self.x_traj.shape[0] - 1
                obs_space = gym.spaces.Box(-np.inf, np.inf, (N_FEATURES,), np.float32)
                super().__init__(n_envs, obs_space, gym.spaces.Box(-1.0, 1.0, (1,), np.float32))
                self.stepper = rp.Stepper([self.sampler.draw() for _ in range(n_envs)], self.episode_steps,
                                          max_delay_steps=int(0.04 / rp.DT))
                self._start = np.ones(n_envs, dtype=bool)
                self._returns = np.zeros(n_envs)
                # each row's first episode is cut at a random length, so that the rows' episodes do not
                # stay in step (a rollout then holds every phase of an episode, not one)
                self._rng = np.random.default_rng(seed + 1)
                self._limit = np.full(n_envs, self.episode_steps)
                self._actions = np.zeros(n_envs)
                self._obs = self._features()

            def _features(self) -> np.ndarray:
                self._meas = rp._observation(self.stepper.measure())
                a, _ = self.base.predict(self._meas, episode_start=self._start, deterministic=True)
                self._start = np.zeros(self.num_envs, dtype=bool)
                self._tau_base = np.asarray(a, dtype=np.float64).reshape(-1) * _TAU_MAX
                return features(self._meas, self.stepper.k, self.n_traj, self._tau_base, self._r_now)

            def reset(self):
                self.stepper.restart(np.arange(self.num_envs), [self.sampler.draw() for _ in range(self.num_envs)])
                self._limit[:] = self.episode_steps
                if desync:
                    self._limit = self.hold * self._rng.integers(1, self.episode_steps // self.hold + 1, self.num_envs)
                self._start[:] = True
                self._returns[:] = 0.0
                self._r_now[:] = 0.0
                self._res_prev[:] = 0.0
                self.base.reset()
                self._obs = self._features()
                return self._obs.copy()

            def step_async(self, actions: np.ndarray) -> None:
                self._actions = np.clip(np.asarray(actions, dtype=np.float64).reshape(self.num_envs), -1.0, 1.0)

            def step_wait(self):
                w, st = self.w, self.stepper
                cost = np.zeros(self.num_envs)
                for j in range(self.hold):
                    if j:
                        self._obs = self._features()
                    self._r_now = self._r_now + self.alpha * (self._actions - self._r_now)
                    res = self.scale * self._r_now
                    # the command as the protocol applies a policy's: a float32 action in [-1, 1] times 6 N m
                    a = (np.clip(self._tau_base + res, -_TAU_MAX, _TAU_MAX) / _TAU_MAX).astype(np.float32)
                    u = st.step(a.astype(np.float64) * _TAU_MAX)
                    cost += w.du * (res - self._res_prev) ** 2
                    self._res_prev = res.copy()
                    e = st.x - _target(st.k, self.x_traj)
                    e[:, :2] = wrap(e[:, :2])
                    e = np.nan_to_num(e, nan=10.0, posinf=10.0, neginf=-10.0)
                    cost += rp.DT * (w.q[0] * e[:, 0] ** 2 + w.q[1] * e[:, 1] ** 2 + w.v * (e[:, 2:] ** 2).sum(1)
                                     + w.tau * u[:, 0] ** 2 + w.res * res ** 2)
                rew = -cost
                done = (st.k >= self._limit) | st.diverged
                rew[st.diverged] -= w.div
                self._returns += rew
                infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
                rows = np.flatnonzero(done)
                if rows.size:
                    # the base is stepped once per control step on every row, so a finished row's last
                    # observation reuses the base torque it just applied (it only bootstraps the value)
                    meas = rp._observation(st.measure()[rows])
                    last = features(meas, st.k[rows], self.n_traj, self._tau_base[rows], self._r_now[rows])
                    final = rp.final_state_success(rp.to_theirs(np.where(st.diverged[:, None], np.nan, st.x)))
                    for j, i in enumerate(rows.tolist()):
                        infos[i] = {"terminal_observation": last[j],
                                    "TimeLimit.truncated": bool(not st.diverged[i]),
                                    "success": bool(final[i]), "kind": st.runs[i].category,
                                    "full": bool(st.k[i] == self.episode_steps or st.diverged[i]),
                                    "x_final": rp.to_theirs(st.x[i]),
                                    "episode": {"r": float(self._returns[i]), "l": int(st.k[i] // self.hold)}}
                    st.restart(rows, [self.sampler.draw() for _ in rows])
                    self._limit[rows] = self.episode_steps
                    self._returns[rows] = 0.0
                    self._r_now[rows] = 0.0
                    self._res_prev[rows] = 0.0
                    self._start[rows] = True
                self._obs = self._features()
                return self._obs.copy(), rew.astype(np.float32), done, infos

            def close(self) -> None:
                pass

            def get_attr(self, attr_name, indices=None):
                return [getattr(self, attr_name)] * len(self._get_indices(indices))

            def set_attr(self, attr_name, value, indices=None):
                setattr(self, attr_name, value)

            def env_method(self, method_name, *args, indices=None, **kwargs):
                return [getattr(self, method_name)(*args, **kwargs)] * len(self._get_indices(indices))

            def env_is_wrapped(self, wrapper_class, indices=None):
                return [False] * len(self._get_indices(indices))

        return _Env()
