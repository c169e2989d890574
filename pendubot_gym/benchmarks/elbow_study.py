"""The elbow-friction experiments behind ``scripts/elbow_friction.py``.

Every experiment runs one batched env (:class:`pendubot_gym.envs.vector_env.PendubotVectorEnv`, the
same kernel and per-episode draws as ``gym.make``) with one batched ``predict`` per step, and
scores it with :func:`pendubot_gym.rollout.loop.success_and_time` and the project's metrics:

* **success**: the full episode without divergence and the true state in the upright box
  ``(0.35, 0.35 rad, 1, 1 rad/s)`` (RealAIGym's) at every step of the last ``hold`` s (2 s; the
  comparison protocol's ``dfki_c1`` plant looks at the final state only, which this implies);
* **limit cycle**: :func:`pendubot_gym.rollout.metrics.limit_cycle_amplitude` over the last
  2 s (half the peak-to-peak of ``qa - pi/2`` and ``qu``); the bar is 5 mrad.

The C.1 friction scenario is :func:`scenario_kwargs`: RealAIGym's pendubot C.1
(``params="dfki_c1"``, 6 N m, 2 ms control and RK4 step, start hanging at rest, 10 s) with DFKI's
identified friction law on both joints (:mod:`agents.dfki_friction`) and every coefficient scaled
by its own log-uniform factor in ``[0.5, 2]`` per episode.
"""

from __future__ import annotations

import importlib.util
import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from agents.dfki_friction import HARDWARE_B, HARDWARE_CF, hardware_friction, hardware_randomization
from agents.extended import ExtendedReferencePolicy
from agents.model import NominalModel
from agents.reference import ReferencePolicy
from pendubot_gym.benchmarks.elbow_results import (
    BalanceLimitCycles,
    ElbowStudyReport,
    EpisodeSummary,
    Evidence,
    HeldOut,
    Obstruction,
    ScenarioRuns,
    StuckAuthority,
    SweepCurve,
)
from pendubot_gym.dynamics.friction import friction_torque
from pendubot_gym.policies.grammar import parse_spec
from pendubot_gym.policies.search import locate
from pendubot_gym.policies.spec import load_policy
from pendubot_gym.rollout.batch import BatchedRows
from pendubot_gym.rollout.loop import Rollout, run_batch, success_and_time
from pendubot_gym.rollout.metrics import limit_cycle_amplitude

__all__ = [
    "ENV_ID",
    "PLANT_KWARGS",
    "scenario_kwargs",
    "elbow_kwargs",
    "run_episodes",
    "score",
    "POLICIES",
    "static_feedback_obstruction",
    "damping_margin",
    "sweep",
    "balance_limit_cycles",
    "run_study",
    "COULOMB_LEVELS",
    "VISCOUS_LEVELS",
]

ENV_ID = "pendubot_gym/PendubotSwingUp-v0"
#: RealAIGym's pendubot C.1 at its leaderboard settings (the protocol's ``dfki_c1`` plant).
PLANT_KWARGS: dict[str, Any] = {
    "params": "dfki_c1", "torque_limit": 6.0, "control_dt": 0.002, "sim_dt": 0.002,
    "upright_region": (0.35, 0.35, 1.0, 1.0), "init_noise": 0.0,
}
DURATION = 10.0
HOLD = 2.0
LIMIT_CYCLE_BAR = 5e-3


#: The unit-level reading of the mapping (``g4 = cf`` read literally, one ``tanh`` fitted to
#: ``atan(100 v)`` by least squares on 0-10 rad/s, ``g5 = 114.7``): 36 % weaker at speed than the
#: project's mapping. Only a second scenario for the study, not a mapping to use.
_UNIT_LEVEL_G5 = 114.66


def _unit_level(b: float, cf: float) -> tuple[float, ...]:
    return (0.0, 0.0, 0.0, cf, _UNIT_LEVEL_G5, b)


def scenario_kwargs(reading: str = "mapped", low: float = 0.5, high: float = 2.0) -> dict[str, Any]:
    """The C.1 friction scenario's env kwargs: the C.1 plant, DFKI's friction on both joints (``"mapped"``:
    :func:`pendubot_gym.dynamics.friction.atan_law_coefficients`; ``"unit-level"``: the literal
    reading ``g4 = cf``, see :data:`_UNIT_LEVEL_G5`), each coefficient x log-U[low, high]."""
    if reading == "mapped":
        friction = hardware_friction()
    elif reading == "unit-level":
        friction = {j: _unit_level(HARDWARE_B[i], HARDWARE_CF[i]) for i, j in enumerate(("actuated", "unactuated"))}
    else:
        raise ValueError(f"scenario reading must be 'mapped' or 'unit-level', got {reading!r}")
    return {**PLANT_KWARGS, "friction": friction, "randomize": hardware_randomization(low, high)}


