"""The comparison protocol: every run batched, one ``predict`` per step on the whole batch.

A *plant* (:data:`PLANTS`) fixes the env id and kwargs, the episode length and the success rule;
:func:`build_categories` lists the protocol's categories for it, each a list of runs (a level,
a seed, per-run reset options, the env kwargs and the sensor/actuator perturbation the run
needs). :func:`run_categories` steps all runs of several categories together (the compare runs
the seven robustness categories as one batch), :func:`run_category` those of one:

* runs that differ only in what the batched env can vary per sub-env (model parameters,
  friction, torque pulses, seeds: ``reset_subenvs`` options) share one
  :class:`~pendubot_gym.vector_env.PendubotVectorEnv`;
* velocity noise, torque noise, torque response and delay are applied per run around the env
  (:class:`Perturbation`, the env's formulas), so runs with different levels share it too;
* runs that need a different *constructor* argument (or the friction randomisation) get a
  batched env of their own, and the envs of a batch are stepped in lockstep: the policy still
  sees the whole batch as one ``(B, 6)`` array and is called once per step.

A run's outcome does not depend on the batch it is in (tested for the reference policy): its
seed, options and noise draws are its own, and the kernel gives each row the numbers of the
single env. A neural policy's batched matrix products can differ in the last bits with the batch
size, so its runs may differ that much between batch compositions (the tables are still a
function of the seed and the budget).

Categories (RealAIGym's robustness v2 as far as the env supports it, anchors.md):

1. ``nominal``: swing-up from hanging on the plant, ``episodes`` seeded runs;
2. ``friction_randomized``: the plant with the ``Randomized`` id's friction draw
   (every shoulder coefficient x log-uniform [0.5, 2]), ``episodes`` runs (>= 100 by default);
3. robustness: ``model`` (m1 lc1 [their m1 r1], I1, m2 lc2, m2 at fixed m2 lc2, I2, each scaled
   0.75-1.25 in the plant only), ``friction`` (the paper-like law on the shoulder scaled 0-2:
   all terms, Stribeck ``g1``, Coulomb ``g4``, viscous ``g6``; the elbow given 0-0.2 of it),
   ``velocity_noise`` (sigma 0-0.5 rad/s on both measured speeds, ``repeats`` per level, a level
   passes above 50 %), ``torque_noise`` (sigma 0-1.1 N m, same rule), ``torque_response``
   (k 0.1-1.9; RealAIGym goes to 2.0, our first-order response must stay in (0, 2)), ``delay``
   (0-0.04 s in whole control steps: 5 distinct levels at 10 ms, 21 at 2 ms), ``pulses``
   (``pulse_runs`` runs of 3 pulses per joint, at least 1 s apart, amplitude 0.5-5 N m with a
   random sign; RealAIGym's pulses are Gaussians of width sigma 0.05-0.1 s, ours are rectangles of
   the same impulse, duration ``sqrt(2 pi) sigma``).

Scores: a category's ``success`` is its fraction of successful runs; its ``score`` follows v2
(the fraction of passing levels for the two noise categories, the run fraction otherwise); the
robustness score is the mean of the seven robustness categories (``score_v2_six`` leaves out our
friction category). Success is :func:`agents.rollout.success_and_time`: the full episode without
divergence and the true state in the env's ``upright_region`` for the last ``hold`` seconds
(eom2015: the paper's switching region in the angles with 1 rad/s speed bounds, for 2 s; dfki_c1:
RealAIGym's box (0.35, 0.35, 1.0, 1.0) on the final state only, their rule).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

import pendubot_gym  # noqa: F401  (registers the ids)
from pendubot_gym.evaluation import metrics as mx
from pendubot_gym.friction import PAPER_LIKE

__all__ = [
    "Plant",
    "PLANTS",
    "Run",
    "Category",
    "CategoryResult",
    "build_categories",
    "run_category",
    "run_categories",
    "run_loop",
    "load_compare_policy",
    "evaluate_policy",
    "ROBUSTNESS",
]

#: The robustness categories, in report order; the first six are RealAIGym v2's.
ROBUSTNESS = ("model", "velocity_noise", "torque_noise", "torque_response", "delay", "pulses", "friction")
V2_SIX = ROBUSTNESS[:6]
NOISE_CATEGORIES = ("velocity_noise", "torque_noise")


@dataclass(frozen=True)
class Plant:
    """What the protocol runs on: env id, kwargs, episode length and success rule."""

    name: str
    env_id: str
    env_kwargs: dict[str, Any]
    duration: float  # s
    hold: float  # s upright at the end; 0 = the final state only
    #: ReferencePolicy settings on this plant: ``"design"`` names a block of configs/reference.yaml
    #: (default: its default_design, tuned on eom2015); any other key is deep-merged as overrides.
    reference_overrides: dict[str, Any] = field(default_factory=dict)

    @property
    def control_dt(self) -> float:
        return float(self.env_kwargs.get("control_dt", 0.01))

    @property
    def n_steps(self) -> int:
        return int(round(self.duration / self.control_dt))


PLANTS: dict[str, Plant] = {
    # Our paper's rig at the env defaults (10 ms control, 1 ms RK4). Success box: the paper's
    # switching region in the angles (0.35, 0.4 rad) with RealAIGym's speed bounds (1 rad/s), held
    # for the last 2 s. The switching region's own 0.3 rad/s would score the velocity jitter of a
    # balanced arm under torque or sensor noise as a failure (0.055 N m of torque noise: angles
    # within 2 mrad of upright, speeds to 0.2-0.5 rad/s).
    "eom2015": Plant("eom2015", "pendubot_gym/PendubotSwingUp-v0", {"upright_region": (0.35, 0.4, 1.0, 1.0)},
                     10.0, 2.0),
    # RealAIGym's pendubot C.1 model 1.0: 6 N m, 2 ms, one RK4 step per control step, 10 s, their
    # success box on the final state, friction off (as on their leaderboards), start at rest.
    "dfki_c1": Plant(
        "dfki_c1",
        "pendubot_gym/PendubotSwingUp-v0",
        {"params": "dfki_c1", "torque_limit": 6.0, "control_dt": 0.002, "sim_dt": 0.002,
         "upright_region": (0.35, 0.35, 1.0, 1.0), "friction": "none", "init_noise": 0.0},
        10.0,
        0.0,
        # eom2015's gains break the KD / KE > 2 th1 (th4 + th5) = 0.436 bound here: the reference
        # uses the design tuned for this plant (swing-up gains, hold prediction, supervisor).
        {"design": "dfki_c1"},
    ),
}


@dataclass
class Run:
    """One episode of a category."""

    level: float
    seed: int
    sub: str = ""  # sub-parameter (model/friction categories)
    options: dict[str, Any] | None = None  # reset options of this run
    env_kwargs: dict[str, Any] = field(default_factory=dict)  # constructor kwargs (one env per distinct value)
    perturb: dict[str, float] = field(default_factory=dict)  # per-run sensor/actuator realism (see Perturbation)


@dataclass
class Category:
    name: str
    label: str  # x-axis label of its plot
    runs: list[Run]
    randomize: bool = False  # use the Randomized id's friction draw


# -- the categories ---------------------------------------------------------------------------------


def _scaled_params(plant: Plant, name: str, s: float) -> dict[str, Any]:
    """Plant parameters with one lumped quantity scaled by ``s``; our inertias are about the
    centres of mass and are held (RealAIGym holds theirs about the joints). ``l2`` (drawing, tip
    height) is kept, raised to ``lc2`` when the centre of mass would leave the link."""
    from pendubot_gym.params import resolve_params

    preset = plant.env_kwargs.get("params", "eom2015")
    p = resolve_params(preset)
    changes = {
        "m1 lc1": {"m1": p.m1 * s},
        "I1": {"I1": p.I1 * s},
        "m2 lc2": {"lc2": p.lc2 * s},
        "m2": {"m2": p.m2 * s, "lc2": p.lc2 / s},  # m2 alone: m2 lc2 kept, as in RealAIGym's lumped set
        "I2": {"I2": p.I2 * s},
    }[name]
    changes["l2"] = max(p.l2, changes.get("lc2", p.lc2))
    return {"preset": preset, **changes}


def _friction_option(name: str, s: float) -> dict[str, Any]:
    base = np.array(PAPER_LIKE)
    if name == "elbow (all)":
        return {"actuated": tuple(base), "unactuated": tuple(base * s)}
    g = base.copy()
    idx = {"shoulder (all)": [0, 3, 5], "Stribeck g1": [0], "Coulomb g4": [3], "viscous g6": [5]}[name]
    g[idx] *= s
    return {"actuated": tuple(g), "unactuated": None}


def random_pulses(rng: np.random.Generator, duration: float, per_joint: int = 3, min_gap: float = 1.0,
                  sigma: tuple[float, float] = (0.05, 0.1), amplitude: tuple[float, float] = (0.5, 5.0)
                  ) -> list[tuple[float, float, float, float]]:
    """RealAIGym-like perturbations as our rectangular pulses: ``per_joint`` pulses on each joint,
    starts at least ``min_gap`` s apart, width ``sqrt(2 pi) sigma`` (the impulse of their Gaussian)."""
    pulses = []
    for joint in (0, 1):
        for _ in range(1000):
            starts = np.sort(rng.uniform(0.0, duration - 0.3, per_joint))
            if np.all(np.diff(starts) >= min_gap):
                break
        for t0 in starts:
            width = math.sqrt(2 * math.pi) * rng.uniform(*sigma)
            amp = rng.uniform(*amplitude) * rng.choice([-1.0, 1.0])
            pulses.append((float(t0), float(width), amp if joint == 0 else 0.0, amp if joint == 1 else 0.0))
    return pulses


def build_categories(plant: Plant, episodes: int = 100, levels: int = 21, repeats: int = 10, pulse_runs: int = 50,
                     seed: int = 0, only: Sequence[str] | None = None) -> list[Category]:
    """The protocol's categories for ``plant`` (see the module docstring). Category ``c`` uses
    seeds ``seed + 10000 c + i``, so every table is a function of ``seed`` and the budget."""
    cats: list[Category] = []

    def base(c: int) -> int:
        return seed + 10000 * c

    cats.append(Category("nominal", "", [Run(0.0, base(0) + i) for i in range(episodes)]))
    cats.append(Category("friction_randomized", "", [Run(0.0, base(1) + i) for i in range(episodes)], randomize=True))
    scale = np.linspace(0.75, 1.25, levels)
    runs = [Run(float(s), base(2) + j, name, {"params": _scaled_params(plant, name, float(s))})
            for name in ("m1 lc1", "I1", "m2 lc2", "m2", "I2") for j, s in enumerate(scale)]
    cats.append(Category("model", "parameter scale", runs))
    runs = []
    for i, sigma in enumerate(np.linspace(0.0, 0.5, levels)):
        runs += [Run(float(sigma), base(3) + repeats * i + r, perturb={"velocity_noise": float(sigma)})
                 for r in range(repeats)]
    cats.append(Category("velocity_noise", "velocity noise sigma (rad/s)", runs))
    runs = []
    for i, sigma in enumerate(np.linspace(0.0, 1.1, levels)):
        runs += [Run(float(sigma), base(4) + repeats * i + r, perturb={"torque_noise": float(sigma)})
                 for r in range(repeats)]
    cats.append(Category("torque_noise", "torque noise sigma (N m)", runs))
    runs = [Run(float(k), base(5) + i, perturb={"torque_response": float(k)})
            for i, k in enumerate(np.linspace(0.1, 1.9, levels))]
    cats.append(Category("torque_response", "torque response k", runs))
    steps = sorted({int(round(d / plant.control_dt)) for d in np.linspace(0.0, 0.04, levels)})
    runs = [Run(d * plant.control_dt, base(6) + i, perturb={"delay": d}) for i, d in enumerate(steps)]
    cats.append(Category("delay", "delay (s)", runs))
    runs = []
    for i in range(pulse_runs):
        pulses = random_pulses(np.random.default_rng(base(7) + i), plant.duration)
        level = max(abs(p[2]) + abs(p[3]) for p in pulses)
        runs.append(Run(level, base(7) + i, "", {"torque_pulses": pulses}))
    cats.append(Category("pulses", "largest pulse amplitude (N m)", runs))
    runs = []
    for name, top in (("shoulder (all)", 2.0), ("Stribeck g1", 2.0), ("Coulomb g4", 2.0), ("viscous g6", 2.0),
                      ("elbow (all)", 0.2)):
        runs += [Run(float(s), base(8) + j, name, {"friction": _friction_option(name, float(s))})
                 for j, s in enumerate(np.linspace(0.0, top, levels))]
    cats.append(Category("friction", "scale of the paper-like friction law", runs))
    if only is not None:
        cats = [c for c in cats if c.name in only]
    return cats


# -- running ----------------------------------------------------------------------------------------


@dataclass
class CategoryResult:
    """Per-run outcome of one category (rows in the order of ``category.runs``)."""

    name: str
    runs: list[Run]
    success: np.ndarray  # (B,) bool
    time_to_balance: np.ndarray  # (B,) s, NaN for failures
    diverged: np.ndarray  # (B,) bool
    metrics: dict[str, np.ndarray]  # per-run metrics (B,) (limit cycle: (B, 2))
    wall_time: float
    env_steps: int
    states: np.ndarray | None = None  # (B, T + 1, 4) kept for a few rows only
    torque: np.ndarray | None = None  # (B, T + 1)
    t: np.ndarray | None = None

    def level_table(self, pass_fraction: float | None = None) -> list[dict[str, Any]]:
        """Success per (sub-parameter, level)."""
        keys: dict[tuple[str, float], list[int]] = {}
        for i, r in enumerate(self.runs):
            keys.setdefault((r.sub, round(r.level, 12)), []).append(i)
        rows = []
        for (sub, level), idx in keys.items():
            frac = float(self.success[idx].mean())
            row = {"sub": sub, "level": level, "runs": len(idx), "success": frac}
            if pass_fraction is not None:
                row["passed"] = frac > pass_fraction
            rows.append(row)
        return rows

    def score(self) -> float:
        if self.name in NOISE_CATEGORIES:
            rows = self.level_table(0.5)
            return float(np.mean([r["passed"] for r in rows]))
        return float(self.success.mean())


def _hold_steps(plant: Plant) -> float:
    return plant.hold if plant.hold > 0 else plant.control_dt


class Perturbation:
    """Per-run sensor and actuator realism around one batched env, with the env's own formulas
    (``PendubotVectorEnv.step``), so that runs with different levels share one env:

    * ``torque_response`` k: ``tau += k (tau_cmd - tau)`` per control step from ``tau = 0``;
    * ``torque_noise`` sigma (N m): ``tau = clip(tau + sigma n, -limit, limit)``;
    * ``velocity_noise`` sigma (rad/s): added to both measured speeds of the observation;
    * ``delay`` d (control steps): the policy sees the observation of ``d`` steps ago (the first
      one until then).

    The normals are drawn ahead per run from ``default_rng([seed, 1])``, so a run's noise does not
    depend on the batch it runs in (the one-env-at-a-time loop draws the same numbers).
    """

    def __init__(self, runs: Sequence[Run], n_steps: int, limit: float) -> None:
        b = len(runs)
        self.limit = float(limit)

        def column(key: str, default: float) -> np.ndarray:
            return np.array([float(r.perturb.get(key, default)) for r in runs])

        self.k = column("torque_response", 1.0)
        self.sig_tau = column("torque_noise", 0.0)
        self.sig_v = column("velocity_noise", 0.0)
        self.delay = column("delay", 0).astype(int)
        self.active = bool(np.any(self.k != 1.0) or self.sig_tau.any() or self.sig_v.any() or self.delay.any())
        noisy = (self.sig_tau != 0.0) | (self.sig_v != 0.0)
        self.normals = None
        if noisy.any():
            # draws only for the runs that use them (the others' noise terms are zero anyway)
            self.normals = np.zeros((b, n_steps, 3))
            for i in np.flatnonzero(noisy):
                self.normals[i] = np.random.default_rng([runs[i].seed, 1]).standard_normal((n_steps, 3))
        self.tau = np.zeros(b)
        self.k_step = 0
        d = int(self.delay.max()) + 1 if b else 1
        self.history = np.zeros((d, b, 6))  # a ring: row (head - j) % d is the observation of j steps ago
        self.head = 0
        self.late = np.flatnonzero(self.delay > 0)  # the rows that see an old observation

    def start(self, obs: np.ndarray) -> np.ndarray:
        """The first observation; fills the delay line."""
        obs = self._noisy(obs)
        self.history[:] = obs
        return obs.copy()

    def _noisy(self, obs: np.ndarray) -> np.ndarray:
        if self.normals is not None and self.sig_v.any():
            obs = obs.copy()
            obs[:, 4:6] += self.sig_v[:, None] * self.normals[:, self.k_step, 1:3]
        return obs

    def action(self, a: np.ndarray) -> np.ndarray:
        """The normalised action to send for the policy's ``a`` ``(B,)``."""
        cmd = np.clip(a, -1.0, 1.0) * self.limit
        self.tau = np.where(self.k == 1.0, cmd, self.tau + self.k * (cmd - self.tau))
        tau = self.tau
        if self.normals is not None and self.sig_tau.any():
            tau = np.clip(tau + self.sig_tau * self.normals[:, self.k_step, 0], -self.limit, self.limit)
        return tau / self.limit

    def observe(self, obs: np.ndarray) -> np.ndarray:
        """What the policy sees after a step that returned ``obs``."""
        self.k_step += 1
        if self.normals is not None and self.k_step < self.normals.shape[1]:
            obs = self._noisy(obs)
        d = self.history.shape[0]
        if d == 1:
            return obs.copy()
        self.head = (self.head + 1) % d
        self.history[self.head] = obs
        seen = obs.copy()
        late = self.late
        seen[late] = self.history[(self.head - self.delay[late]) % d, late]
        return seen


