"""RealAIGym's pendubot benchmarks (``realaigym-v2``), batched through the project's kernel.

Two benchmarks, as their code runs them (``leaderboard/pendubot/simulation_v2``,
``leaderboard/pendubot/robustness_v2``, ``analysis/benchmark.py``, ``simulation/simulation.py``,
``simulation/perturbations.py``, ``analysis/benchmark_scores.py``; read, not copied):

* **Simulation leaderboard v2** (:func:`simulation_benchmark`): C.1 model 1.0 without motor
  inertia and friction (:data:`~pendubot_gym.dynamics.realaigym_params.LEADERBOARD`), 6 N m on the shoulder,
  RK4 at 2 ms with the torque held, 10 s from hanging at rest ``(0, 0, 0, 0)``; the recorded
  trajectory (true states, applied torques, cut to its first ``N`` samples as their CSV writer
  does) scored by :mod:`~pendubot_gym.benchmarks.realaigym.scoring`: v2 with the simulation normalisers, v1
  beside it.
* **Robustness leaderboard v2** (:func:`robustness_benchmark`): the same plant and loop; six
  categories (:data:`CATEGORIES`), success when the *final* state, wrapped (``q1`` to
  ``[0, 2 pi)``, ``q2`` to ``[-pi, pi)``), is within ``(0.35, 0.35, 1.0, 1.0)`` of ``(pi, 0, 0, 0)``
  (strict). ``model``: ten parameters one at a time in the plant only, 21 values each
  (:data:`MODEL_PARAMETERS`), score = successes / runs over all of them; ``measurement_noise``:
  Gaussian noise on both measured velocities, sigma ``linspace(0, 0.5, 21)``, 10 runs per level,
  a level passes when more than half its runs succeed, score = passing levels / 21;
  ``u_noise``: Gaussian noise on the applied shoulder torque, sigma ``linspace(0, 1.1, 21)``, the
  same rule; ``u_responsiveness``: ``u <- u_last + k (u_cmd - u_last)``, ``k`` in
  ``linspace(0.1, 2.0, 21)``; ``delay``: positions and velocities measured ``int(d / dt)`` steps
  late, ``d`` in ``linspace(0, 0.04, 21)``; ``perturbation``: 50 runs, each with 3 Gaussian torque
  pulses per joint (:func:`perturbation_profiles`). Overall score: the mean of the six.

Their simulator's step, in this order (:func:`simulate`, one row per run, all rows at once):

1. measurement: the state ``d`` steps back (``d = 0`` except in the delay category; the
   positions too in "posvel" mode), plus ``N(0, sigma)`` on the velocities;
2. the policy's command ``u_cmd`` for the measurement (the project's observation, float32);
3. ``u = u_last + k (u_cmd - u_last)`` with ``u_last`` the torque *applied* at the previous step
   (0 at the first), ``u += N(0, sigma_u)`` on the shoulder, clip to the torque limits
   ``(6, 0)`` (so the elbow's commanded torque is 0), then the perturbation at index
   ``int(t / dt)`` of the profile, ``t`` their accumulated time (mostly one sample behind);
4. one RK4 step of ``dt`` with ``u`` held; the elbow receives nothing: their plant's actuator
   matrix ``B = diag(1, 0)`` (torque limits ``(6, 0)``) drops the elbow pulses too.

Run lengths follow their loops: ``while t < t_final: t += dt`` gives 5000 steps.

Differences, each deliberate (docs/realaigym.md): their noise and perturbations come
from numpy's unseeded global generator (different on every run of their benchmark); here each run
has its own seeded generator (:func:`run_seed`) and the 50 profiles come from their algorithm on
``np.random.RandomState(seed)``. Their friction ``b q' + cf atan(100 q')`` is exact: the kernel's
``atan`` Coulomb form (:attr:`~pendubot_gym.dynamics.realaigym_params.RealAIGymParams.friction`),
signed as their sweeps need. The motor inertia ``Ir``
(0 to 1e-4 kg m^2, their gear ratio 6) is the kernel's rotor terms
(:attr:`~pendubot_gym.dynamics.realaigym_params.RealAIGymParams.rotor`); ``include_rotor_inertia=False``
leaves its 21 runs out of the model category (189 runs instead of 210, ``complete: false``).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from agents.policy import as_policy
from pendubot_gym.benchmarks.comparison import PLANTS
from pendubot_gym.benchmarks.realaigym import scoring
from pendubot_gym.dynamics import kernel
from pendubot_gym.dynamics.angles import wrap
from pendubot_gym.dynamics.realaigym_params import DT, LEADERBOARD, RealAIGymParams, to_theirs
from pendubot_gym.envs.realism import Actuator, DelayLine
from pendubot_gym.rollout.loop import run_batch

__all__ = [
    "DT",
    "T_FINAL",
    "CATEGORIES",
    "MODEL_PARAMETERS",
    "GOAL",
    "EPSILON",
    "Run",
    "SimOutcome",
    "RobustnessResult",
    "their_times",
    "run_seed",
    "perturbation_profiles",
    "model_levels",
    "robustness_runs",
    "sample_rows",
    "Stepper",
    "StepperBatch",
    "simulate",
    "simulate_one",
    "final_state_success",
    "robustness_benchmark",
    "loop_check",
    "simulation_benchmark",
    "make_policy",
]

T_FINAL = 10.0
X0 = (0.0, 0.0, 0.0, 0.0)  # their coordinates: hanging at rest
GOAL = (math.pi, 0.0, 0.0, 0.0)
EPSILON = (0.35, 0.35, 1.0, 1.0)
N_LEVELS = 21
REPEATS = 10
PERTURBATION_RUNS = 50

#: The six robustness categories (their ``scores.yml`` keys), in their order.
CATEGORIES = ("model", "measurement_noise", "u_noise", "u_responsiveness", "delay", "perturbation")
#: The model category's parameters (their ``mpar_vars``), in their order.
MODEL_PARAMETERS = ("Ir", "m1r1", "I1", "b1", "cf1", "m2r2", "m2", "I2", "b2", "cf2")
_DELAY_MODES = {"None": 0, "vel": 1, "posvel": 2}
_V_MAX_OBS = 200.0  # the env's max_velocity: the observation's speed bound


@lru_cache(maxsize=8)
def their_times(dt: float = DT, t_final: float = T_FINAL) -> np.ndarray:
    """Their simulator's times ``(N + 1,)``: ``t = 0``, then ``t += dt`` while ``t < t_final``
    (float accumulation, as their loop; ``N = 5000`` at 2 ms over 10 s). Read-only."""
    ts = [0.0]
    t = 0.0
    while t < t_final:
        t += dt
        ts.append(t)
    out = np.array(ts)
    out.flags.writeable = False
    return out


def run_seed(seed: int, category: str, index: int) -> int:
    """The seed of run ``index`` of ``category`` in a benchmark seeded with ``seed``."""
    return int(np.random.SeedSequence([int(seed), CATEGORIES.index(category), int(index)]).generate_state(1)[0])


def perturbation_profiles(n: int = PERTURBATION_RUNS, seed: int = 0, t_final: float = T_FINAL, dt: float = DT,
                          per_joint: int = 3, min_t_dist: float = 1.0, sigma_minmax: tuple[float, float] = (0.05, 0.1),
                          amplitude_minmax: tuple[float, float] = (0.5, 5.0)) -> dict[str, np.ndarray]:
    """``n`` perturbation profiles by their ``get_random_gauss_perturbation_array``, drawn in
    turn from ``np.random.RandomState(seed)`` with their call sequence: ``2 per_joint`` pulse
    centres ``min_t_dist + U(0, w)`` apart (``w = (t_final - (2 per_joint + 1) min_t_dist) /
    (2 per_joint)``), shuffled over the two joints; widths ``sigma ~ U(sigma_minmax)``; amplitudes
    ``U(-(a1 - a0), a1 - a0)`` pushed away from 0 by ``a0``. Returns ``mu``, ``sigma``,
    ``amplitude`` ``(n, 2, per_joint)`` and ``torque`` ``(n, 2, len(arange(0, t_final, dt)))``
    (N m per step index, the sum of each joint's Gaussians)."""
    rng = np.random.RandomState(seed)
    t = np.arange(0, t_final, dt)
    n_pulses = 2 * per_joint
    wiggle = (t_final - (n_pulses + 1) * min_t_dist) / n_pulses
    mus, sigmas, amps = [], [], []
    for _ in range(n):
        mu: list[float] = []
        for i in range(n_pulses):
            mu.append((min_t_dist if i == 0 else mu[-1] + min_t_dist) + rng.rand() * wiggle)
        rng.shuffle(mu)
        mus.append(np.reshape(mu, (2, per_joint)))
        sigmas.append(sigma_minmax[0] + rng.rand(2, per_joint) * (sigma_minmax[1] - sigma_minmax[0]))
        span = amplitude_minmax[1] - amplitude_minmax[0]
        a = rng.uniform(-span, span, size=(2, per_joint))
        amps.append(a + amplitude_minmax[0] * np.sign(a))
    mu_a, sig_a, amp_a = np.array(mus), np.array(sigmas), np.array(amps)
    torque = (amp_a[..., None] * np.exp(-np.power(t - mu_a[..., None], 2.0) / (2 * sig_a[..., None] ** 2.0))).sum(-2)
    return {"mu": mu_a, "sigma": sig_a, "amplitude": amp_a, "torque": torque}


# -- runs -------------------------------------------------------------------------------------------


@dataclass
class Run:
    """One simulation of a benchmark: the plant, the imperfections and the seed of its noise."""

    category: str
    level: float  # the varied value, in their units (the model category: the parameter's value)
    sub: str = ""  # model category: the parameter's name
    repeat: int = 0
    seed: int = 0
    params: RealAIGymParams = LEADERBOARD
    meas_sigma: float = 0.0  # rad/s on both measured velocities
    u_sigma: float = 0.0  # N m on the applied shoulder torque
    u_response: float = 1.0  # k of u <- u_last + k (u_cmd - u_last)
    delay: float = 0.0  # s
    delay_mode: str = "None"
    perturbation: np.ndarray | None = field(default=None, repr=False)  # (2, L) N m per step index

    @property
    def delay_steps(self) -> int:
        """Their ``n_delay - 1 = int(delay / dt)`` (steps between the state and its measurement)."""
        return int(self.delay / DT)


def _par_list(x0: float, n: int = N_LEVELS) -> np.ndarray:
    # their get_par_list(x0, 0.75, 1.25, n) for x0 != 0 (n odd)
    return np.linspace(0.75, 1.25, n) * x0


def model_levels(params: RealAIGymParams = LEADERBOARD) -> dict[str, np.ndarray]:
    """The values each model parameter takes (their ``modelpar_var_lists``), ``(21,)`` each."""
    p = params
    return {
        "Ir": np.linspace(0.0, 1e-4, N_LEVELS),
        "m1r1": _par_list(p.m1 * p.r1),
        "I1": _par_list(p.I1),
        "b1": np.linspace(-0.1, 0.1, N_LEVELS),
        "cf1": np.linspace(-0.2, 0.2, N_LEVELS),
        "m2r2": _par_list(p.m2 * p.r2),
        "m2": _par_list(p.m2),
        "I2": _par_list(p.I2),
        "b2": np.linspace(-0.1, 0.1, N_LEVELS),
        "cf2": np.linspace(-0.2, 0.2, N_LEVELS),
    }


def _changed(params: RealAIGymParams, name: str, value: float) -> RealAIGymParams:
    """Their ``check_modelpar_robustness``: ``m1r1`` moves ``r1 = value / m1``, ``m2r2`` moves
    ``r2 = value / m2``, ``m2`` moves the mass with ``r2`` kept; the rest are set directly."""
    if name == "m1r1":
        return params.replace(r1=value / params.m1)
    if name == "m2r2":
        return params.replace(r2=value / params.m2)
    return params.replace(**{name: value})


def robustness_runs(seed: int = 0, include_rotor_inertia: bool = True,
                    params: RealAIGymParams = LEADERBOARD) -> list[Run]:
    """Every run of the robustness benchmark v2 (722 with ``Ir``, 701 without), in their order."""
    runs: list[Run] = []

    def add(category: str, **kw: Any) -> None:
        idx = sum(r.category == category for r in runs)
        runs.append(Run(category=category, seed=run_seed(seed, category, idx), **kw))

    for name, values in model_levels(params).items():
        if name == "Ir" and not include_rotor_inertia:
            continue
        for v in values:
            add("model", level=float(v), sub=name, params=_changed(params, name, float(v)))
    for s in np.linspace(0.0, 0.5, N_LEVELS):
        for r in range(REPEATS):
            add("measurement_noise", level=float(s), repeat=r, params=params, meas_sigma=float(s))
    for s in np.linspace(0.0, 1.1, N_LEVELS):
        for r in range(REPEATS):
            add("u_noise", level=float(s), repeat=r, params=params, u_sigma=float(s))
    for k in np.linspace(0.1, 2.0, N_LEVELS):
        add("u_responsiveness", level=float(k), params=params, u_response=float(k))
    for d in np.linspace(0.0, 0.04, N_LEVELS):
        add("delay", level=float(d), params=params, delay=float(d), delay_mode="posvel")
    prof = perturbation_profiles(PERTURBATION_RUNS, seed=seed)
    for i in range(PERTURBATION_RUNS):
        add("perturbation", level=float(i), repeat=i, params=params, perturbation=prof["torque"][i])
    return runs


def _run_normals(run: Run, n_steps: int) -> tuple[np.ndarray | None, np.ndarray | None]:
    """The run's standard normals: ``(n_steps, 2)`` for the velocity noise and ``(n_steps,)``
    for the torque noise (``None`` when the sigma is 0), from ``default_rng(run.seed)``."""
    rng = np.random.default_rng(run.seed)
    v = rng.standard_normal((n_steps, 2)) if run.meas_sigma > 0.0 else None
    u = rng.standard_normal(n_steps) if run.u_sigma > 0.0 else None
    return v, u


def _observation(x: np.ndarray) -> np.ndarray:
    """The project's observation ``(B, 6)`` float32 of measured states ``(B, 4)`` (paper coordinates)."""
    obs = np.empty((x.shape[0], 6), dtype=np.float32)
    obs[:, 0] = np.cos(x[:, 0])
    obs[:, 1] = np.sin(x[:, 0])
    obs[:, 2] = np.cos(x[:, 1])
    obs[:, 3] = np.sin(x[:, 1])
    obs[:, 4:] = np.clip(x[:, 2:], -_V_MAX_OBS, _V_MAX_OBS)
    return obs


def final_state_success(x_final: np.ndarray) -> np.ndarray:
    """Their ``check_goal_success`` on the final state (``check_only_final_state``, "epsilon"):
    ``x_final`` ``(..., 4)`` in their coordinates (NaN fails); ``(...)`` bool."""
    x = np.asarray(x_final, dtype=np.float64)
    with np.errstate(invalid="ignore"):
        q1 = x[..., 0] % (2 * np.pi)
        q2 = wrap(x[..., 1])
        return ((np.abs(q1 - GOAL[0]) < EPSILON[0]) & (np.abs(q2 - GOAL[1]) < EPSILON[1])
                & (np.abs(x[..., 2] - GOAL[2]) < EPSILON[2]) & (np.abs(x[..., 3] - GOAL[3]) < EPSILON[3]))


# -- the simulator ----------------------------------------------------------------------------------


@dataclass
class SimOutcome:
    """What :func:`simulate` returns: final states and, when recorded, the trajectories, all in
    their coordinates. ``t`` ``(N + 1,)``; ``x`` ``(B, N + 1, 4)`` true states; ``u`` ``(B, N, 2)``
    applied torques (their ``tau_values``); ``u_con`` ``(B, N, 2)`` the commands."""

    x_final: np.ndarray
    diverged: np.ndarray
    success: np.ndarray
    wall_time: float
    t: np.ndarray | None = None
    x: np.ndarray | None = None
    u: np.ndarray | None = None
    u_con: np.ndarray | None = None


class Stepper:
    """Their simulator's step (the module docstring's 1-4) for a batch of runs, one row per run,
    each row at its own step index ``k`` (rows can be restarted with other runs: a training env
    uses that; :func:`simulate` steps all rows together). States in the paper's coordinates.
    Built from the env's realism pieces with their semantics as options: two
    :class:`~pendubot_gym.envs.realism.Actuator` (the response starts from the torque applied
    last, every torque clipped) and a :class:`~pendubot_gym.envs.realism.DelayLine` of the true
    states with one delay per row (positions and velocities, or velocities only).

    ``n_steps``: the steps a row's noise is drawn for (a row may not step further);
    ``max_delay_steps``: the depth of the measurement history (at least every run's delay).
    """

    def __init__(self, runs: Sequence[Run], n_steps: int, max_delay_steps: int | None = None,
                 parallel: bool = False) -> None:
        runs = list(runs)
        if not runs:
            raise ValueError("runs must not be empty")
        B = len(runs)
        self.n = B
        self.n_steps = int(n_steps)
        need = max(r.delay_steps if r.delay_mode != "None" else 0 for r in runs)
        self.depth = (need if max_delay_steps is None else max(int(max_delay_steps), need)) + 1
        self.p = np.empty((B, kernel.model_vector(LEADERBOARD.theta, LEADERBOARD.friction).size))
        self.tl1, self.tl2 = np.empty(B), np.empty(B)
        self.k_resp, self.sig_v, self.sig_u = np.empty(B), np.empty(B), np.empty(B)
        self.d_steps, self.mode = np.zeros(B, dtype=np.int64), np.zeros(B, dtype=np.int64)
        self.x = np.empty((B, 4))
        # the true states after each step (the start state before), read d_steps back
        self.hist = DelayLine(np.zeros(B, dtype=np.int64), (B, 4), depth=self.depth)
        # the two motors (the elbow's commanded torque is 0, its limit 0 on the pendubot): their
        # response starts from the torque applied last, noise and perturbation included, and
        # every torque is clipped
        self.shoulder = Actuator((B,), self.tl1, self.k_resp, memory="applied", clip="always")
        self.elbow = Actuator((B,), self.tl2, self.k_resp, memory="applied", clip="always")
        self.k = np.zeros(B, dtype=np.int64)
        self.diverged = np.zeros(B, dtype=bool)
        self.runs: list[Run] = list(runs)
        # standard normals of the rows with noise, allocated when a row first needs them
        self._noise_v: np.ndarray | None = None  # (B, n_steps, 2)
        self._noise_u: np.ndarray | None = None  # (B, n_steps)
        self._pert: dict[int, np.ndarray] = {}  # row -> (2, L) N m per step index
        self._pert_rows = np.zeros(0, dtype=np.int64)
        self._pert_stack = np.zeros((0, 2, 0))
        self._status = np.zeros(B, dtype=np.int64)
        self._h = np.full(B, DT)
        self._ones = np.ones(B, dtype=np.int64)
        self._rows = np.arange(B)
        # their perturbation index int(t / dt) of the accumulated time t
        self._pert_index = np.array([int(t / DT) for t in their_times(DT, self.n_steps * DT)[:self.n_steps]])
        self._integrate = kernel.integrate_batch_parallel if parallel else kernel.integrate_batch
        self.restart(self._rows, runs)

    def restart(self, rows: np.ndarray, runs: Sequence[Run]) -> None:
        """Rows ``rows`` start ``runs`` (one each) from hanging at rest, step 0."""
        rows = np.asarray(rows, dtype=np.int64)
        if len(runs) != rows.size:
            raise ValueError(f"{rows.size} rows, {len(runs)} runs")
        for i, r in zip(rows.tolist(), runs, strict=True):
            if r.delay_mode != "None" and r.delay_steps >= self.depth:
                raise ValueError(f"run delay {r.delay} s needs max_delay_steps >= {r.delay_steps}")
            self.runs[i] = r
            self.p[i] = r.params.model_vector()
            self.tl1[i], self.tl2[i] = r.params.tl1, r.params.tl2
            self.k_resp[i], self.sig_v[i], self.sig_u[i] = r.u_response, r.meas_sigma, r.u_sigma
            self.mode[i] = _DELAY_MODES[r.delay_mode]
            self.d_steps[i] = r.delay_steps if self.mode[i] else 0
            nv, nu = _run_normals(r, self.n_steps)
            if nv is not None:
                if self._noise_v is None:
                    self._noise_v = np.zeros((self.n, self.n_steps, 2))
                self._noise_v[i] = nv
            if nu is not None:
                if self._noise_u is None:
                    self._noise_u = np.zeros((self.n, self.n_steps))
                self._noise_u[i] = nu
            if r.perturbation is None:
                self._pert.pop(i, None)
            else:
                self._pert[i] = np.asarray(r.perturbation, dtype=np.float64)
        self._pert_rows = np.array(sorted(self._pert), dtype=np.int64)
        if self._pert_rows.size:
            size = min(v.shape[-1] for v in self._pert.values())
            self._pert_stack = np.stack([self._pert[i][:, :size] for i in self._pert_rows.tolist()])
        x0 = np.asarray(X0, dtype=np.float64).copy()
        x0[0] -= 0.5 * np.pi  # to the paper's coordinates
        self.x[rows] = x0
        self.hist.set_delay(rows, self.d_steps[rows])
        self.hist.fill_rows(rows, x0)
        self.shoulder.reset(rows)
        self.elbow.reset(rows)
        self.k[rows] = 0
        self.diverged[rows] = False

    def measure(self) -> np.ndarray:
        """Step 1: what each row's policy measures now, ``(B, 4)`` (paper coordinates)."""
        meas = self.x.copy()
        late = self.mode > 0
        if late.any():
            old = self.hist.read()
            both = late & (self.mode == 2)
            vel = late & (self.mode == 1)
            meas[both] = old[both]
            meas[vel, 2:] = old[vel, 2:]
        if self._noise_v is not None:
            k = np.minimum(self.k, self.n_steps - 1)
            meas[:, 2:] = meas[:, 2:] + self.sig_v[:, None] * self._noise_v[self._rows, k]
        return meas

    def step(self, cmd0: np.ndarray) -> np.ndarray:
        """Steps 3-4 for the shoulder commands ``cmd0`` ``(B,)`` N m: the applied torques
        ``(B, 2)`` (response, noise, limits, perturbation); every row advances one step."""
        if np.any(self.k >= self.n_steps):
            raise ValueError(f"a row is past its {self.n_steps} steps")
        u0 = self.shoulder.step(cmd0, None if self._noise_u is None else self.sig_u * self._noise_u[self._rows, self.k])
        u1 = self.elbow.step(0.0)
        if self._pert_rows.size:
            j = self._pert_index[self.k[self._pert_rows]]
            on = j < self._pert_stack.shape[-1]
            rows, slots, j = self._pert_rows[on], np.flatnonzero(on), j[on]
            u0[rows] += self._pert_stack[slots, 0, j]
            u1[rows] += self._pert_stack[slots, 1, j]
        # one RK4 step; B = diag(1, 0) when the elbow's limit is 0
        ua = np.ascontiguousarray(u0)
        uu = np.where(self.tl2 == 0.0, 0.0, u1)
        self._integrate(self.x, ua, uu, self.p, self._h, self._ones, np.inf, self._status)
        self.diverged |= self._status != kernel.STATUS_OK
        self.shoulder.applied(u0)
        self.elbow.applied(u1)
        self.k += 1
        self.hist.write(self.x)
        return np.column_stack([u0, u1])


class StepperBatch:
    """A :class:`Stepper` as a batch of the rollout loop (:mod:`pendubot_gym.rollout.batch`): the
    policy sees the project's observation (float32) of each row's measurement (step 1) and its
    normalised action is the shoulder command ``clip(a, -1, 1) * tl1`` (N m). ``info`` after a step:
    ``state`` (true states, paper coordinates), ``applied`` (``(B, 2)`` N m, their ``tau_values``),
    ``command`` (``(B,)`` N m), ``diverged``; episodes never end (their simulator runs on, a
    diverged row frozen at its last finite state)."""

    def __init__(self, stepper: Stepper) -> None:
        self.stepper = st = stepper
        self.num_envs, self.dt = st.n, DT
        self.state = st.x
        self.obs = _observation(st.measure())
        self._zeros = np.zeros(st.n, dtype=bool)
        self._reward = np.zeros(st.n)

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, np.ndarray]]:
        st = self.stepper
        cmd0 = np.clip(np.asarray(actions, dtype=np.float64).reshape(st.n), -1.0, 1.0) * st.tl1
        u = st.step(cmd0)
        self.obs = _observation(st.measure())  # the next step's measurement (nothing moves before it)
        info = {"state": st.x, "applied": u, "command": cmd0, "upright": self._zeros, "diverged": st.diverged}
        return self.obs, self._reward, self._zeros, self._zeros, info