def elbow_kwargs(coulomb: float = 0.0, viscous: float = 0.0, init_noise: float = 0.05) -> dict[str, Any]:
    """A sweep point: the C.1 plant with the shoulder's identified friction, the elbow's Coulomb
    level ``coulomb`` (N m, eq. (7)'s ``g4``, with DFKI's sharpness ``g5 = 200 / pi``) and viscous
    coefficient ``viscous`` (N m s/rad), and start noise ``init_noise`` (rad, rad/s; uniform per
    component) so that seeded episodes differ."""
    shoulder = hardware_friction()["actuated"]
    elbow = (0.0, 0.0, 0.0, float(coulomb), 200.0 / math.pi if coulomb > 0 else 0.0, float(viscous))
    return {**PLANT_KWARGS, "friction": {"actuated": shoulder, "unactuated": elbow}, "init_noise": init_noise}


#: The study's policies: the name in its report -> the policy spec (:func:`pendubot_gym.policies.spec.
#: load_policy`). ``paper``: the paper's controller with the reference's ``dfki_c1`` design;
#: ``extended``: :class:`agents.extended.ExtendedReferencePolicy`; ``extended-hybrid``: the
#: extended reference with the shipped learner trained on the study's scenario in its energy mode
#: (found on the model search path, :mod:`pendubot_gym.policies.search`).
POLICIES: dict[str, str] = {
    "paper": "reference@dfki_c1",
    "extended": "reference:extended",
    "extended-hybrid": "extended-hybrid:models/ppo_PendubotC1SwingUpFriction-v0",
}


def _factory(name: str) -> Callable[[Any], Any]:
    """``env -> policy`` of the study's policy ``name`` (a key of :data:`POLICIES`)."""
    if name not in POLICIES:
        raise ValueError(f"unknown policy {name!r}; known: {', '.join(map(repr, POLICIES))}")
    return lambda env: load_policy(POLICIES[name], env)


def _learner_found() -> bool:
    """Whether the extended hybrid's learner is on the model search path."""
    try:
        locate(POLICIES["extended-hybrid"])
    except FileNotFoundError:
        return False
    return True


def run_episodes(policy: Any | Callable[[Any], Any], env_kwargs: Mapping[str, Any], seeds: Sequence[int],
                 duration: float = DURATION, options: Sequence[Mapping[str, Any] | None] | None = None,
                 keep_policy_state: bool = False) -> Rollout:
    """One episode per seed on one batched env, one ``predict`` per step on the whole batch
    (:func:`pendubot_gym.rollout.loop.run_batch`).

    ``policy`` is a policy or a factory ``env -> policy`` (called with the batched env, whose
    ``config`` is the nominal one). ``options`` (one reset-options mapping per seed) override the
    episode's draw, e.g. a start state. Returns a :class:`pendubot_gym.rollout.loop.Rollout` with the true
    states ``(B, T, 4)`` after each step, the torques and (``keep_policy_state``) the policy's state.
    """
    seeds = [int(s) for s in seeds]
    b = len(seeds)
    kw = dict(env_kwargs)
    dt = float(kw.get("control_dt", 0.01))
    n_steps = int(round(duration / dt))
    env = gym.make_vec(ENV_ID, num_envs=b, vectorization_mode="vector_entry_point", max_episode_steps=n_steps + 1,
                       parallel=False, **kw)
    try:
        if callable(policy) and not hasattr(policy, "predict"):
            policy = policy(env)
        if options is not None:
            if len(options) != b:
                raise ValueError(f"options: got {len(options)} mappings for {b} seeds")
            env.reset_subenvs(np.arange(b), seeds, list(options))
        else:
            env.reset(seed=seeds)
        record = ("state", "torque", "policy_state") if keep_policy_state else ("state", "torque")
        return run_batch(BatchedRows([(env, np.arange(b))], obs_dim=6), policy, n_steps, record, seeds)
    finally:
        env.close()


def score(rollout: Rollout, hold: float = HOLD, bar: float = LIMIT_CYCLE_BAR) -> dict[str, np.ndarray]:
    """Per episode: ``success`` (upright box for the last ``hold`` s), ``limit_cycle`` ``(B, 2)``
    (rad, last 2 s), ``good`` (success and both amplitudes <= ``bar``), ``time_to_balance`` (s)."""
    success, t_bal = success_and_time(rollout, hold=hold)
    lc = limit_cycle_amplitude(rollout.times, rollout.states, window=2.0)
    good = success & np.all(lc <= bar, axis=1)
    return {"success": success, "limit_cycle": lc, "good": good, "time_to_balance": t_bal}