def _make_env(plant: Plant, n: int, kwargs: dict[str, Any], randomize: bool, n_steps: int,
              parallel: bool | None = False):
    kw = {**plant.env_kwargs, **kwargs}
    if randomize:
        kw["randomize"] = True
        if kw.get("friction") == "none":
            kw.pop("friction")  # randomise around the paper-like law, as the Randomized ids do
    return gym.make_vec(plant.env_id, num_envs=n, vectorization_mode="vector_entry_point",
                        max_episode_steps=n_steps, parallel=parallel, **kw)


def _limit(plant: Plant) -> float:
    return float(plant.env_kwargs.get("torque_limit", 5.0))


def run_category(policy: Any, category: Category, plant: Plant, n_steps: int | None = None, keep: int = 1,
                 progress: bool | str = False, parallel: bool | None = False) -> CategoryResult:
    """Every run of ``category`` in one batch: :func:`run_categories` of that one category."""
    return run_categories(policy, [category], plant, n_steps, keep, progress, parallel)[category.name]


def run_categories(policy: Any, categories: Sequence[Category], plant: Plant, n_steps: int | None = None,
                   keep: int = 1, progress: bool | str = False, parallel: bool | None = False
                   ) -> dict[str, CategoryResult]:
    """Every run of all ``categories`` stepped together as one batch, one ``policy.predict`` per
    step on the whole ``(B, 6)`` batch: one batched env per distinct constructor kwargs (and
    friction randomisation), stepped in lockstep. ``keep`` rows (the first ones of each category)
    keep their trajectories. Each category's ``wall_time`` is its share (by runs) of the batch's.

    ``parallel`` goes to the batched envs: ``False`` (default) steps serially; ``None`` lets each
    env measure and choose (threads win on idle cores). Results are the same bit for bit, and a
    run's outcome does not depend on the batch it is in (its seed, options and perturbation
    draws are its own; for neural policies up to the last bits of batched matrix products)."""
    from agents.policy import as_policy

    policy = as_policy(policy)
    n_steps = plant.n_steps if n_steps is None else int(n_steps)
    dt = plant.control_dt
    runs = [r for c in categories for r in c.runs]
    randomize = [c.randomize for c in categories for _ in c.runs]
    B = len(runs)
    groups: dict[str, tuple[dict[str, Any], bool, list[int]]] = {}
    for i, r in enumerate(runs):
        key = repr((randomize[i], sorted(r.env_kwargs.items())))
        groups.setdefault(key, (r.env_kwargs, randomize[i], []))[2].append(i)
    t0 = time.perf_counter()
    envs, l1, l2 = [], np.empty(B), np.empty(B)
    obs = np.empty((B, 6))
    states = np.empty((B, n_steps + 1, 4))
    torque = np.zeros((B, n_steps + 1))
    upright = np.zeros((B, n_steps), dtype=bool)
    diverged = np.zeros(B, dtype=bool)
    for kwargs, rand, rows in groups.values():
        env = _make_env(plant, len(rows), kwargs, rand, n_steps, parallel)
        seeds = [runs[i].seed for i in rows]
        opts = [runs[i].options for i in rows]
        if any(o for o in opts):  # one reset with each run's seed and options
            env.reset_subenvs(np.arange(len(rows)), seeds, opts)
        else:
            env.reset(seed=seeds)
        rows = np.asarray(rows)
        obs[rows] = env.observations[:, :6]
        states[rows, 0] = env.state
        for j, p in enumerate(env.params):
            l1[rows[j]], l2[rows[j]] = p.l1, p.l2
        envs.append((env, rows))
    single = len(envs) == 1
    pert = Perturbation(runs, n_steps, _limit(plant))
    seen = pert.start(obs) if pert.active else obs
    policy.reset()
    state, start = None, np.ones(B, dtype=bool)
    bar = None
    if progress:
        from tqdm.auto import tqdm

        desc = progress if isinstance(progress, str) else ", ".join(c.name for c in categories)
        bar = tqdm(total=n_steps, desc=f"{desc} ({B} runs)", leave=False, unit="step", mininterval=0.5)
    try:
        for k in range(n_steps):
            action, state = policy.predict(seen, state=state, episode_start=start, deterministic=True)
            start = np.zeros(B, dtype=bool)
            action = np.asarray(action, dtype=np.float64).reshape(B)
            if pert.active:
                action = pert.action(action)
            action = action.astype(np.float32).reshape(B, 1)
            for env, rows in envs:
                o, _, _, _, info = env.step(action if single else action[rows])
                if single:
                    obs[:] = o[:, :6]
                    states[:, k + 1] = info["state"]
                    torque[:, k] = info["torque"]
                    upright[:, k] = info["upright"]
                    diverged |= info["diverged"]
                else:
                    obs[rows] = o[:, :6]
                    states[rows, k + 1] = info["state"]
                    torque[rows, k] = info["torque"]
                    upright[rows, k] = info["upright"]
                    diverged[rows] |= info["diverged"]
            seen = pert.observe(obs) if pert.active else obs
            if bar is not None:
                bar.update(1)
    finally:
        if bar is not None:
            bar.close()
        for env, _ in envs:
            env.close()
    torque[:, -1] = torque[:, -2]
    wall = time.perf_counter() - t0
    out, lo = {}, 0
    for c in categories:
        rows = slice(lo, lo + len(c.runs))
        lo += len(c.runs)
        out[c.name] = _score(c, plant, states[rows], torque[rows], upright[rows], diverged[rows], l1[rows], l2[rows],
                             dt, wall * len(c.runs) / max(B, 1), len(c.runs) * n_steps, keep)
    return out