def simulate(policy: Any, runs: Sequence[Run], record: bool = False, parallel: bool = False,
             progress: bool | str = False) -> SimOutcome:
    """Every run of ``runs`` stepped together (:class:`Stepper` in the rollout loop,
    :func:`pendubot_gym.rollout.loop.run_batch`): one ``policy.predict`` per step on the whole
    ``(B, 6)`` batch, one :func:`pendubot_gym.dynamics.kernel.integrate_batch` call (one RK4 step
    of 2 ms per row). ``record`` keeps the trajectories (memory ``B x 5001 x 8 x 8`` bytes)."""
    runs = list(runs)
    B = len(runs)
    if B == 0:
        raise ValueError("runs must not be empty")
    times = their_times()
    n_steps = times.size - 1
    st = Stepper(runs, n_steps, parallel=parallel)
    t0 = time.perf_counter()
    x0 = st.x.copy()
    bar = None
    if progress:
        from tqdm.auto import tqdm  # optional: progress bars only

        bar = tqdm(total=n_steps, desc=progress if isinstance(progress, str) else f"realaigym ({B} runs)",
                   leave=False, unit="step", mininterval=0.5)
    try:
        r = run_batch(StepperBatch(st), policy, n_steps, ("state", "applied", "command") if record else (),
                      on_step=None if bar is None else lambda _k: bar.update(1))
    finally:
        if bar is not None:
            bar.close()
    wall = time.perf_counter() - t0
    diverged = st.diverged.copy()
    x_final = to_theirs(st.x)
    x_final[diverged] = np.nan
    out = SimOutcome(x_final, diverged, final_state_success(x_final), wall)
    if record:
        xs = to_theirs(np.concatenate([x0[:, None], r.states], axis=1))
        xs[diverged, -1] = np.nan
        ucs = np.zeros((B, n_steps, 2))
        ucs[:, :, 0] = r.extra["command"]
        out.t, out.x, out.u, out.u_con = np.array(times), xs, r.extra["applied"], ucs
    return out