# -- evidence: what no static linear balance can do against a Coulomb elbow -------------------------


def static_feedback_obstruction(model: NominalModel) -> Obstruction:
    """Why a linear balance limit-cycles against a sticking elbow (agents/README.md derives it).

    With ``tau = -K e`` on the linearisation (35), ``e = (qa - pi/2, qu, dqa, dqu)``, the
    characteristic polynomial ``s^4 + c3 s^3 + c2 s^2 + c1 s + c0`` of the free pendubot has
    ``c3 = b2 k2 + b3 k3`` and ``c1 = phi_a k2 + phi_u k3`` (``b2, b3`` the input column, ``phi``
    below). Hurwitz needs ``c3 > 0`` and ``c1 > 0``. With the elbow locked (``dqu = 0``: a rigid
    arm), balancing needs ``k2 > 0`` (damping of the rigid arm) and ``k0 > th4 + th5``. The
    returned ``conflict`` is true when ``c3 > 0, c1 > 0`` force ``k2 < 0``, i.e. no ``K`` balances
    both the free and the locked pendubot."""
    a, bm = model.linearization()
    a20, a21, a30, a31 = a[2, 0], a[2, 1], a[3, 0], a[3, 1]
    b2, b3 = bm[2, 0], bm[3, 0]
    phi_a = a21 * b3 - a31 * b2
    phi_u = a30 * b2 - a20 * b3
    # Both conditions are homogeneous in (k2, k3): with k2 = 1 they ask b2 + b3 k3 > 0 and
    # phi_a + phi_u k3 > 0, an interval of k3 that is empty when the two bounds cross.
    lo, hi = -np.inf, np.inf
    for coef, const in ((b3, b2), (phi_u, phi_a)):
        if coef > 0:
            lo = max(lo, -const / coef)
        elif coef < 0:
            hi = min(hi, -const / coef)
        elif const <= 0:
            lo, hi = np.inf, -np.inf
    return Obstruction(b2=float(b2), b3=float(b3), phi_a=float(phi_a), phi_u=float(phi_u),
                       k3_interval_for_k2_1=[float(lo), float(hi)],
                       rigid_gravity=float(model.theta[3] + model.theta[4]), conflict=bool(lo >= hi))


def damping_margin(model: NominalModel, K: np.ndarray, b_max: float = 10.0) -> float:
    """The smallest viscous elbow coefficient ``b`` (N m s/rad) that destabilises ``tau = -K e`` on
    the linearisation (35) with ``-b dqu`` on the elbow (``inf`` if none up to ``b_max``).

    A Coulomb elbow acts like ``b = 4 c / (pi A)`` on an oscillation of speed amplitude ``A``
    (describing function), so a balance with margin ``b*`` limit-cycles at ``A`` of about
    ``4 c / (pi b*)``: the amplitude grows in proportion to the Coulomb level ``c``."""
    a, bm = model.linearization()
    top = np.array([[math.pi / 2, 0.0, 0.0, 0.0]])
    m11, m12, _, _ = model.inertia_and_bias(model.terms(top))
    m_inv = np.linalg.inv(np.array([[m11[0], m12[0]], [m12[0], model.m22]]))
    k = np.asarray(K, dtype=np.float64).reshape(1, 4)
    for b in np.geomspace(1e-5, b_max, 600):
        af = a.copy()
        af[2:, 3] -= m_inv[:, 1] * b
        if np.linalg.eigvals(af - bm @ k).real.max() > 0:
            return float(b)
    return math.inf