def _score(category: Category, plant: Plant, states, torque, upright, diverged, l1, l2, dt, wall, env_steps,
           keep) -> CategoryResult:
    from agents.rollout import Rollout, success_and_time

    B, n_steps = upright.shape
    rollout = Rollout(dt, [r.seed for r in category.runs], upright, np.full(B, n_steps), diverged,
                      np.zeros((B, 2, 6)))
    success, t_bal = success_and_time(rollout, hold=_hold_steps(plant))
    t = dt * np.arange(n_steps + 1)
    x = np.where(diverged[:, None, None], np.nan, states)
    crit = {
        "swing_up_time": mx.swing_up_time(t, x, l1[:, None], l2[:, None]),
        "energy": mx.energy(x, torque),
        "torque_cost": mx.torque_cost(t, torque),
        "torque_smoothness": mx.torque_smoothness(torque),
        "velocity_cost": mx.velocity_cost(t, x),
    }
    metrics = {
        "time_to_balance": t_bal,
        **crit,
        "max_torque": mx.max_torque(torque),
        "integrated_torque": mx.integrated_torque(t, torque),
        "limit_cycle": mx.limit_cycle_amplitude(t, x),
        "v2_score": mx.v2_score(success, crit),
    }
    keep = min(keep, B)
    return CategoryResult(category.name, category.runs, success, t_bal, diverged, metrics, wall, env_steps,
                          states[:keep].copy(), torque[:keep].copy(), t)