def simulate_one(policy: Any, run: Run, record: bool = False) -> SimOutcome:
    """One run alone: :func:`simulate` of ``[run]``, one ``predict`` on a ``(1, 6)`` observation
    per step (the Python loop one run at a time that :func:`loop_check` times against the batch)."""
    return simulate(policy, [run], record=record)


# -- the benchmarks ---------------------------------------------------------------------------------


def sample_rows(runs: Sequence[Run], per_category: int) -> list[int]:
    """Indices of ``per_category`` runs of each category spread evenly over its runs (first and
    last included; all of them when it has fewer), in ``runs``' order."""
    if per_category < 1:
        raise ValueError(f"per_category must be >= 1, got {per_category}")
    rows: list[int] = []
    for c in dict.fromkeys(r.category for r in runs):
        idx = [i for i, r in enumerate(runs) if r.category == c]
        pick = np.unique(np.linspace(0, len(idx) - 1, min(per_category, len(idx))).round().astype(int))
        rows += [idx[j] for j in pick]
    return sorted(rows)


@dataclass
class RobustnessResult:
    """Per-run successes and the category scores of the robustness benchmark v2. ``sampled``:
    the runs are a sample of the benchmark's (:func:`sample_rows`), so the scores are not the
    leaderboard's."""

    runs: list[Run]
    success: np.ndarray  # (R,) bool
    diverged: np.ndarray  # (R,) bool
    wall_time: float
    include_rotor_inertia: bool
    sampled: bool = False

    def category_success(self, category: str) -> np.ndarray:
        return self.success[[i for i, r in enumerate(self.runs) if r.category == category]]

    def level_table(self, category: str) -> list[dict[str, Any]]:
        """Per level (and model parameter): runs, successes, passed (their rule)."""
        groups: dict[tuple[str, float], list[bool]] = {}
        for r, ok in zip(self.runs, self.success, strict=True):
            if r.category == category:
                groups.setdefault((r.sub, r.level), []).append(bool(ok))
        rows = []
        for (sub, level), oks in groups.items():
            frac = float(np.mean(oks))
            passed = frac > 0.5 if category in ("measurement_noise", "u_noise") else oks[0]
            rows.append({"sub": sub, "level": level, "runs": len(oks), "successes": int(sum(oks)),
                         "passed": bool(passed)})
        return rows

    def scores(self) -> dict[str, float]:
        """Their ``get_scores``: ``model``, ``measurement_noise``, ``u_noise``,
        ``u_responsiveness``, ``delay``, ``perturbation``, and ``overall`` (mean of the six)."""
        out = {}
        for c in CATEGORIES:
            if c in ("measurement_noise", "u_noise"):
                levels = self.level_table(c)
                out[c] = float(np.mean([row["passed"] for row in levels]))
            else:
                out[c] = float(np.mean(self.category_success(c)))
        out["overall"] = float(np.mean([out[c] for c in CATEGORIES]))
        return out

    def summary(self) -> dict[str, Any]:
        """JSON-able: scores, per-category and per-level successes, wall time, completeness."""
        return {
            "scores": self.scores(),
            "levels": {c: self.level_table(c) for c in CATEGORIES},
            "runs": len(self.runs),
            "successes": int(self.success.sum()),
            "diverged": int(self.diverged.sum()),
            "wall_time_s": self.wall_time,
            "include_rotor_inertia": self.include_rotor_inertia,
            "sampled": self.sampled,
            "complete": self.include_rotor_inertia and not self.sampled,
        }