def sweep(policy: str, coulomb: Sequence[float] = (), viscous: Sequence[float] = (), episodes: int = 20,
          seed: int = 0, init_noise: float = 0.05) -> dict[str, SweepCurve]:
    """Success against the elbow's friction: every level of ``coulomb`` (N m, viscous 0) and of
    ``viscous`` (N m s/rad, Coulomb 0) with ``episodes`` seeded episodes each (seeds ``seed`` ..),
    all in one batch (the level enters as each episode's ``options["friction"]``; the shoulder
    keeps its identified friction). Returns per kind the levels and the success and ``good``
    (success with no limit cycle above 5 mrad) fractions."""
    points = [("coulomb", float(c)) for c in coulomb] + [("viscous", float(v)) for v in viscous]
    seeds, options = [], []
    for kind, level in points:
        kw = elbow_kwargs(**{kind: level}, init_noise=init_noise)
        for i in range(episodes):
            seeds.append(seed + i)
            options.append({"friction": kw["friction"]})
    base = elbow_kwargs(init_noise=init_noise)
    r = run_episodes(_factory(policy), base, seeds, options=options)
    sc = score(r)
    out: dict[str, SweepCurve] = {}
    for j, (kind, level) in enumerate(points):
        rows = slice(j * episodes, (j + 1) * episodes)
        entry = out.setdefault(kind, SweepCurve(levels=[], success=[], good=[], limit_cycle_median=[]))
        entry.levels.append(level)
        entry.success.append(float(sc["success"][rows].mean()))
        entry.good.append(float(sc["good"][rows].mean()))
        lc = sc["limit_cycle"][rows].max(axis=1)
        ok = sc["success"][rows]
        entry.limit_cycle_median.append(float(np.median(lc[ok])) if ok.any() else math.nan)
    return out


# -- the whole study ----------------------------------------------------------------------------------

COULOMB_LEVELS = (0.0, 0.002, 0.005, 0.01, 0.02, 0.03, 0.05, 0.075, 0.1, 0.15, 0.2, 0.25, 0.3)
VISCOUS_LEVELS = (1e-4, 3e-4, 1e-3, 3e-3, 1e-2)
BALANCE_COULOMB = (0.001, 0.002, 0.005, 0.01, 0.02, 0.05)


def _energy_budget(r: Rollout, model: NominalModel) -> dict[str, np.ndarray]:
    """Per episode: the final energy deficit ``E_top - E`` (J, nominal parameters, which the
    scenario does not vary) and the work friction took at each joint, ``sum f(dq) dq dt`` (J)."""

    x = r.states
    deficit = model.e_top - model.energy(x[:, -1])
    work = [np.array([np.sum(friction_torque(x[i, :, 2 + j], r.friction[i, j]) * x[i, :, 2 + j]) * r.dt
                      for i in range(x.shape[0])]) for j in range(2)]
    return {"deficit": deficit, "shoulder_loss": work[0], "elbow_loss": work[1]}


def _summary(sc: dict[str, np.ndarray], **extra: Any) -> EpisodeSummary:
    ok = sc["success"]
    lc = sc["limit_cycle"].max(axis=1)
    return EpisodeSummary(
        n=int(ok.size), successes=int(ok.sum()), success_rate=float(ok.mean()),
        good=int(sc["good"].sum()), good_rate=float(sc["good"].mean()),
        limit_cycle_max_rad=float(lc[ok].max()) if ok.any() else None,
        limit_cycle_median_rad=float(np.median(lc[ok])) if ok.any() else None,
        median_time_to_balance=float(np.nanmedian(sc["time_to_balance"])) if ok.any() else None,
        **extra,
    )


def balance_limit_cycles(policy: str, levels: Sequence[float], episodes: int = 10, seed: int = 0,
                         duration: float = 6.0) -> BalanceLimitCycles:
    """Balancing from near the top against a Coulomb elbow alone (shoulder frictionless): the
    limit-cycle amplitude of the last 2 s per level (median over the episodes that stay up)."""
    rng = np.random.default_rng(seed)
    seeds, options = [], []
    for c in levels:
        fr = elbow_kwargs(coulomb=c)["friction"]
        fr = {"actuated": np.zeros(6), "unactuated": fr["unactuated"]}
        for i in range(episodes):
            start = [math.pi / 2 + rng.uniform(-0.03, 0.03), rng.uniform(-0.03, 0.03), 0.0, rng.uniform(-0.1, 0.1)]
            seeds.append(seed + i)
            options.append({"friction": fr, "state": start})
    r = run_episodes(_factory(policy), {**PLANT_KWARGS, "friction": "none"}, seeds,
                     duration=duration, options=options)
    sc = score(r)
    amp, up = [], []
    for j in range(len(levels)):
        rows = slice(j * episodes, (j + 1) * episodes)
        ok = sc["success"][rows]
        lc = sc["limit_cycle"][rows].max(axis=1)
        amp.append(float(np.median(lc[ok])) if ok.any() else math.nan)
        up.append(float(ok.mean()))
    return BalanceLimitCycles(levels=list(map(float, levels)), limit_cycle_median_rad=amp, upright_rate=up)