def run_loop(policy: Any, category: Category, plant: Plant, rows: Sequence[int], n_steps: int | None = None
             ) -> tuple[np.ndarray, float]:
    """The same runs stepped one env at a time in a Python loop (``gym.make``, one ``predict`` per
    env and step, the same per-run perturbations): ``(success (len(rows),), wall time s)``. The
    speed-up baseline."""
    from agents.policy import as_policy
    from agents.rollout import Rollout, success_and_time

    policy = as_policy(policy)
    n_steps = plant.n_steps if n_steps is None else int(n_steps)
    t0 = time.perf_counter()
    ups, div = np.zeros((len(rows), n_steps), dtype=bool), np.zeros(len(rows), dtype=bool)
    for j, i in enumerate(rows):
        run = category.runs[i]
        kw = {**plant.env_kwargs, **run.env_kwargs}
        if category.randomize:
            kw["randomize"] = True
            if kw.get("friction") == "none":
                kw.pop("friction")
        env = gym.make(plant.env_id, max_episode_steps=n_steps, **kw)
        obs, _ = env.reset(seed=run.seed, options=run.options)
        pert = Perturbation([run], n_steps, _limit(plant))
        seen = pert.start(obs[None, :6].astype(np.float64)) if pert.active else obs[None, :6]
        policy.reset()
        state, start = None, np.ones(1, dtype=bool)
        for k in range(n_steps):
            action, state = policy.predict(seen, state=state, episode_start=start, deterministic=True)
            start = np.zeros(1, dtype=bool)
            action = np.asarray(action, dtype=np.float64).reshape(1)
            if pert.active:
                action = pert.action(action)
            obs, _, terminated, _, info = env.step(action.astype(np.float32))
            seen = pert.observe(obs[None, :6].astype(np.float64)) if pert.active else obs[None, :6]
            ups[j, k] = info["upright"]
            if info["diverged"]:
                div[j] = True
            if terminated:
                break
        env.close()
    wall = time.perf_counter() - t0
    rollout = Rollout(plant.control_dt, [0] * len(rows), ups, np.full(len(rows), n_steps), div,
                      np.zeros((len(rows), 2, 6)))
    return success_and_time(rollout, hold=_hold_steps(plant))[0], wall