def robustness_benchmark(policy: Any, seed: int = 0, include_rotor_inertia: bool = True, parallel: bool = False,
                         progress: bool | str = False, categories: Sequence[str] | None = None,
                         sample: int | None = None) -> RobustnessResult:
    """RealAIGym's robustness benchmark v2 of ``policy`` (a :class:`agents.policy.Policy` for the
    ``dfki_c1`` plant at 2 ms, e.g. from :func:`make_policy`): every run in one batch.
    ``categories`` restricts it to some categories (their scores then cover those only);
    ``sample`` runs only that many runs of each category (:func:`sample_rows`; a quick check,
    ``sampled`` in the result: not the leaderboard's scores)."""
    runs = robustness_runs(seed, include_rotor_inertia)
    if categories is not None:
        unknown = sorted(set(categories) - set(CATEGORIES))
        if unknown:
            raise ValueError(f"unknown robustness categories {unknown}; known: {list(CATEGORIES)}")
        runs = [r for r in runs if r.category in categories]
    if sample is not None:
        runs = [runs[i] for i in sample_rows(runs, sample)]
    out = simulate(policy, runs, parallel=parallel, progress=progress)
    return RobustnessResult(runs, out.success, out.diverged, out.wall_time, include_rotor_inertia,
                            sampled=sample is not None)


