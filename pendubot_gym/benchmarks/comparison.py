"""The comparison protocol: every run batched, one ``predict`` per step on the whole batch.

A *plant* (:data:`PLANTS`) fixes the env id and kwargs, the episode length and the success rule;
:func:`build_categories` lists the protocol's categories for it, each a list of runs (a level,
a seed, per-run reset options, the env kwargs and the sensor/actuator perturbation the run
needs). :func:`run_categories` steps all runs of several categories together (the compare runs
the seven robustness categories as one batch), :func:`run_category` those of one:

* runs that differ only in what the batched env can vary per sub-env (model parameters,
  friction, torque pulses, seeds: ``reset_subenvs`` options) share one
  :class:`~pendubot_gym.envs.vector_env.PendubotVectorEnv`;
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

Categories (RealAIGym's robustness v2 as far as the env supports it, docs/realaigym.md; ``Category``
holds a description in words and how it differs from RealAIGym's, for the report):

1. ``nominal``: swing-up from hanging on the plant, ``episodes`` seeded runs;
2. ``friction_randomized``: the plant with the ``Randomized`` id's friction draw
   (every shoulder coefficient x log-uniform [0.5, 2]), ``episodes`` runs (>= 100 by default);
3. robustness: ``model`` (m1 lc1 [their m1 r1], I1, m2 lc2, m2 at fixed m2 lc2, I2, each scaled
   0.75-1.25 in the plant only), ``friction`` (the paper-like law on the shoulder scaled 0-2:
   all terms, Stribeck ``g1``, Coulomb ``g4``, viscous ``g6``; on the elbow Coulomb 0-0.3 N m and
   viscous 0-0.01 N m s/rad, 11 levels of ``repeats`` runs),
   ``velocity_noise`` (sigma 0-0.5 rad/s on both measured speeds, ``repeats`` per level, a level
   passes above 50 %), ``torque_noise`` (sigma 0-1.1 N m, same rule), ``torque_response``
   (k 0.1-1.9; RealAIGym goes to 2.0, our first-order response must stay in (0, 2)), ``delay``
   (0-``plant.delay_max`` s of observation delay in steps of the plant's ``sim_dt``: when the
   control period holds several RK4 steps, the state between control steps is integrated by the
   env's own kernel from the step's start (:class:`SubstepDelay`), so that delays shorter than a
   control period exist; eom2015: 0-20 ms in 1 ms steps, dfki_c1: 0-40 ms in 2 ms steps as
   RealAIGym), ``pulses`` (``pulse_runs`` runs of 3 pulses per joint, at least 1 s apart, each
   of a random sign and an amplitude uniform in 0.1-1 of the joint's maximum
   (:func:`pulse_peaks`: RealAIGym's 5 N m scaled by the joint's inertia against their arm's,
   so that a pulse changes the joint's speed as theirs do; dfki_c1: 5 N m), all ending before
   the plant's final ``hold`` window; RealAIGym's pulses are Gaussians of width sigma
   0.05-0.1 s, ours are rectangles of the same impulse, duration ``sqrt(2 pi) sigma``);
4. ``hardware_friction``: swing-up with DFKI's identified friction of the C.1 rig on
   both joints, every coefficient x log-uniform [0.5, 2] per episode, ``episodes`` runs;
5. the balance task, for every policy that can balance (:func:`policy_tasks`): ``balance``
   (start upright +-0.05 in every coordinate, the ``Balance`` id's start, ``episodes`` runs) and
   ``balance_friction_randomized`` (the same with the randomised friction draw); a run that
   leaves the ``Balance`` id's fall limits (0.8 rad) at any step fails, as that id would end it.

Scores: a category's ``success`` is its fraction of successful runs; its ``score`` follows v2
(the fraction of passing levels for the two noise categories, the run fraction otherwise); the
robustness score is the mean of the seven robustness categories (``score_v2_six`` leaves out our
friction category). Success is :func:`pendubot_gym.rollout.loop.success_and_time`: the full episode without
divergence and the true state in the env's ``upright_region`` for the last ``hold`` seconds
(eom2015: the paper's switching region in the angles with 1 rad/s speed bounds, for 2 s; dfki_c1:
RealAIGym's box (0.35, 0.35, 1.0, 1.0) on the final state only, their rule).
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

from agents.policy import Policy
from pendubot_gym.benchmarks.comparison_results import CategoryDescription, CategorySummary, LevelSummary, PolicySummary
from pendubot_gym.benchmarks.plants import ELBOW_LEVELS, ELBOW_SWEEPS, PLANT_ENVS, friction_option
from pendubot_gym.dynamics import kernel
from pendubot_gym.dynamics.friction import atan_law_coefficients
from pendubot_gym.dynamics.kernel import NP
from pendubot_gym.dynamics.params import resolve_params
from pendubot_gym.envs.env import observe_batch
from pendubot_gym.envs.realism import Actuator, DelayLine
from pendubot_gym.envs.registry import ENV_IDS
from pendubot_gym.envs.task import DEFAULT_UPRIGHT_REGION
from pendubot_gym.policies.grammar import PolicySpec, parse_spec
from pendubot_gym.policies.search import record_file
from pendubot_gym.policies.spec import load_policy
from pendubot_gym.rollout import metrics as mx
from pendubot_gym.rollout.batch import BatchedRows, LockstepEnvs
from pendubot_gym.rollout.loop import Rollout, run_batch, success_and_time

__all__ = [
    "Plant",
    "PLANTS",
    "Run",
    "Category",
    "CategoryResult",
    "build_categories",
    "policy_tasks",
    "describe_category",
    "pulse_peaks",
    "random_pulses",
    "SubstepDelay",
    "RowModels",
    "run_category",
    "run_categories",
    "run_loop",
    "PerturbedBatch",
    "evaluate_policy",
    "summarize",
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
    #: the largest observation delay of the ``delay`` category (s)
    delay_max: float = 0.04

    @property
    def control_dt(self) -> float:
        return float(self.env_kwargs.get("control_dt", 0.01))

    @property
    def sim_dt(self) -> float:
        """The RK4 step (s), the resolution of the ``delay`` category."""
        return float(self.env_kwargs.get("sim_dt", 0.001))

    @property
    def substeps(self) -> int:
        """RK4 steps per control period when they divide it exactly (eom2015: 10), else 1."""
        m = int(round(self.control_dt / self.sim_dt))
        return m if m > 1 and abs(m * self.sim_dt - self.control_dt) < 1e-12 else 1

    def describe(self, duration: float | None = None) -> str:
        """The plant and the success rule in words (for the report's header)."""

        kw = self.env_kwargs
        preset = kw.get("params", "eom2015")
        p = resolve_params(preset)
        region = kw.get("upright_region", (0.35, 0.4, 0.3, 0.3))
        fric = kw.get("friction")
        fric_words = ("no friction on either joint" if fric == "none" else
                      "the paper-like friction law (7) on the shoulder, none on the elbow")
        noise = kw.get("init_noise")
        start = ("hanging at rest exactly" if noise is not None and not np.any(noise) else
                 "hanging, each coordinate perturbed uniformly by up to 0.05 (rad, rad/s)")
        duration = self.duration if duration is None else duration
        hold = (f"for the last {self.hold:g} s of the episode" if self.hold > 0
                else "at the final step (RealAIGym's rule)")
        return (f"Plant `{self.name}`: the `{preset}` arm (link 1 {p.l1:g} m, {p.m1:g} kg; link 2 centre of mass "
                f"{p.lc2:g} m, {p.m2:g} kg), shoulder torque limit {float(kw.get('torque_limit', 5.0)):g} N m, "
                f"{fric_words}, env `{self.env_id}`. Episodes of {duration:g} s; the policy acts every "
                f"{1e3 * self.control_dt:g} ms and the plant is integrated by RK4 in steps of "
                f"{1e3 * self.sim_dt:g} ms. Swing-up runs start {start}. A run succeeds when it does not "
                f"diverge and the true state stays within {region[0]:g} rad of upright in qa, {region[1]:g} rad "
                f"in qu and {region[2]:g} / {region[3]:g} rad/s in the two speeds {hold}.")

    @property
    def n_steps(self) -> int:
        return int(round(self.duration / self.control_dt))

    def policy(self, spec: str | PolicySpec | Any) -> Policy:
        """``spec``'s policy on this plant: :func:`pendubot_gym.policies.spec.load_policy` on an env
        of the plant, with the plant's reference settings (``reference_overrides``)."""
        env = gym.make(self.env_id, **self.env_kwargs)
        try:
            return load_policy(spec, env, self.reference_overrides)
        finally:
            env.close()


PLANTS: dict[str, Plant] = {
    # Success box of eom2015: the paper's switching region in the angles (0.35, 0.4 rad) with
    # RealAIGym's speed bounds (1 rad/s), held for the last 2 s. The switching region's own 0.3 rad/s
    # would score the velocity jitter of a balanced arm under torque or sensor noise as a failure
    # (0.055 N m of torque noise: angles within 2 mrad of upright, speeds to 0.2-0.5 rad/s).
    # Delays: every policy here fails one control period (10 ms) of delay and passes up to 4-7 ms,
    # so the sweep stops at two periods (RealAIGym's 0-40 ms would be all failures past 8 ms).
    "eom2015": Plant("eom2015", *PLANT_ENVS["eom2015"], 10.0, 2.0, delay_max=0.02),
    # RealAIGym's C.1: 10 s, their success box on the final state. eom2015's gains break the
    # KD / KE > 2 th1 (th4 + th5) = 0.436 bound here: the reference uses the design tuned for this
    # plant (swing-up gains, hold prediction, supervisor).
    "dfki_c1": Plant("dfki_c1", *PLANT_ENVS["dfki_c1"], 10.0, 0.0, {"design": "dfki_c1"}),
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
    task: str = "swing_up"  # "swing_up" or "balance": which policies run it (policy_tasks)
    description: str = ""  # what the category varies, in words (the report's categories table)
    realaigym: str = ""  # how it differs from RealAIGym's v2 category ("" when it has none)
    random_levels: bool = False  # each run draws its own level (pulses): no fixed levels


# -- the categories ---------------------------------------------------------------------------------


def _scaled_params(plant: Plant, name: str, s: float) -> dict[str, Any]:
    """Plant parameters with one lumped quantity scaled by ``s``; our inertias are about the
    centres of mass and are held (RealAIGym holds theirs about the joints). ``l2`` (drawing, tip
    height) is kept, raised to ``lc2`` when the centre of mass would leave the link."""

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


#: DFKI's identified friction of the C.1 rig, ``b v + cf atan(100 v)`` with ``cf = 0.16 / 0.12 N m``,
#: ``b = 1e-3 N m s`` (:func:`pendubot_gym.dynamics.friction.atan_law_coefficients`): the ``hardware_friction``
#: category's law on both joints.
C1_FRICTION: dict[str, tuple[float, ...]] = {
    joint: tuple(float(v) for v in atan_law_coefficients(1e-3, cf))
    for joint, cf in (("actuated", 0.16), ("unactuated", 0.12))
}
#: RealAIGym's largest pulse (N m, on either joint of their pendubot C.1) and the arm it is meant for
REALAIGYM_PULSE_MAX = 5.0
REALAIGYM_ARM = "dfki_c1"


def _joint_inertias(params: Any) -> tuple[float, float]:
    """Inertia a pulse on each joint accelerates (kg m^2): the whole arm stretched about the
    shoulder (``th1 + th2 + 2 th3``) and link 2 about the elbow (``th2``)."""

    th = resolve_params(params).theta
    return float(th[0] + th[1] + 2 * th[2]), float(th[1])


def pulse_peaks(plant: Plant) -> tuple[float, float]:
    """Largest pulse amplitude on the shoulder and on the elbow (N m): RealAIGym's 5 N m scaled by
    each joint's inertia against their arm's, so that the same fraction of it changes the joint's
    speed by as much as their pulse does on their arm (dfki_c1: 5 N m on both; eom2015: 1.36 and
    0.469 N m)."""
    ours = _joint_inertias(plant.env_kwargs.get("params", "eom2015"))
    theirs = _joint_inertias(REALAIGYM_ARM)
    return tuple(REALAIGYM_PULSE_MAX * a / b for a, b in zip(ours, theirs, strict=True))  # type: ignore[return-value]


def random_pulses(rng: np.random.Generator, duration: float, per_joint: int = 3, min_gap: float = 1.0,
                  sigma: tuple[float, float] = (0.05, 0.1), peaks: tuple[float, float] = (5.0, 5.0),
                  latest: float | None = None) -> list[tuple[float, float, float, float]]:
    """RealAIGym-like perturbations as our rectangular pulses ``(t_start s, duration s, tau_a, tau_u
    N m)``: ``per_joint`` pulses on each joint, starts at least ``min_gap`` s apart and before
    ``latest - 0.3`` s (``latest`` defaults to ``duration``), width ``sqrt(2 pi) sigma`` (the impulse
    of their Gaussian), amplitude uniform in ``[0.1, 1] x peaks[joint]`` with a random sign."""
    latest = duration if latest is None else latest
    pulses = []
    for joint in (0, 1):
        for _ in range(1000):
            starts = np.sort(rng.uniform(0.0, max(latest - 0.3, 0.0), per_joint))
            if np.all(np.diff(starts) >= min_gap):
                break
        for t0 in starts:
            width = math.sqrt(2 * math.pi) * rng.uniform(*sigma)
            amp = rng.uniform(0.1 * peaks[joint], peaks[joint]) * rng.choice([-1.0, 1.0])
            pulses.append((float(t0), float(width), amp if joint == 0 else 0.0, amp if joint == 1 else 0.0))
    return pulses


def pulse_level(pulses: Sequence[tuple[float, float, float, float]], peaks: tuple[float, float]) -> float:
    """A pulse run's level: its largest amplitude as a fraction of its joint's peak (0.1-1)."""
    return max(max(abs(p[2]) / peaks[0], abs(p[3]) / peaks[1]) for p in pulses)


#: the ``hardware_friction`` category's plant change: C1_FRICTION on both joints, x log-U[0.5, 2]
HARDWARE_FRICTION_KWARGS: dict[str, Any] = {
    "friction": C1_FRICTION,
    "randomize": {"friction": {"actuated": (0.5, 2.0), "unactuated": (0.5, 2.0)}, "distribution": "log-uniform"},
}

#: the balance task's start (the Balance ids'): upright, every coordinate +-0.05
BALANCE_KWARGS: dict[str, Any] = {"task": "balance", "terminate_on_fall": False, "init_noise": (0.05, 0.05, 0.05, 0.05)}


def build_categories(plant: Plant, episodes: int = 100, levels: int = 21, repeats: int = 10, pulse_runs: int = 50,
                     seed: int = 0, only: Sequence[str] | None = None, duration: float | None = None
                     ) -> list[Category]:
    """The protocol's categories for ``plant`` (see the module docstring). Category ``c`` uses
    seeds ``seed + 10000 c + i``, so every table is a function of ``seed`` and the budget.
    ``duration`` (s, default the plant's): episodes shorter than the plant's get one pulse per
    joint instead of three."""
    cats: list[Category] = []
    duration = plant.duration if duration is None else float(duration)

    def base(c: int) -> int:
        return seed + 10000 * c

    cats.append(Category("nominal", "", [Run(0.0, base(0) + i) for i in range(episodes)],
                         description="swing-up from hanging on the nominal plant, one seeded episode per run"))
    cats.append(Category("friction_randomized", "", [Run(0.0, base(1) + i) for i in range(episodes)], randomize=True,
                         description="swing-up with every shoulder friction coefficient scaled by a log-uniform "
                                     "draw in [0.5, 2] per episode (the Randomized ids)"))
    scale = np.linspace(0.75, 1.25, levels)
    runs = [Run(float(s), base(2) + j, name, {"params": _scaled_params(plant, name, float(s))})
            for name in ("m1 lc1", "I1", "m2 lc2", "m2", "I2") for j, s in enumerate(scale)]
    cats.append(Category("model", "parameter scale", runs,
                         description="one of m1 lc1, I1, m2 lc2, m2 (m2 lc2 held) and I2 scaled 0.75-1.25 in the "
                                     "plant only (the controllers keep the nominal model)",
                         realaigym="no motor-inertia, damping or Coulomb sweeps (our friction has its own "
                                   "category); inertias about the centres of mass are held, theirs about the joints"))
    runs = []
    for i, sigma in enumerate(np.linspace(0.0, 0.5, levels)):
        runs += [Run(float(sigma), base(3) + repeats * i + r, perturb={"velocity_noise": float(sigma)})
                 for r in range(repeats)]
    cats.append(Category("velocity_noise", "velocity noise sigma (rad/s)", runs,
                         description="Gaussian noise of sigma 0-0.5 rad/s on both measured speeds"))
    runs = []
    for i, sigma in enumerate(np.linspace(0.0, 1.1, levels)):
        runs += [Run(float(sigma), base(4) + repeats * i + r, perturb={"torque_noise": float(sigma)})
                 for r in range(repeats)]
    cats.append(Category("torque_noise", "torque noise sigma (N m)", runs,
                         description="Gaussian noise of sigma 0-1.1 N m on the applied shoulder torque"))
    runs = [Run(float(k), base(5) + i, perturb={"torque_response": float(k)})
            for i, k in enumerate(np.linspace(0.1, 1.9, levels))]
    cats.append(Category("torque_response", "torque response k", runs,
                         description="first-order motor response tau += k (tau_cmd - tau) per control step, "
                                     "k 0.1-1.9 (k = 1: no lag)",
                         realaigym="k up to 1.9, not 2.0 (at k = 2 the response would oscillate about the "
                                   "command without decaying; the env takes k in (0, 2))"))
    m = plant.substeps
    fine = plant.control_dt / m
    steps = sorted({int(round(d / fine)) for d in np.linspace(0.0, plant.delay_max, levels)})
    if m > 1:  # delays in RK4 steps: SubstepDelay
        runs = [Run(d * fine, base(6) + i, perturb={"delay_s": d * fine}) for i, d in enumerate(steps)]
    else:
        runs = [Run(d * fine, base(6) + i, perturb={"delay": d}) for i, d in enumerate(steps)]
    delay_words = (f"the policy sees the observation of 0-{1e3 * plant.delay_max:g} ms ago, in steps of "
                   f"{1e3 * fine:g} ms")
    if m > 1:
        delay_words += (f" (between control steps, the state of that time is integrated by the env's own kernel "
                        f"with its {1e3 * fine:g} ms RK4 steps, so delays shorter than the "
                        f"{1e3 * plant.control_dt:g} ms control period exist)")
    cats.append(Category(
        "delay", "delay (s)", runs, description=delay_words,
        realaigym="" if abs(plant.delay_max - 0.04) < 1e-12 else
        f"0-{1e3 * plant.delay_max:g} ms in {1e3 * fine:g} ms steps instead of 0-40 ms in their 2 ms control "
        f"steps: every policy here fails a delay of one {1e3 * plant.control_dt:g} ms control period, so longer "
        "delays would only add failures"))
    peaks = pulse_peaks(plant)
    latest = max(duration - plant.hold, 0.0)
    runs = []
    for i in range(pulse_runs):
        pulses = random_pulses(np.random.default_rng(base(7) + i), duration,
                               per_joint=3 if duration >= plant.duration else 1, peaks=peaks, latest=latest)
        runs.append(Run(pulse_level(pulses, peaks), base(7) + i, "", {"torque_pulses": pulses}))
    pulse_words = (f"{pulse_runs} runs, each with 3 rectangular torque pulses per joint at random times at least 1 s "
                   f"apart, 0.13-0.25 s long, of random sign and an amplitude uniform in 0.1-1 of the joint's "
                   f"maximum (shoulder {peaks[0]:.3g} N m, elbow {peaks[1]:.3g} N m)")
    if plant.hold > 0:
        pulse_words += f", all over before the final {plant.hold:g} s that success is judged on"
    differs = "rectangles with the impulse of their Gaussians"
    if abs(peaks[0] - REALAIGYM_PULSE_MAX) > 1e-9 or abs(peaks[1] - REALAIGYM_PULSE_MAX) > 1e-9:
        differs += (f"; their 0.5-5 N m scaled by each joint's inertia against their arm's (×{peaks[0] / 5:.3g} "
                    f"shoulder, ×{peaks[1] / 5:.3g} elbow), the same speed change per pulse (with their amplitudes "
                    "on this lighter arm, at any time of the episode, every policy failed every run)")
    if plant.hold > 0:
        differs += (f"; no pulse in the final {plant.hold:g} s, since success needs those seconds upright "
                    "(RealAIGym judges the final state only)")
    cats.append(Category("pulses", "largest pulse (fraction of the joint's maximum)", runs,
                         description=pulse_words, realaigym=differs, random_levels=True))
    runs = []
    for name, top in (("shoulder (all)", 2.0), ("Stribeck g1", 2.0), ("Coulomb g4", 2.0), ("viscous g6", 2.0)):
        runs += [Run(float(s), base(8) + j, name, {"friction": friction_option(name, float(s))})
                 for j, s in enumerate(np.linspace(0.0, top, levels))]
    # The elbow: Coulomb 0-0.3 N m and viscous 0-0.01 N m s/rad on top of the plant's
    # shoulder friction, `repeats` runs per level; on a plant that starts exactly at rest the runs
    # start with the Swing-up id's noise (+-0.05) so that the repeats differ.
    noisy = {} if np.any(plant.env_kwargs.get("init_noise", 0.05)) else {"init_noise": 0.05}
    for k, (name, top, _) in enumerate(ELBOW_SWEEPS):
        runs += [Run(float(s), base(8) + 1000 * (k + 1) + r * ELBOW_LEVELS + j, name,
                     {"friction": friction_option(name, float(s))}, env_kwargs=dict(noisy))
                 for j, s in enumerate(np.linspace(0.0, top, ELBOW_LEVELS)) for r in range(repeats)]
    cats.append(Category("friction", "scale of the paper-like friction law", runs,
                         description="the paper-like friction law on the shoulder scaled 0-2 (all terms, or only "
                                     "Stribeck g1, Coulomb g4 or viscous g6), one run per level; friction on the "
                                     f"elbow, Coulomb 0-0.3 N m (g5 = 200/pi) or viscous 0-0.01 N m s/rad, "
                                     f"{ELBOW_LEVELS} levels of {repeats} runs"
                                     + (" (start noise +-0.05)" if noisy else ""),
                         realaigym="ours (not in RealAIGym v2)"))
    cats.append(Category("hardware_friction", "",
                         [Run(0.0, base(11) + i, env_kwargs=HARDWARE_FRICTION_KWARGS) for i in range(episodes)],
                         description="swing-up with DFKI's identified friction of the C.1 rig on both joints "
                                     "(Coulomb 0.16 / 0.12 N m as cf atan(100 v), viscous 1e-3 N m s), every "
                                     "coefficient scaled by a log-uniform draw in [0.5, 2] per episode"))
    cats.append(Category("balance", "", [Run(0.0, base(9) + i, env_kwargs=BALANCE_KWARGS) for i in range(episodes)],
                         task="balance",
                         description="balance from upright, every coordinate perturbed by up to 0.05 (the Balance "
                                     "ids' start); leaving 0.8 rad of upright in either angle at any step fails"))
    cats.append(Category("balance_friction_randomized", "",
                         [Run(0.0, base(10) + i, env_kwargs=BALANCE_KWARGS) for i in range(episodes)],
                         randomize=True, task="balance",
                         description="the balance task with the randomised shoulder friction draw"))
    if only is not None:
        cats = [c for c in cats if c.name in only]
    return cats


def describe_category(category: Category) -> CategoryDescription:
    """A category in words and counts, for the report's categories table: its name, task, what it
    varies, the number of sub-parameters and levels, runs per level, runs, how it is scored and
    how it differs from RealAIGym's v2."""
    per_level: dict[tuple[str, float], int] = {}
    for r in category.runs:
        key = (r.sub, round(r.level, 12))
        per_level[key] = per_level.get(key, 0) + 1
    subs = sorted({r.sub for r in category.runs if r.sub})
    counts = sorted(set(per_level.values()))
    if category.name in NOISE_CATEGORIES:
        score = "fraction of levels with more than 50 % successes"
    elif category.name in ROBUSTNESS:
        score = "fraction of successful runs"
    else:
        score = "successes / runs"
    if category.random_levels:
        levels = f"{len(per_level)} random draws"
    elif len(subs) > 1:
        # sub-parameters grouped by their number of levels: the friction category's shoulder
        # sweeps have --levels values, its elbow sweeps a fixed number ("4 × 21 + 2 × 11")
        in_order = list(dict.fromkeys(r.sub for r in category.runs if r.sub))  # the runs' order
        per_sub = [sum(1 for key in per_level if key[0] == sub) for sub in in_order]
        groups = {n: per_sub.count(n) for n in per_sub}  # level counts in their first sub's order
        levels = " + ".join(f"{count} × {n}" for n, count in groups.items())
    else:
        levels = str(len(per_level))
    return CategoryDescription(
        name=category.name, task=category.task.replace("_", "-"), description=category.description,
        sub_parameters=len(subs), levels=levels,
        runs_per_level="-".join(str(c) for c in (counts[:1] + counts[-1:] if len(counts) > 1 else counts)),
        runs=len(category.runs), score=score,
        realaigym=category.realaigym or ("—" if category.name in ROBUSTNESS else "not a v2 category"),
        one_run_per_level=counts == [1] and len(per_level) > 1,
    )


def policy_tasks(spec: str | PolicySpec) -> tuple[str, ...]:
    """The tasks a policy spec is built for: ``("balance",)`` for a model folder whose
    ``record.json`` names a Balance id, ``("swing_up", "balance")`` otherwise (the reference
    variants, the hybrids, swing-up models: a swing-up ends by balancing; a folder not found)."""
    parsed = spec if isinstance(spec, PolicySpec) else parse_spec(spec)
    record = record_file(parsed) if parsed.kind in ("folder", "sb3") else None
    if record is not None:
        env_id = str(json.loads(record.read_text()).get("env_id", ""))
        task = ENV_IDS.get(env_id, {}).get("task", "balance" if "Balance" in env_id else "swing_up")
        if task == "balance":
            return ("balance",)
    return ("swing_up", "balance")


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
    fell: np.ndarray | None = None  # (B,) bool, balance categories: left the fall limits
    #: (B,) bool: full length, no divergence (nor fall) and both angles in the success box for the
    #: final hold window, the speeds aside: a failed run with ``held`` failed on a speed bound only
    held: np.ndarray | None = None
    threaded_runs: int = 0  # runs whose batched env stepped with numba's threads (at the end)

    def level_table(self, pass_fraction: float | None = None) -> list[dict[str, Any]]:
        """Success per (sub-parameter, level)."""
        keys: dict[tuple[str, float], list[int]] = {}
        for i, r in enumerate(self.runs):
            keys.setdefault((r.sub, round(r.level, 12)), []).append(i)
        rows = []
        for (sub, level), idx in keys.items():
            frac = float(self.success[idx].mean())
            row = {"sub": sub, "level": level, "runs": len(idx), "success": frac}
            if self.held is not None:
                row["held"] = float(self.held[idx].mean())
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


@dataclass(frozen=True)
class RowModels:
    """What :class:`SubstepDelay` needs of each run's episode, as the env integrates it: kernel
    model vectors ``p`` ``(B, NP)``, RK4 substeps per control step ``n`` ``(B,)``, substep ``h``
    ``(B,)`` s (``control_dt / n``) and the observation's speed bound ``v_max`` (rad/s)."""

    p: np.ndarray
    n: np.ndarray
    h: np.ndarray
    v_max: float

    @classmethod
    def of_vector_env(cls, env: Any, control_dt: float) -> RowModels:
        n = env.n_substeps
        return cls(env.model_vectors, n, control_dt / n, float(env.config.max_velocity))

    @classmethod
    def of_env(cls, env: Any) -> RowModels:
        u = env.unwrapped
        n = np.array([u.episode.n_substeps])
        return cls(u.episode.p[None].copy(), n, u.config.control_dt / n, float(u.config.max_velocity))

    @classmethod
    def stack(cls, parts: Sequence[tuple[np.ndarray, RowModels]], b: int) -> RowModels:
        """One ``RowModels`` of ``b`` rows from ``(rows, models)`` parts."""
        p, n, h, v = np.zeros((b, NP)), np.ones(b, dtype=np.int64), np.ones(b), np.inf
        for rows, m in parts:
            p[rows], n[rows], h[rows], v = m.p, m.n, m.h, min(v, m.v_max)
        return cls(p, n, h, v)


class SubstepDelay:
    """Observation delays of whole RK4 substeps that need not be whole control steps.

    A delay of ``D`` substeps is ``q`` control steps and ``r`` substeps (``D = q n + r``, ``n``
    substeps per control step): after each control step ``j`` the state at ``r`` substeps before
    its end is integrated from the state at its start with the torque it applied, by the env's own
    kernel (:func:`pendubot_gym.dynamics.kernel.integrate_batch`, the same substeps, so the same numbers as
    the env's own integration passing through that time), and observed as the env observes
    (:func:`pendubot_gym.envs.env.observe_batch`); the policy then sees the one of ``q`` control steps
    ago (the first observation until there is one).
    """

    def __init__(self, rows: np.ndarray, q: np.ndarray, r: np.ndarray, models: RowModels) -> None:
        self.rows = np.asarray(rows)
        self.q = np.asarray(q, dtype=int)
        self.m = (models.n[self.rows] - np.asarray(r)).astype(np.int64)  # substeps from the step's start
        self.p, self.h, self.v_max = models.p[self.rows], models.h[self.rows], models.v_max
        depth = int(self.q.max()) + 1
        self.ring = np.zeros((depth, self.rows.size, 6))  # probe observations of the last `depth` steps
        self.count = 0
        self.first = np.zeros((self.rows.size, 6))
        self._cols = np.arange(self.rows.size)

    def start(self, obs: np.ndarray) -> None:
        self.first = np.array(obs[self.rows, :6], dtype=np.float64)

    def push(self, x_start: np.ndarray, ua: np.ndarray, uu: np.ndarray) -> np.ndarray:
        """After a control step from ``x_start`` ``(B, 4)`` with torques ``ua, uu`` ``(B,)`` (N m):
        the observations ``(len(rows), 6)`` the delayed rows see now."""

        rows = self.rows
        x = np.array(x_start[rows], dtype=np.float64)
        status = np.zeros(rows.size, dtype=np.int64)
        kernel.integrate_batch(x, np.ascontiguousarray(ua[rows], dtype=np.float64),
                               np.ascontiguousarray(uu[rows], dtype=np.float64), self.p, self.h, self.m, self.v_max,
                               status)
        out = np.zeros((rows.size, 6), dtype=np.float32)
        observe_batch(x, self.v_max, out)
        depth = self.ring.shape[0]
        self.ring[self.count % depth] = out
        self.count += 1
        seen = self.ring[(self.count - 1 - self.q) % depth, self._cols]
        return np.where((self.count > self.q)[:, None], seen, self.first)


class Perturbation:
    """Per-run sensor and actuator realism around one batched env, with the env's own pieces
    (:class:`~pendubot_gym.envs.realism.Actuator`, :class:`~pendubot_gym.envs.realism.DelayLine`)
    given one level per run, so that runs with different levels share one env. It acts where the
    policy meets the env: on the action (the torque it asks for, sent on as a float32 action) and
    on the observation.

    * ``torque_response`` k: ``tau += k (tau_cmd - tau)`` per control step from ``tau = 0``
      (k = 1: the command exactly);
    * ``torque_noise`` sigma (N m): ``tau = clip(tau + sigma n, -limit, limit)``;
    * ``velocity_noise`` sigma (rad/s): added to both measured speeds of the observation;
    * ``delay`` d (control steps): the policy sees the observation of ``d`` steps ago (the first
      one until then);
    * ``delay_s`` d (s, a whole number of the run's RK4 substeps): the same for the observation of
      ``d`` s ago, between control steps by :class:`SubstepDelay` (needs ``models``).

    The normals are drawn ahead per run from ``default_rng([seed, 1])``, so a run's noise does not
    depend on the batch it runs in (the one-env-at-a-time loop draws the same numbers).
    """

    def __init__(self, runs: Sequence[Run], n_steps: int, limit: float, models: RowModels | None = None) -> None:
        b = len(runs)
        self.limit = float(limit)

        def column(key: str, default: float) -> np.ndarray:
            return np.array([float(r.perturb.get(key, default)) for r in runs])

        self.k = column("torque_response", 1.0)
        self.sig_tau = column("torque_noise", 0.0)
        self.sig_v = column("velocity_noise", 0.0)
        self.delay = np.array([int(r.perturb.get("delay", 0)) for r in runs], dtype=int)
        self.substep = None
        timed = np.array([i for i, r in enumerate(runs) if "delay_s" in r.perturb], dtype=int)
        if timed.size:
            if models is None:
                raise ValueError("perturb['delay_s'] needs the runs' models (RowModels)")
            d = np.array([runs[i].perturb["delay_s"] for i in timed]) / models.h[timed]
            if np.any(np.abs(d - np.round(d)) > 1e-6) or self.sig_v[timed].any():
                raise ValueError("perturb['delay_s'] must be a whole number of RK4 substeps, without velocity noise")
            q, r = np.divmod(np.round(d).astype(int), models.n[timed])
            self.delay[timed] = q  # whole control steps: the delay line below
            if np.any(r > 0):
                self.substep = SubstepDelay(timed[r > 0], q[r > 0], r[r > 0], models)
                self.delay[timed[r > 0]] = 0
        self.active = bool(np.any(self.k != 1.0) or self.sig_tau.any() or self.sig_v.any() or self.delay.any()
                           or self.substep is not None)
        noisy = (self.sig_tau != 0.0) | (self.sig_v != 0.0)
        self.normals = None
        if noisy.any():
            # draws only for the runs that use them (the others' noise terms are zero anyway)
            self.normals = np.zeros((b, n_steps, 3))
            for i in np.flatnonzero(noisy):
                self.normals[i] = np.random.default_rng([runs[i].seed, 1]).standard_normal((n_steps, 3))
        self.actuator = Actuator((b,), self.limit, self.k, exact_at_one=True)
        self.k_step = 0
        self.history = DelayLine(self.delay, (b, 6))  # the observations the delayed rows see
        self.delayed = bool(self.delay.any())

    def start(self, obs: np.ndarray) -> np.ndarray:
        """The first observation; fills the delay line."""
        obs = self._noisy(obs)
        self.history.fill(obs)
        if self.substep is not None:
            self.substep.start(obs)
        return obs.copy()

    def _noisy(self, obs: np.ndarray) -> np.ndarray:
        if self.normals is not None and self.sig_v.any():
            obs = obs.copy()
            obs[:, 4:6] += self.sig_v[:, None] * self.normals[:, self.k_step, 1:3]
        return obs

    def action(self, a: np.ndarray) -> np.ndarray:
        """The normalised action to send for the policy's ``a`` ``(B,)``."""
        cmd = np.clip(a, -1.0, 1.0) * self.limit
        noise = None
        if self.normals is not None and self.sig_tau.any():
            noise = self.sig_tau * self.normals[:, self.k_step, 0]
        return self.actuator.step(cmd, noise) / self.limit

    def observe(self, obs: np.ndarray, x_start: np.ndarray | None = None, ua: np.ndarray | None = None,
                uu: np.ndarray | None = None) -> np.ndarray:
        """What the policy sees after a step that returned ``obs``; ``x_start`` ``(B, 4)`` (the
        states at the step's start) and the applied torques ``ua, uu`` ``(B,)`` (N m) are needed
        for ``delay_s`` runs."""
        self.k_step += 1
        if self.normals is not None and self.k_step < self.normals.shape[1]:
            obs = self._noisy(obs)
        if self.delayed:
            self.history.write(obs)
            seen = self.history.read()  # undelayed rows: the observation just written
        else:
            seen = obs.copy()
        if self.substep is not None:
            seen[self.substep.rows] = self.substep.push(x_start, ua, uu)
        return seen


class PerturbedBatch:
    """A batch (:mod:`pendubot_gym.rollout.batch`) seen through a :class:`Perturbation`: the
    policy's actions pass :meth:`Perturbation.action` before the batch steps, and the policy sees
    :meth:`Perturbation.observe` of the batch's observations (their first six entries)."""

    def __init__(self, batch: Any, perturbation: Perturbation) -> None:
        self.batch = batch
        self.perturbation = pert = perturbation
        self.num_envs, self.dt = batch.num_envs, batch.dt
        self.friction, self.theta = getattr(batch, "friction", None), getattr(batch, "theta", None)
        self.state = batch.state
        self.obs = pert.start(np.asarray(batch.obs[:, :6], dtype=np.float64))
        self._x_start = batch.state.copy() if pert.substep is not None else None

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, np.ndarray]]:
        pert = self.perturbation
        a = pert.action(np.asarray(actions, dtype=np.float64).reshape(self.num_envs))
        obs, reward, terminated, truncated, info = self.batch.step(a)
        obs = np.asarray(obs[:, :6], dtype=np.float64)
        if self._x_start is not None:
            ext = info["external_torque"]
            self.obs = pert.observe(obs, self._x_start, info["torque"] + ext[:, 0], ext[:, 1])
            self._x_start = info["state"].copy()
        else:
            self.obs = pert.observe(obs)
        self.state = self.batch.state
        return self.obs, reward, terminated, truncated, info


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
    parts, l1, l2 = [], np.empty(B), np.empty(B)
    substep = any("delay_s" in r.perturb for r in runs)
    models = []
    try:
        for kwargs, rand, rows in groups.values():
            env = _make_env(plant, len(rows), kwargs, rand, n_steps, parallel)
            parts.append((env, rows))
            seeds = [runs[i].seed for i in rows]
            opts = [runs[i].options for i in rows]
            if any(o for o in opts):  # one reset with each run's seed and options
                env.reset_subenvs(np.arange(len(rows)), seeds, opts)
            else:
                env.reset(seed=seeds)
            for j, p in enumerate(env.params):
                l1[rows[j]], l2[rows[j]] = p.l1, p.l2
            if substep:
                models.append((np.asarray(rows), RowModels.of_vector_env(env, dt)))
        batch = BatchedRows(parts, obs_dim=6)
        x0 = batch.state.copy()
        pert = Perturbation(runs, n_steps, _limit(plant), RowModels.stack(models, B) if substep else None)
        bar = None
        if progress:
            from tqdm.auto import tqdm  # optional: progress bars only

            desc = progress if isinstance(progress, str) else ", ".join(c.name for c in categories)
            bar = tqdm(total=n_steps, desc=f"{desc} ({B} runs)", leave=False, unit="step", mininterval=0.5)
        try:
            r = run_batch(PerturbedBatch(batch, pert) if pert.active else batch, policy, n_steps, ("state", "torque"),
                          [run.seed for run in runs], on_step=None if bar is None else lambda _k: bar.update(1))
        finally:
            if bar is not None:
                bar.close()
    finally:
        threaded = np.zeros(B, dtype=bool)  # the way each row's env stepped at the end (it may switch)
        for env, rows in parts:
            threaded[rows] = _stepped_threaded(env)
            env.close()
    states = np.concatenate([x0[:, None], r.states], axis=1)  # (B, T + 1, 4): from the start state
    torque = np.concatenate([r.torque, r.torque[:, -1:]], axis=1)  # (B, T + 1): the last one held
    upright, diverged = r.upright, r.diverged
    wall = time.perf_counter() - t0
    out, lo = {}, 0
    for c in categories:
        rows = slice(lo, lo + len(c.runs))
        lo += len(c.runs)
        out[c.name] = _score(c, plant, states[rows], torque[rows], upright[rows], diverged[rows], l1[rows], l2[rows],
                             dt, wall * len(c.runs) / max(B, 1), len(c.runs) * n_steps, keep)
        out[c.name].threaded_runs = int(threaded[rows].sum())
    return out