# -- policies ---------------------------------------------------------------------------------------


def load_compare_policy(spec: str, env: Any, reference_overrides: dict[str, Any] | None = None) -> Any:
    """:func:`agents.loader.load_policy` plus ``"reference:plain"``: the plain energy swing-up of
    [11] (``robust_swing_up=False``) with LQR balancing (no observer). ``reference_overrides``
    (a plant's) go to the reference variants built here: its ``"design"`` key as the design, the
    rest as overrides."""
    from agents.reference import ReferencePolicy

    overrides = dict(reference_overrides or {})
    design = overrides.pop("design", None)
    kw: dict[str, Any] = {"overrides": overrides} if overrides else {}
    if design is not None:
        kw["design"] = design
    if spec == "reference:plain":
        return ReferencePolicy.from_env(env, use_observer=False, robust_swing_up=False, **kw)
    if spec in ("reference", "reference:observer", "reference:lqr"):
        return ReferencePolicy.from_env(env, use_observer=spec != "reference:lqr", **kw)
    if spec.startswith("hybrid:") and kw:
        from agents.hybrid import HybridPolicy
        from agents.loader import _model

        return HybridPolicy.from_env(_model(spec[len("hybrid:"):]), env, **kw)
    from agents.loader import load_policy

    return load_policy(spec, env)