def loop_check(policy: Any, result: RobustnessResult, per_category: int = 2) -> dict[str, Any]:
    """Step ``per_category`` runs of each category of ``result`` one at a time
    (:func:`simulate_one`: the same loop on one row, a Python loop per run) and compare their
    successes with the batched ones. Returns ``same_success``, ``loop_runs``, ``loop_s``, ``loop_per_run_ms``,
    ``batched_per_run_ms``, ``loop_estimate_full_s`` (the loop's time per run of each category
    times its runs, summed) and ``ratio`` (that estimate over the batched wall time)."""

    policy = as_policy(policy)
    rows = sample_rows(result.runs, per_category)
    per_cat: dict[str, list[float]] = {}
    same = True
    for i in rows:
        one = simulate_one(policy, result.runs[i])
        same &= bool(one.success[0] == result.success[i])
        per_cat.setdefault(result.runs[i].category, []).append(one.wall_time)
    loop_s = float(sum(sum(v) for v in per_cat.values()))
    counts = {c: sum(r.category == c for r in result.runs) for c in per_cat}
    estimate = float(sum(np.mean(v) * counts[c] for c, v in per_cat.items()))
    return {"same_success": same, "loop_runs": len(rows), "loop_s": loop_s,
            "loop_per_run_ms": 1e3 * loop_s / len(rows), "runs": len(result.runs),
            "batched_s": result.wall_time, "batched_per_run_ms": 1e3 * result.wall_time / len(result.runs),
            "loop_estimate_full_s": estimate, "ratio": estimate / result.wall_time if result.wall_time > 0 else None}