def run_study(episodes: int = 100, seed: int = 0, held_out_seed: int = 1000, sweep_episodes: int = 20,
              coulomb: Sequence[float] = COULOMB_LEVELS, viscous: Sequence[float] = VISCOUS_LEVELS,
              balance_episodes: int = 10, progress: Callable[[str], None] | None = None
              ) -> tuple[ElbowStudyReport, dict[str, Any]]:
    """Everything ``pendubot elbow-friction`` reports: ``(report, traces)`` (the report's ``meta``
    unset: the command's); ``traces`` holds the rollouts the figures need."""
    say = progress or (lambda _msg: None)
    model = NominalModel.from_params("dfki_c1", 6.0, 0.002)
    traces: dict[str, Any] = {}
    seeds = list(range(seed, seed + episodes))
    scenario: dict[str, dict[str, EpisodeSummary]] = {}
    for match in ("mapped", "unit-level"):
        block = scenario[match] = {}
        for name in ("paper", "extended"):
            say(f"C.1 friction scenario ({match} mapping): {name}, {episodes} episodes")
            r = run_episodes(_factory(name), scenario_kwargs(match), seeds,
                             keep_policy_state=name == "extended")
            sc = score(r)
            extra: dict[str, Any] = {"energy_budget_median_J": {k: float(np.median(v))
                                                                 for k, v in _energy_budget(r, model).items()}}
            if name == "extended":
                ratio = r.final_policy_state[:, ExtendedReferencePolicy.column("c_hat")] / r.friction[:, 1, 3]
                extra["c_hat_over_true"] = {"min": float(ratio.min()), "median": float(np.median(ratio)),
                                            "max": float(ratio.max())}
            block[name] = _summary(sc, **extra)
            if match == "mapped":
                traces[name] = (r, sc)
    if _learner_found() and importlib.util.find_spec("stable_baselines3") is not None:
        say(f"C.1 friction scenario: extended-hybrid (learner {parse_spec(POLICIES['extended-hybrid']).folder}), "
            f"{episodes} episodes")
        r = run_episodes(_factory("extended-hybrid"), scenario_kwargs(), seeds)
        scenario["mapped"]["extended-hybrid"] = _summary(score(r))
    say(f"held-out seeds {held_out_seed}..: extended")
    r = run_episodes(_factory("extended"), scenario_kwargs(),
                     range(held_out_seed, held_out_seed + episodes))
    held_out = HeldOut(extended=_summary(score(r)), seeds=[held_out_seed, held_out_seed + episodes - 1])
    # RealAIGym's rig: the elbow's own motor cancels its friction (env option elbow_compensation,
    # 0.5 N m, held per control step): with the identified law as its model, and with each
    # episode's true friction (a perfectly identified motor)
    comp: dict[str, dict[str, EpisodeSummary]] = {}
    for label, spec in (("identified_model", True), ("exact_model", {"friction": "episode"})):
        comp[label] = {}
        for name in ("paper", "extended"):
            say(f"compensated rig ({label}): {name}, {episodes} episodes")
            r = run_episodes(_factory(name), {**scenario_kwargs(), "elbow_compensation": spec},
                             seeds)
            comp[label][name] = _summary(score(r))
    sweeps = {}
    for name in ("paper", "extended"):
        say(f"elbow sweep: {name}, {len(coulomb) + len(viscous)} levels x {sweep_episodes} episodes")
        sweeps[name] = sweep(name, coulomb, viscous, sweep_episodes)
    say("balancing against a Coulomb elbow: limit cycles")

    lqr = ReferencePolicy(model, design="dfki_c1").balancer
    evidence = Evidence(
        static_feedback_obstruction={p: static_feedback_obstruction(NominalModel.from_params(p))
                                     for p in ("eom2015", "dfki_c1")},
        lqr_damping_margin_Nms=damping_margin(model, lqr.K),
        balance_limit_cycles={name: balance_limit_cycles(name, BALANCE_COULOMB, balance_episodes)
                              for name in ("paper", "extended")},
        # what a sticking elbow lets the shoulder do (N m -> rad/s^2 and rad), per Coulomb level
        stuck_authority=StuckAuthority(
            levels=list(map(float, coulomb)),
            pump_per_rad=[float(c / (model.theta[1] + model.theta[2])) for c in coulomb],
            capture_band_rad=[float(0.8 * c / model.theta[4]) for c in coulomb],
        ),
    )
    report = ElbowStudyReport(
        done_when=ScenarioRuns(mapped=scenario["mapped"], unit_level=scenario["unit-level"], mapped_held_out=held_out),
        sweep=sweeps, compensated_rig=comp, evidence=evidence)
    return report, traces