def _stepped_threaded(env: Any) -> bool:
    """Whether a batched env (or one under wrappers) steps with numba's threads."""
    while env is not None:
        if hasattr(env, "parallel"):
            return bool(env.parallel)
        env = getattr(env, "env", None)
    return False


def fell(states: np.ndarray, limits: tuple[float, float] = (0.8, 0.8)) -> np.ndarray:
    """``(B,)`` bool: the arm left the Balance ids' fall limits (rad from upright in qa, in qu) at
    some sample of ``states`` ``(B, T, 4)``; the env's own test (``sin qa < cos la`` or
    ``cos qu < cos lu``). NaN rows (diverged) count as fallen."""
    qa, qu = states[..., 0], states[..., 1]
    with np.errstate(invalid="ignore"):
        out = (np.sin(qa) < math.cos(limits[0])) | (np.cos(qu) < math.cos(limits[1]))
    return out.any(axis=-1) | np.isnan(qa).any(axis=-1)


def _score(category: Category, plant: Plant, states, torque, upright, diverged, l1, l2, dt, wall, env_steps,
           keep) -> CategoryResult:

    B, n_steps = upright.shape
    rollout = Rollout(dt, [r.seed for r in category.runs], upright, np.full(B, n_steps), diverged,
                      np.zeros((B, 2, 6)))
    success, t_bal = success_and_time(rollout, hold=_hold_steps(plant))
    t = dt * np.arange(n_steps + 1)
    x = np.where(diverged[:, None, None], np.nan, states)
    falls = None
    if category.task == "balance":  # the Balance ids end an episode that falls: a failure
        falls = fell(x)
        success = success & ~falls
        t_bal = np.where(success, t_bal, np.nan)
    region = plant.env_kwargs.get("upright_region", DEFAULT_UPRIGHT_REGION)
    k = max(1, int(round(_hold_steps(plant) / dt)))
    with np.errstate(invalid="ignore"):
        held = ~diverged & mx.upright_mask(x[:, -k:], (region[0], region[1], np.inf, np.inf)).all(axis=1)
    if falls is not None:
        held &= ~falls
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
                          states[:keep].copy(), torque[:keep].copy(), t, falls, held=held | success)