def simulation_benchmark(policy: Any, params: RealAIGymParams = LEADERBOARD) -> dict[str, Any]:
    """RealAIGym's simulation leaderboard v2 of ``policy``: the 10 s swing-up recorded and
    scored as their ``leaderboard_scores`` scores it. Returns the criteria, ``success``,
    ``score_v2`` (simulation normalisers), ``score_v2_real_hardware``, ``score_v1`` and the
    trajectory ``t (N,)``, ``x (N, 4)``, ``u (N, 2)`` (their coordinates, cut to ``N`` samples
    like their CSV writer, which truncates every column to the shortest, the ``N`` torques)."""
    run = Run(category="simulation", level=0.0, params=params)
    out = simulate(policy, [run], record=True)
    n = out.u.shape[1]
    t, x, u = out.t[:n], out.x[0, :n], out.u[0]
    if out.diverged[0]:
        res = {k: float("nan") for k in scoring.CRITERIA}
        res.update(success=0.0, score_v2=0.0, score_v2_real_hardware=0.0, score_v1=0.0)
    else:
        res = scoring.score_trajectory(t, x, u, (params.l1, params.l2), t_final=T_FINAL)
        res["score_v2"] = res.pop("score_v2_simulation")
    res.update(t=t, x=x, u=u, diverged=bool(out.diverged[0]), wall_time_s=out.wall_time)
    return res


