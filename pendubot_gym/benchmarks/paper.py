"""The experiments of the paper's section V, run on our env with the reference policy.

Each experiment is a list of picklable *tasks* (plain dicts) run by :func:`run_task`, so
``scripts/reproduce_paper.py`` can spread them over processes. A task runs ``n`` seeded episodes
in lockstep (:func:`pendubot_gym.rollout.loop.run_lockstep`) and returns either summary numbers or, with
``record``, the traces of its first episode for the figures.

Claims (the paper's section V; the equations: ``docs/model.md``):
1. LQR alone, default friction, from the paper's start near the top: a limit cycle.
2. The observer-based LQR (40) from the same start: no limit cycle; ``Omega_a_hat`` vs ``Omega_a``.
3. Swing-up with friction: the plain law of [11] vs the robust law (18a)-(18b); ``Dhat``.
4. External torque pulses at 3 s and 6 s while balancing: rejected or not.
Plus the headline success rate, the control-period sweep, the elbow-friction report and the
measured-angles option.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from contextlib import nullcontext
from typing import Any

import gymnasium as gym
import numpy as np

from agents.model import HALF_PI, NominalModel
from agents.reference import ReferencePolicy
from pendubot_gym.dynamics.angles import wrap
from pendubot_gym.rollout.loop import Rollout, run_lockstep, success_and_time, true_omega_a

__all__ = [
    "SWING_UP_ID",
    "RANDOMIZED_ID",
    "PAPER_START",
    "PULSES",
    "ELBOW_VISCOUS",
    "ELBOW_COULOMB",
    "env_kwargs",
    "run_task",
    "limit_cycle_amplitude",
    "pulse_recovery",
    "plan",
    "summarize",
    "reproduce",
]

SWING_UP_ID = "pendubot_gym/PendubotSwingUp-v0"
RANDOMIZED_ID = "pendubot_gym/PendubotSwingUpRandomized-v0"
#: The paper's start for its simulations, section V-A: (eps1 + pi/2, eps1, eps2, eps2).
PAPER_START = (HALF_PI + 0.05, 0.05, 0.01, 0.01)
#: External pulses (t_start s, duration s, tau_a N m, tau_u N m): the shoulder at 3 s, the elbow
#: at 6 s (the paper's Fig. 5e gives the times; its magnitudes are not in the text).
PULSES = ((3.0, 0.1, 2.0, 0.0), (6.0, 0.1, 0.0, 0.2))
ELBOW_VISCOUS = (1e-5, 1e-4, 3e-4, 1e-3)  # g6, N m s
ELBOW_COULOMB = (1e-3, 1e-2, 5e-2)  # g4, N m (with g5 = 200 s/rad, as on the shoulder)
FILTER_WC = (10.0, 100.0, 300.0, 1000.0)  # rad/s, derivative filter (50) for measured angles (zeta = 0.7)
EPISODE_SECONDS = 10.0


def env_kwargs(dt: float, seconds: float = EPISODE_SECONDS) -> dict[str, Any]:
    return {"control_dt": float(dt), "max_episode_steps": int(round(seconds / dt))}


def elbow_friction(kind: str, value: float) -> tuple[float, ...]:
    """Coefficients ``g1..g6`` of a viscous (``g6``) or smooth Coulomb (``g4``, ``g5 = 200``) elbow."""
    if kind == "viscous":
        return (0.0, 0.0, 0.0, 0.0, 0.0, float(value))
    if kind == "coulomb":
        return (0.0, 0.0, 0.0, float(value), 200.0, 0.0)
    raise ValueError(f"unknown elbow friction kind {kind!r}")


# -- tasks ---------------------------------------------------------------------------------------


def run_task(task: dict[str, Any]) -> dict[str, Any]:
    """Run one task: ``{"name", "env_id", "dt", "seeds", "policy": {...}, "options", "record"}``.

    ``policy`` holds keyword arguments of :meth:`ReferencePolicy.from_env` (``use_observer``,
    ``robust_swing_up``, ``measured_angles``, ``design``, ``overrides``). Returns the summary
    (success rate, times) and, with ``record``, the first episode's traces.
    """
    dt = float(task["dt"])
    kwargs = env_kwargs(dt, task.get("seconds", EPISODE_SECONDS))
    env = gym.make(task["env_id"], **kwargs)
    policy = ReferencePolicy.from_env(env, **task.get("policy", {}))
    env.close()
    rollout = run_lockstep(task["env_id"], policy, task["seeds"], options=task.get("options"),
                           env_kwargs=kwargs, record=bool(task.get("record")))
    out = summarize_rollout(rollout, policy)
    out["name"] = task["name"]
    if task.get("record"):
        out["trace"] = trace_of(rollout, 0, policy)
    return out


def summarize_rollout(rollout: Rollout, policy: ReferencePolicy) -> dict[str, Any]:
    success, t_bal = success_and_time(rollout)
    final = rollout.final_policy_state
    first_switch = final[:, policy.column("first_switch_time")]
    fallbacks = final[:, policy.column("fallbacks")]
    return {
        "n": len(rollout.seeds),
        "dt": rollout.dt,
        "success_rate": float(success.mean()),
        "successes": int(success.sum()),
        "median_time_to_balance": _nanmedian(t_bal),
        "time_to_balance": [None if math.isnan(t) else round(float(t), 4) for t in t_bal],
        "median_time_to_switch": _nanmedian(first_switch),
        "reached_region_rate": float(np.mean(~np.isnan(first_switch))),
        "fallbacks": int(fallbacks.sum()),
        "diverged": int(rollout.diverged.sum()),
        "failed_seeds": [int(s) for s, ok in zip(rollout.seeds, success, strict=True) if not ok],
    }


def trace_of(rollout: Rollout, i: int, policy: ReferencePolicy) -> dict[str, np.ndarray]:
    ps = rollout.policy_state[i]
    states = rollout.states[i]
    return {
        "t": rollout.times,
        "state": states,
        "torque": rollout.torque[i],
        "external": rollout.external[i],
        "upright": rollout.upright[i],
        "mode": ps[:, policy.column("mode")],
        "dhat": ps[:, policy.column("dhat")],
        "omega_hat": ps[:, policy.column("omega_hat")],
        # The true disturbance at the state the estimate was formed at (the start of each step).
        "omega_true": true_omega_a(np.vstack([states[:1], states[:-1]]), rollout.friction[i], rollout.theta[i]),
        "energy": NominalModel(rollout.theta[i]).energy(states) - float(rollout.theta[i][3] + rollout.theta[i][4]),
    }


def _nanmedian(x: np.ndarray) -> float | None:
    x = np.asarray(x, dtype=float)
    return None if np.all(np.isnan(x)) else round(float(np.nanmedian(x)), 4)


def limit_cycle_amplitude(trace: dict[str, np.ndarray], last: float = 5.0) -> dict[str, float]:
    """Half peak-to-peak of ``qa - pi/2`` and ``qu`` (rad) over the last ``last`` seconds."""
    t = trace["t"]
    sel = t > t[-1] - last
    e = trace["state"][sel]
    ea, eu = wrap(e[:, 0] - HALF_PI), wrap(e[:, 1])
    return {"qa": float((ea.max() - ea.min()) / 2), "qu": float((eu.max() - eu.min()) / 2)}


def pulse_recovery(trace: dict[str, np.ndarray], pulses: Sequence[Sequence[float]], hold: float = 1.0) -> list[dict]:
    """Per pulse: the largest excursion after it and the time (from its start) until the state is
    back in the upright region for ``hold`` s without leaving it (None: never)."""
    t, up = trace["t"], trace["upright"]
    dt = t[1] - t[0]
    k_hold = int(round(hold / dt))
    out = []
    starts = [p[0] for p in pulses] + [t[-1] + dt]
    for j, p in enumerate(pulses):
        sel = (t >= p[0]) & (t < starts[j + 1])
        idx = np.flatnonzero(sel)
        if idx.size == 0:  # the episode ended before this pulse
            out.append({"pulse": [float(v) for v in p], "max_abs_qa_error": None, "max_abs_qu_error": None,
                        "recovery_time": None})
            continue
        e = trace["state"][idx]
        rec = None
        for k in idx:
            if k + k_hold <= len(up) and up[k:k + k_hold].all() and (t[k] >= p[0] + p[1]):
                rec = float(t[k] - p[0])
                break
        out.append({
            "pulse": [float(v) for v in p],
            "max_abs_qa_error": float(np.abs(wrap(e[:, 0] - HALF_PI)).max()),
            "max_abs_qu_error": float(np.abs(wrap(e[:, 1])).max()),
            "recovery_time": None if rec is None else round(rec, 4),
        })
    return out


# -- the plan ------------------------------------------------------------------------------------


def plan(n_main: int = 100, n_variants: int = 100, n_sweep: int = 100, n_elbow: int = 40, n_pulses: int = 20,
         periods: Sequence[float] = (0.001, 0.002, 0.005, 0.01), quick: bool = False,
         seconds: float = EPISODE_SECONDS) -> list[dict[str, Any]]:
    """All tasks of the reproduction. Evaluation seeds are 0..n-1 (tuning used 100..131).
    ``quick`` keeps one level of each elbow friction; ``seconds`` shortens the episodes (smoke tests)."""
    seeds = lambda n: list(range(n))  # noqa: E731
    tasks: list[dict[str, Any]] = []
    start = {"state": list(PAPER_START)}
    # Claims 1-2: balancing from the paper's start, default friction, 1 ms.
    for obs in (False, True):
        tasks.append({"name": f"balance_observer={obs}", "env_id": SWING_UP_ID, "dt": 0.001, "seeds": [0],
                      "options": start, "record": True, "policy": {"use_observer": obs}})
    # Claim 3: plain vs robust swing-up, default friction (one traced episode) and randomised.
    for robust in (False, True):
        tasks.append({"name": f"swing_nominal_robust={robust}", "env_id": SWING_UP_ID, "dt": 0.001, "seeds": [0],
                      "record": True, "policy": {"robust_swing_up": robust}})
        for comp in (True, False):
            if robust and comp:
                continue  # the headline run below
            tasks.append({"name": f"swing_variant_robust={robust}_comp={comp}", "env_id": RANDOMIZED_ID,
                          "dt": 0.001, "seeds": seeds(n_variants),
                          "policy": {"robust_swing_up": robust,
                                     "overrides": {"observer": {"compensate_swing_up": comp}}}})
    # Headline: the reference policy on 100 seeded randomised episodes at 1 ms.
    tasks.append({"name": "headline", "env_id": RANDOMIZED_ID, "dt": 0.001, "seeds": seeds(n_main), "policy": {}})
    # Claim 4: pulses during balancing after a swing-up from hanging.
    for obs in (False, True):
        tasks.append({"name": f"pulses_observer={obs}", "env_id": SWING_UP_ID, "dt": 0.001, "seeds": [0],
                      "record": True, "options": {"torque_pulses": [list(p) for p in PULSES]},
                      "policy": {"use_observer": obs}})
        tasks.append({"name": f"pulses_randomized_observer={obs}", "env_id": RANDOMIZED_ID, "dt": 0.001,
                      "seeds": seeds(n_pulses), "record": False,
                      "options": {"torque_pulses": [list(p) for p in PULSES]}, "policy": {"use_observer": obs}})
    # Control-period sweep, both designs.
    for design in ("continuous", "discrete"):
        for dt in periods:
            if design == "discrete" and dt == 0.001:
                continue  # = headline
            tasks.append({"name": f"sweep_{design}_{dt * 1e3:g}ms", "env_id": RANDOMIZED_ID, "dt": dt,
                          "seeds": seeds(n_sweep), "policy": {"design": design}})
    # Elbow friction (not matched: the observer cannot cancel it).
    viscous = ELBOW_VISCOUS if not quick else ELBOW_VISCOUS[-1:]
    coulomb = ELBOW_COULOMB if not quick else ELBOW_COULOMB[:1]
    for kind, values in (("viscous", viscous), ("coulomb", coulomb)):
        for v in values:
            tasks.append({"name": f"elbow_{kind}_{v:g}", "env_id": RANDOMIZED_ID, "dt": 0.001,
                          "seeds": seeds(n_elbow), "policy": {},
                          "options": {"friction": {"unactuated": list(elbow_friction(kind, v))}}})
    # Measured angles only: velocities from the derivative filter (50); the paper's wc = 10 rad/s
    # and faster filters.
    for wc in FILTER_WC if not quick else FILTER_WC[:1]:
        pol = {"measured_angles": True, "overrides": {"velocity_filter": {"wc": wc}}}
        tasks.append({"name": f"measured_balance_wc={wc:g}", "env_id": SWING_UP_ID, "dt": 0.001, "seeds": [0],
                      "options": start, "policy": pol})
        tasks.append({"name": f"measured_swing_up_wc={wc:g}", "env_id": RANDOMIZED_ID, "dt": 0.001,
                      "seeds": seeds(min(n_elbow, 20)), "policy": pol})
    for task in tasks:
        task["seconds"] = float(seconds)
    return tasks


def _drop(d: dict, *keys: str) -> dict:
    return {k: v for k, v in d.items() if k not in keys}


def summarize(results: dict[str, dict[str, Any]], periods: Sequence[float]) -> dict[str, Any]:
    """Turn the task results into the report (``results.json``)."""
    r = results
    head = r["headline"]
    window = min(5.0, float(r["balance_observer=False"]["trace"]["t"][-1]) / 2)
    lqr = limit_cycle_amplitude(r["balance_observer=False"]["trace"], window)
    obs = limit_cycle_amplitude(r["balance_observer=True"]["trace"], window)
    ratio = {k: (obs[k] / lqr[k] if lqr[k] > 0 else None) for k in lqr}
    tr_obs = r["balance_observer=True"]["trace"]
    tr_lqr = r["balance_observer=False"]["trace"]
    late = tr_lqr["t"] > tr_lqr["t"][-1] / 2
    err_late = np.abs(tr_lqr["omega_hat"] - tr_lqr["omega_true"])[late]
    swing = {}
    for robust in (False, True):
        tr = r[f"swing_nominal_robust={robust}"]
        swing[f"nominal_{'robust' if robust else 'plain'}"] = {
            "success": bool(tr["successes"] == 1),
            "time_to_switch": tr["median_time_to_switch"],
            "time_to_balance": tr["median_time_to_balance"],
            "dhat_final": float(tr["trace"]["dhat"][-1]),
            "diverged": bool(tr["diverged"]),
        }
    variants = {}
    for robust in (False, True):
        for comp in (True, False):
            key = "headline" if (robust and comp) else f"swing_variant_robust={robust}_comp={comp}"
            v = r[key]
            variants[f"{'robust' if robust else 'plain'}_{'compensated' if comp else 'uncompensated'}"] = _drop(
                v, "trace", "time_to_balance", "name")
    pulses = {}
    for o in (False, True):
        tr = r[f"pulses_observer={o}"]
        rnd = r[f"pulses_randomized_observer={o}"]
        pulses["observer" if o else "lqr_alone"] = {
            "nominal_success": bool(tr["successes"] == 1),
            "per_pulse": pulse_recovery(tr["trace"], PULSES),
            "randomized_success_rate": rnd["success_rate"],
            "randomized_n": rnd["n"],
        }
    sweep = {}
    for design in ("continuous", "discrete"):
        row = {}
        for dt in periods:
            key = "headline" if (design == "discrete" and dt == 0.001) else f"sweep_{design}_{dt * 1e3:g}ms"
            v = r[key]
            row[f"{dt * 1e3:g}ms"] = {"success_rate": v["success_rate"], "n": v["n"],
                                     "median_time_to_balance": v["median_time_to_balance"],
                                     "reached_region_rate": v["reached_region_rate"]}
        sweep[design] = row
    elbow = {}
    for name, v in r.items():
        if name.startswith("elbow_"):
            _, kind, value = name.split("_")
            elbow.setdefault(kind, {})[value] = {"success_rate": v["success_rate"], "n": v["n"],
                                                 "median_time_to_balance": v["median_time_to_balance"],
                                                 "reached_region_rate": v["reached_region_rate"]}
    return {
        "headline": {
            "env_id": RANDOMIZED_ID, "control_dt": 0.001, **_drop(head, "trace", "name"),
            "command": "python scripts/reproduce_paper.py --out DIR  (headline task; seeds 0..99)",
        },
        "claim1_lqr_limit_cycle": {"start": list(PAPER_START), "amplitude_rad": lqr, "window_s": window},
        "claim2_observer_balancing": {
            "amplitude_rad": obs, "amplitude_ratio_observer_over_lqr": ratio,
            "ratio_max": max(v for v in ratio.values() if v is not None) if any(ratio.values()) else None,
            "meets_one_tenth": bool(all(v is not None and v <= 0.1 for v in ratio.values())),
            "omega_estimate_abs_error_in_lqr_limit_cycle": {
                "mean": float(err_late.mean()), "p95": float(np.quantile(err_late, 0.95)),
                "true_omega_abs_mean": float(np.abs(tr_lqr["omega_true"][late]).mean()),
                "window": "second half of the LQR-alone run"},
            "final_error_observer_run": [float(v) for v in tr_obs["state"][-1] - np.array([HALF_PI, 0, 0, 0])],
        },
        "claim3_swing_up": {"nominal_friction_seed0": swing, "randomized_100": variants},
        "claim4_pulses": {"pulses": [list(p) for p in PULSES], **pulses},
        "control_period_sweep": sweep,
        "elbow_friction": elbow,
        "measured_angles": {
            f"wc={wc:g}": {
                "balance_from_paper_start_success": bool(r[f"measured_balance_wc={wc:g}"]["successes"] == 1),
                "balance_diverged": bool(r[f"measured_balance_wc={wc:g}"]["diverged"]),
                "swing_up_success_rate": r[f"measured_swing_up_wc={wc:g}"]["success_rate"],
                "swing_up_n": r[f"measured_swing_up_wc={wc:g}"]["n"],
            }
            for wc in FILTER_WC if f"measured_balance_wc={wc:g}" in r
        },
    }


#: Control periods of the sweep (s).
PERIODS = (0.001, 0.002, 0.005, 0.01)
#: Episodes per experiment: the full run and the smoke test.
FULL_COUNTS = {"n_main": 100, "n_variants": 100, "n_sweep": 100, "n_elbow": 40, "n_pulses": 20}
QUICK_COUNTS = {"n_main": 2, "n_variants": 1, "n_sweep": 1, "n_elbow": 1, "n_pulses": 1}
QUICK_SECONDS = 5.0


def _cost(task: dict) -> float:
    return len(task["seeds"]) * task["seconds"] / task["dt"]


def reproduce(quick: bool = False, workers: int = 1, log: Callable[[str], None] | None = None
              ) -> tuple[dict[str, dict[str, Any]], dict[str, Any]]:
    """Every experiment of section V (:data:`FULL_COUNTS` episodes, or :data:`QUICK_COUNTS` of
    :data:`QUICK_SECONDS` with ``quick``) over ``workers`` processes, the largest first. Returns
    the raw results by task name (the figures' input, :mod:`pendubot_gym.reporting.paper`) and
    the report (``results.json``'s content, numpy scalars in it; its ``meta`` has the wall time).
    ``log``: called with one line when the run starts and as each experiment ends (progress)."""
    counts, seconds = (QUICK_COUNTS, QUICK_SECONDS) if quick else (FULL_COUNTS, EPISODE_SECONDS)
    tasks = plan(periods=PERIODS, quick=quick, seconds=seconds, **counts)
    tasks.sort(key=_cost, reverse=True)
    t0 = time.perf_counter()
    total_cost = sum(_cost(t) for t in tasks)
    if log is not None:
        log(f"{len(tasks)} experiments ({total_cost / 1e6:.1f}M control steps in all) over {workers} "
            f"process{'es' if workers > 1 else ''}, the largest first")
    if workers > 1:
        # the worker processes would each compile the simulator unseen (and at once): compile it
        # here first, where the command can say so, with a few steps of the smallest task; numba's
        # cache then serves the workers
        smallest = min(tasks, key=_cost)
        run_task({**smallest, "seeds": list(smallest["seeds"])[:1], "seconds": 0.05, "record": False})
    outputs, done_cost = [], 0.0
    with ProcessPoolExecutor(max_workers=workers) if workers > 1 else nullcontext() as pool:
        results_iter = pool.map(run_task, tasks) if pool is not None else map(run_task, tasks)
        for i, (task, output) in enumerate(zip(tasks, results_iter, strict=True)):
            outputs.append(output)
            done_cost += _cost(task)
            if log is not None:
                log(f"[{i + 1}/{len(tasks)}] {task['name']} done ({100 * done_cost / total_cost:.0f} % of the steps, "
                    f"{time.perf_counter() - t0:.0f} s)")
    results = {o["name"]: o for o in outputs}
    report = summarize(results, PERIODS)
    report["meta"] = {"quick": quick, "episodes": dict(counts), "episode_seconds": seconds,
                      "wall_seconds": round(time.perf_counter() - t0, 1), "workers": workers}
    return results, report