def evaluate_policy(spec: str, plant: Plant, categories: Sequence[Category], n_steps: int | None = None,
                    progress: bool = False, on_category: Callable[[str], None] | None = None,
                    parallel: bool | None = False, merge: bool = True) -> dict[str, CategoryResult]:
    """Every category for one policy spec: ``{category name: CategoryResult}``.

    ``merge`` (default): two batches, the swing-up categories (nominal, randomised friction) and
    the whole robustness benchmark (its seven categories as one batch of all their runs), so
    that the per-step cost of the policy and the env is shared by as many rows as possible.
    ``merge=False``: one batch per category. The numbers are the same either way."""
    env = gym.make(plant.env_id, **plant.env_kwargs)
    try:
        policy = load_compare_policy(spec, env, plant.reference_overrides)
    finally:
        env.close()
    if merge:
        batches = [[c for c in categories if c.name not in ROBUSTNESS], [c for c in categories if c.name in ROBUSTNESS]]
    else:
        batches = [[c] for c in categories]
    out = {}
    for batch in batches:
        if not batch:
            continue
        # one bar per batch, naming the categories stepped in it
        label = f"{spec} | " + ", ".join(c.name for c in batch) if progress else False
        out.update(run_categories(policy, batch, plant, n_steps, progress=label, parallel=parallel))
        if on_category is not None:
            for c in batch:
                on_category(c.name)
    return {c.name: out[c.name] for c in categories}