def run_loop(policy: Any, category: Category, plant: Plant, rows: Sequence[int], n_steps: int | None = None
             ) -> tuple[np.ndarray, float]:
    """The same runs stepped one env at a time in a Python loop (``gym.make``, one ``predict`` per
    env and step, the same per-run perturbations): ``(success (len(rows),), wall time s)``. The
    speed-up baseline."""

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
        batch = LockstepEnvs(lambda kw=kw: gym.make(plant.env_id, max_episode_steps=n_steps, **kw), [run.seed],
                             [run.options])
        try:
            models = RowModels.of_env(batch.envs[0]) if "delay_s" in run.perturb else None
            pert = Perturbation([run], n_steps, _limit(plant), models)
            r = run_batch(PerturbedBatch(batch, pert) if pert.active else batch, policy, n_steps,
                          ("state",) if category.task == "balance" else ())
        finally:
            batch.close()
        ups[j] = r.upright[0]
        # a fall is scored as a failure, as the Balance ids end the episode
        div[j] = r.diverged[0] or (category.task == "balance" and bool(fell(r.states[:, :r.length[0]])[0]))
    wall = time.perf_counter() - t0
    rollout = Rollout(plant.control_dt, [0] * len(rows), ups, np.full(len(rows), n_steps), div,
                      np.zeros((len(rows), 2, 6)))
    return success_and_time(rollout, hold=_hold_steps(plant))[0], wall


