"""One run of the comparison (``pendubot compare``): every policy through the protocol of
:mod:`pendubot_gym.benchmarks.comparison` on one plant, after an untimed warm-up, then the batched
robustness benchmark timed against the same runs stepped one env at a time; the results as
:class:`~pendubot_gym.benchmarks.comparison_results.ComparisonResults` (``results.json``).
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numba
import numpy as np

from pendubot_gym.benchmarks import comparison as proto
from pendubot_gym.benchmarks.comparison_results import (
    ComparisonConfig,
    ComparisonResults,
    LoopTime,
    Speedup,
    Timing,
    Trajectory,
)

__all__ = ["ComparisonRun", "run_comparison", "warm_up", "measure_speedup", "machine"]


@dataclass(frozen=True)
class ComparisonRun:
    """What to compare: the policy specs (checked), the plant (``PLANTS``), the categories' sizes
    and first seed (:func:`pendubot_gym.benchmarks.comparison.build_categories`), the episode
    length (s; ``None``: the plant's), the loop runs of the speed-up, serial stepping, progress
    bars, the command to record and the models trained on the C.1 rig (named in a note)."""

    specs: tuple[str, ...]
    plant: str
    episodes: int
    levels: int
    repeats: int
    pulse_runs: int
    seed: int
    duration: float | None
    loop_runs: int
    serial: bool
    progress: bool
    command: str
    c1_models: tuple[str, ...] = ()


def warm_up(spec: str, plant: Any, categories: list[Any], threads: bool = True) -> None:
    """Compile (or load from numba's on-disk cache) everything the protocol and the speed-up's loop
    run, untimed: the first and last run of every category for a few steps, batched serially and
    (with ``threads``, when the run may use numba's threads) threaded, and one run one env at a
    time. On a fresh machine this takes the compile time out of the timed batches and the timed
    loop; a serial run (``threads`` False) does not compile the threaded steps at all."""
    mini = [proto.Category(c.name, c.label, c.runs[:1] + c.runs[-1:], c.randomize) for c in categories]
    for parallel in (False, True) if threads else (False,):
        proto.evaluate_policy(spec, plant, mini, n_steps=3, parallel=parallel)
    proto.run_loop(plant.policy(spec), mini[0], plant, [0], 3)


def _load() -> float | None:
    """The 1-minute load average (None where the OS has none)."""
    try:
        return float(os.getloadavg()[0])
    except (AttributeError, OSError):
        return None


def machine() -> dict[str, Any]:
    """What the timings ran on: ``cores`` (logical), ``numba_threads``, ``torch_threads``."""
    import torch  # optional dependency (the rl extra): the comparison runs learners

    return {"cores": os.cpu_count(), "numba_threads": int(numba.get_num_threads()),
            "torch_threads": int(torch.get_num_threads())}


def measure_speedup(spec: str, plant: Any, categories: list[Any], results: dict[str, Any],
                    loop_runs: int, n_steps: int | None, threads: str = "auto") -> Speedup:
    """Batched time of the whole robustness benchmark (measured in the run) against the same runs
    stepped one env at a time: ``loop_runs`` of them, spread over the categories and over each
    category's levels, timed in a loop. The loop's time for all runs is estimated per category
    (its mean loop time per run x its number of runs), since the categories differ in size and in
    cost per run."""
    rob = [c for c in categories if c.name in proto.ROBUSTNESS]
    total_runs = sum(len(c.runs) for c in rob)
    batched = sum(results[c.name].wall_time for c in rob)
    env_steps = sum(results[c.name].env_steps for c in rob)
    threaded = sum(results[c.name].threaded_runs for c in rob)
    policy = plant.policy(spec)
    per_cat = max(1, loop_runs // max(1, len(rob)))
    load_start = _load()
    loop_s, n_loop, same, estimate = 0.0, 0, True, 0.0
    per_category = {}
    for c in rob:
        rows = list(np.linspace(0, len(c.runs) - 1, min(per_cat, len(c.runs))).round().astype(int))
        success, wall = proto.run_loop(policy, c, plant, rows, n_steps)
        loop_s += wall
        n_loop += len(rows)
        estimate += wall / len(rows) * len(c.runs)
        per_category[c.name] = LoopTime(loop_runs=len(rows), loop_per_run_ms=1e3 * wall / len(rows), runs=len(c.runs))
        same &= bool(np.array_equal(success, results[c.name].success[rows]))
    return Speedup(
        policy=spec, plant=plant.name, runs=total_runs, env_steps=env_steps,
        control_steps=total_runs * (plant.n_steps if n_steps is None else int(n_steps)), batched_s=batched,
        batched_per_run_ms=1e3 * batched / total_runs, loop_runs=n_loop, loop_s=loop_s,
        loop_per_run_ms=1e3 * loop_s / n_loop, same_success=same, ratio=estimate / batched,
        loop_estimate_full_s=estimate, per_category=per_category,
        substeps=int(round(plant.control_dt / plant.sim_dt)),
        threads=threads, threaded_runs=threaded,
        load_loop_start=load_start, load_loop_end=_load(),
    )


def run_comparison(run: ComparisonRun, log: Callable[[str], None] = print) -> ComparisonResults:
    """Every policy of ``run`` through the protocol (a policy that cannot be built for the plant is
    skipped, with a note), one line per policy to ``log``; the results."""
    specs = list(run.specs)
    plant = proto.PLANTS[run.plant]
    n_steps = None if run.duration is None else int(round(run.duration / plant.control_dt))
    duration = plant.duration if run.duration is None else run.duration
    cats = proto.build_categories(plant, run.episodes, run.levels, run.repeats, run.pulse_runs, run.seed,
                                  duration=duration)
    load_start = _load()
    t_start = time.perf_counter()
    tasks = {spec: proto.policy_tasks(spec) for spec in specs}
    if specs:
        try:
            warm_up(specs[0], plant, [c for c in cats if c.task in tasks[specs[0]]], threads=not run.serial)
        except (ValueError, FileNotFoundError):
            pass  # reported when the policy itself is run below
    summaries, trajectories, balance_trajectories, per_policy, raw = {}, {}, {}, {}, {}
    skipped = []
    for spec in list(specs):
        t0 = time.perf_counter()
        own = [c for c in cats if c.task in tasks[spec]]  # a balance-only model: the balance task only
        try:
            res = proto.evaluate_policy(spec, plant, own, n_steps, progress=run.progress,
                                        parallel=False if run.serial else None)
        except (ValueError, FileNotFoundError) as exc:  # a policy that cannot be built for this plant
            log(f"{spec}: skipped ({exc})")
            skipped.append(f"`{spec}` was not run: {exc}")
            specs.remove(spec)
            continue
        per_policy[spec] = time.perf_counter() - t0
        raw[spec] = res
        summaries[spec] = proto.summarize(res, tasks[spec])
        for name, into in (("nominal", trajectories), ("balance", balance_trajectories)):
            if name in res:
                r = res[name]
                into[spec] = Trajectory(t=r.t, states=r.states[0], torque=r.torque[0], seed=r.runs[0].seed,
                                        success=bool(r.success[0]))
        cs = summaries[spec].categories
        parts = [f"{c} {cs[c].count}" for c in ("nominal", "balance") if c in cs]
        if summaries[spec].robustness_score is not None:
            parts.append(f"robustness {summaries[spec].robustness_score:.3f}")
        log(f"{spec}: {', '.join(parts)} ({per_policy[spec]:.1f} s)")
    total = time.perf_counter() - t_start
    load_end = _load()
    timed = next((s for s in specs if all(c.name in raw[s] for c in cats if c.name in proto.ROBUSTNESS)), None)
    speedup = [measure_speedup(timed, plant, cats, raw[timed], run.loop_runs, n_steps,
                               "off (--serial)" if run.serial else "when measured faster")] if timed else []
    notes = [
        "Two batches per policy: the swing-up and balance episodes, and the whole robustness benchmark (its seven "
        "categories, every run); a batch is one batched env per distinct constructor argument, stepped in "
        "lockstep, with one predict per step on all its rows. Sensor noise, torque noise, torque response and "
        "delay are applied per run around the env (the same formulas as the env's).",
        "An untimed warm-up (two runs of every category and one loop run, three steps each) first compiles, or "
        "loads from numba's cache, what the protocol and the loop run; the total wall time includes it, the "
        "per-policy, batch and loop times do not.",
    ]
    left_out = [s for s in specs if "swing_up" not in tasks[s]]
    for s in left_out:
        notes.append(f"`{s}` was trained on a Balance id (it starts upright; its record.json): it is evaluated on "
                     "the balance task only and is not ranked in the swing-up or robustness tables.")
    notes += skipped
    if run.plant == "dfki_c1":
        notes.append("dfki_c1: the learners trained on this rig (" + ", ".join(f"`models/{m}`" for m in run.c1_models)
                     + ", their records say how) run here with their extended hybrids; those trained on eom2015 "
                     "(5 N m, 10 ms) are left out by default (name them in --policies to run them anyway). "
                     "The reference runs its own design "
                     "`dfki_c1` of configs/reference.yaml (swing-up KE 0.6, KD 0.34, KP 2.6 satisfying "
                     "KD/KE > 2 th1 (th4 + th5) on this plant, dlqr at 2 ms, a supervisor for the heavier arm).")
    data = ComparisonResults(
        plant=plant.name,
        config=ComparisonConfig(
            command=run.command,
            protocol=plant.describe(duration),
            env_id=plant.env_id, env_kwargs=plant.env_kwargs, duration=duration,
            control_dt=plant.control_dt, sim_dt=plant.sim_dt,
            success_rule=(f"true state in upright_region for the last {plant.hold} s, full length, no divergence"
                          if plant.hold > 0 else "final true state in upright_region, no divergence"),
            seed=run.seed, episodes=run.episodes, levels=run.levels, repeats=run.repeats,
            pulse_runs=run.pulse_runs, policies=specs, notes=notes,
        ),
        categories=[proto.describe_category(c) for c in cats],
        labels={c.name: c.label for c in cats},
        policies=summaries,
        trajectories=trajectories,
        balance_trajectories=balance_trajectories,
        timing=Timing(total_s=total, per_policy_s=per_policy, load_start=load_start, load_end=load_end, **machine()),
        speedup=speedup,
    )
    return data