def summarize(results: dict[str, CategoryResult]) -> dict[str, Any]:
    """JSON-able numbers of one policy: per category success/score/levels, nominal metrics."""
    out: dict[str, Any] = {"categories": {}}
    for name, res in results.items():
        ok = res.success
        m = res.metrics
        mean_ok = {}
        for key, val in m.items():
            if key in ("v2_score",):
                continue
            v = val[ok]
            if key == "limit_cycle":
                mean_ok["limit_cycle_qa"] = float(np.mean(v[:, 0])) if ok.any() else None
                mean_ok["limit_cycle_qu"] = float(np.mean(v[:, 1])) if ok.any() else None
            else:
                v = v[np.isfinite(v)]
                mean_ok[key] = float(np.median(v) if key in ("time_to_balance", "swing_up_time") else np.mean(v)) \
                    if v.size else None
        out["categories"][name] = {
            "runs": int(ok.size),
            "successes": int(ok.sum()),
            "success": float(ok.mean()),
            "score": res.score(),
            "diverged": int(res.diverged.sum()),
            "v2_score_mean": float(np.mean(m["v2_score"])),
            "metrics_over_successes": mean_ok,
            "levels": res.level_table(0.5 if name in NOISE_CATEGORIES else None),
            "wall_time_s": res.wall_time,
            "env_steps": res.env_steps,
        }
    rob = [out["categories"][c]["score"] for c in ROBUSTNESS if c in out["categories"]]
    six = [out["categories"][c]["score"] for c in V2_SIX if c in out["categories"]]
    out["robustness_score"] = float(np.mean(rob)) if rob else None
    out["robustness_score_v2_six"] = float(np.mean(six)) if six else None
    return out