# -- policies ---------------------------------------------------------------------------------------


def evaluate_policy(spec: str, plant: Plant, categories: Sequence[Category], n_steps: int | None = None,
                    progress: bool = False, on_category: Callable[[str], None] | None = None,
                    parallel: bool | None = False, merge: bool = True) -> dict[str, CategoryResult]:
    """Every category for one policy spec: ``{category name: CategoryResult}``.

    ``merge`` (default): two batches, the swing-up categories (nominal, randomised friction) and
    the whole robustness benchmark (its seven categories as one batch of all their runs), so
    that the per-step cost of the policy and the env is shared by as many rows as possible.
    ``merge=False``: one batch per category. The numbers are the same either way."""
    policy = plant.policy(spec)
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


def summarize(results: dict[str, CategoryResult], tasks: Sequence[str] = ("swing_up", "balance")) -> PolicySummary:
    """One policy's numbers (``tasks``: what it was built for): per category success, score and
    levels, the metrics over the successful runs, the robustness scores."""
    cats = {}
    for name, res in results.items():
        ok = res.success
        m = res.metrics
        mean_ok: dict[str, float | None] = {}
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
        cats[name] = CategorySummary(
            runs=int(ok.size),
            successes=int(ok.sum()),
            success=float(ok.mean()),
            score=res.score(),
            diverged=int(res.diverged.sum()),
            v2_score_mean=float(np.mean(m["v2_score"])),
            metrics_over_successes=mean_ok,
            levels=[LevelSummary(**row) for row in res.level_table(0.5 if name in NOISE_CATEGORIES else None)],
            wall_time_s=res.wall_time,
            env_steps=res.env_steps,
            threaded_runs=res.threaded_runs,
            held=None if res.held is None else int(res.held.sum()),
            falls=None if res.fell is None else int(res.fell.sum()),
        )
    rob = [cats[c].score for c in ROBUSTNESS if c in cats]
    six = [cats[c].score for c in V2_SIX if c in cats]
    return PolicySummary(cats, float(np.mean(rob)) if rob else None, float(np.mean(six)) if six else None,
                         tuple(tasks))