def make_policy(spec: Any) -> Any:
    """``spec``'s policy for RealAIGym's pendubot (any spec of :func:`pendubot_gym.policies.spec.
    load_policy`: ``"reference"``, a model or controller folder, ``"hybrid:<folder>"``, ...), built
    on the project's ``dfki_c1`` plant (6 N m, 2 ms, frictionless) with that plant's reference
    design."""
    return PLANTS["dfki_c1"].policy(spec)


def evaluate_folder(folder: str | Path, seeds: Sequence[int], log: Any = None) -> dict[str, Any]:
    """The ``evaluation.json`` of a shipped controller folder: RealAIGym's simulation leaderboard v2
    (its scalar results) and the robustness leaderboard v2 at each noise seed of ``seeds`` (scores,
    runs, whether the rotor-inertia category ran), with the overall score's mean and minimum over
    the seeds; ``log(seed, overall)`` after each seed when given."""
    policy = make_policy(str(folder))
    sim = simulation_benchmark(policy)
    evaluation: dict[str, Any] = {
        "command": f"python scripts/realaigym.py benchmark {folder}",
        "simulation_v2": {k: float(v) for k, v in sim.items() if not isinstance(v, np.ndarray)},
        "robustness_v2": {}}
    overall = []
    for seed in seeds:
        rob = robustness_benchmark(policy, seed=seed)
        scores = rob.scores()
        evaluation["robustness_v2"][f"seed_{seed}"] = {"scores": scores, "runs": len(rob.runs),
                                                      "include_rotor_inertia": rob.include_rotor_inertia}
        overall.append(scores["overall"])
        if log is not None:
            log(seed, scores["overall"])
    if overall:
        evaluation["robustness_v2"]["overall_mean"] = float(np.mean(overall))
        evaluation["robustness_v2"]["overall_min"] = float(np.min(overall))
    return evaluation
