"""A learned residual on top of a RealAIGym controller: PPO trained on the robustness benchmark's
imperfections, the result a :class:`~agents.policy.Policy` the exact protocol evaluates.

:class:`ResidualPolicy`: ``tau = clip(tau_base + scale * r, -6, 6)`` with ``tau_base`` the base
controller's torque (e.g. ``models/realaigym_trajopt_tvlqr``) and ``r`` in ``[-1, 1]`` a small
network's output, recomputed every ``hold`` control steps and held in between, from
:func:`features` of the measured state, the episode's phase and ``tau_base``.

:class:`ResidualVecEnv`: the SB3 ``VecEnv`` it is trained in. Each row is one run of RealAIGym's
simulator (:class:`~pendubot_gym.realaigym.protocol.Stepper`, the benchmark's own step: their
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

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

from agents.policy import Policy, as_batch, as_policy
from pendubot_gym.realaigym import protocol as rp
from pendubot_gym.realaigym.plant import LEADERBOARD, RealAIGymParams

__all__ = ["N_FEATURES", "features", "smoothing", "RunSampler", "RewardWeights", "ResidualPolicy", "ResidualVecEnv"]

#: Length of :func:`features`.
N_FEATURES = 10
_TAU_MAX = 6.0


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2 * np.pi) - np.pi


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
    return 1.0 if tau == 0 else 1.0 - math.exp(-rp.DT / tau)


@dataclass
class RunSampler:
    """Random runs of the robustness benchmark's kinds, levels uniform over its ranges.

    ``weights``: the probability of each kind (``"nominal"`` and the six categories of
    :data:`~pendubot_gym.realaigym.protocol.CATEGORIES`); ``model_parameters``: those the model
    kind varies (one per run, uniform over :func:`~pendubot_gym.realaigym.protocol.model_levels`'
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


class ResidualPolicy(Policy):
    """``base`` plus ``scale`` N m times ``residual``'s output (see the module docstring).

    ``residual``: anything with SB3's ``predict`` on :func:`features` (an
    :class:`agents.sb3_policy.SB3ModelPolicy`, or ``None`` for the base alone); ``n_traj``: the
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
                    e[:, :2] = _wrap(e[:, :2])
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
