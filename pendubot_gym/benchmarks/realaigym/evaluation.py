"""RealAIGym's simulation and robustness leaderboards v2 on a list of policies (the
``realaigym-v2`` protocol of the comparison command): :func:`evaluate` runs both
(:mod:`pendubot_gym.benchmarks.realaigym.protocol`) on each policy and returns
:class:`~pendubot_gym.benchmarks.realaigym.results.RealAIGymResults`."""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Mapping, Sequence
from typing import Any

from pendubot_gym.benchmarks.realaigym import protocol as rp
from pendubot_gym.benchmarks.realaigym.results import (
    LoopCheck,
    PolicyResult,
    RealAIGymResults,
    RobustnessLevel,
    RobustnessScores,
    SimTrajectory,
    SimulationScores,
)

__all__ = ["DEFAULT_POLICIES", "build_policies", "evaluate"]

#: What ``--protocol realaigym-v2`` compares by default.
DEFAULT_POLICIES = ("reference", "models/realaigym_trajopt_tvlqr", "models/realaigym_residual_ppo")

_SIM_KEYS = tuple(f.name for f in dataclasses.fields(SimulationScores))


def build_policies(specs: Sequence[str]) -> dict[str, Any]:
    """Each spec's policy (:func:`pendubot_gym.benchmarks.realaigym.protocol.make_policy`); the first bad
    spec raises ``ValueError`` or ``FileNotFoundError`` naming it."""
    out = {}
    for spec in specs:
        try:
            out[spec] = rp.make_policy(spec)
        except (ValueError, FileNotFoundError) as exc:
            if str(exc).startswith(f"policy {spec!r}: "):  # the grammar's and the search path's errors
                raise
            raise type(exc)(f"policy {spec!r}: {exc}") from exc
    return out


def evaluate(specs: Sequence[str] | Mapping[str, Any], seed: int = 0, parallel: bool = False,
             progress: bool = False, robustness: bool = True, sample: int | None = None, loop_runs: int = 0,
             include_rotor_inertia: bool = True) -> RealAIGymResults:
    """Both leaderboards for every policy.

    ``specs``: policy specs, or a mapping of names to built policies (:func:`build_policies`).
    ``sample``: robustness on that many runs per category only (a quick check, marked as such);
    ``loop_runs`` > 0: that many runs of the first policy's robustness benchmark, spread over its
    categories (at least one each), are also stepped one at a time
    (:func:`pendubot_gym.benchmarks.realaigym.protocol.loop_check`): the same successes, and the batch's speed-up."""
    policies = dict(specs) if isinstance(specs, Mapping) else build_policies(specs)
    results: dict[str, PolicyResult] = {}
    loop_check = None
    for spec, policy in policies.items():
        t0 = time.perf_counter()
        sim = rp.simulation_benchmark(policy)
        scores = SimulationScores(**{k: float(sim[k]) for k in _SIM_KEYS})
        trajectory = SimTrajectory(t=sim["t"], x=sim["x"], u=sim["u"])
        if not robustness:
            results[spec] = PolicyResult(simulation=scores, trajectory=trajectory, wall_s=time.perf_counter() - t0)
            continue
        rob = rp.robustness_benchmark(policy, seed=seed, parallel=parallel, sample=sample,
                                      include_rotor_inertia=include_rotor_inertia,
                                      progress=f"{spec} | robustness" if progress else False)
        if loop_runs > 0 and loop_check is None:
            per_category = max(1, loop_runs // len(rp.CATEGORIES))
            loop_check = LoopCheck(policy=spec, **rp.loop_check(policy, rob, per_category))
        results[spec] = PolicyResult(
            simulation=scores, trajectory=trajectory, robustness=RobustnessScores(**rob.scores()),
            robustness_levels={c: [RobustnessLevel(**row) for row in rob.level_table(c)] for c in rp.CATEGORIES},
            robustness_runs=len(rob.runs), robustness_wall_s=rob.wall_time,
            complete=rob.include_rotor_inertia and not rob.sampled, include_rotor_inertia=rob.include_rotor_inertia,
            sampled=rob.sampled, wall_s=time.perf_counter() - t0)
    return RealAIGymResults(protocol="realaigym-v2", seed=int(seed), sample=sample, command=None,
                            loop_check=loop_check, policies=results)
