"""A sweep's fixed evaluation set, run through the comparison protocol
(:mod:`pendubot_gym.benchmarks.comparison`): the same seeded runs for every cell, one batch.

Categories (each optional but the ladder, sizes from :class:`EvalSet`):

* ``nominal``: the protocol's swing-up from hanging on the plant (``episodes`` runs);
* ``friction_randomized``: the protocol's category of that name (``randomized_episodes`` runs);
* ``shoulder_friction``: the friction ladder, the paper-like law on the shoulder with all its
  amplitude terms (g1, g4, g6) scaled by each of ``friction_levels`` (the protocol's
  ``shoulder (all)`` change of its ``friction`` category), ``runs_per_level`` seeded runs per level
  (each its own start, the plant's start noise).

Success is the protocol's rule for the plant (eom2015: upright box held for the last 2 s).

The set is checked when the grid is read (:mod:`pendubot_gym.training.sweep.evalset`): its fields,
the plant's name and that every ladder level is a plant the env accepts (its friction needs at
most ``kernel.MAX_SUBSTEPS`` RK4 substeps per control step), before any cell trains.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pendubot_gym.benchmarks import comparison as pr
from pendubot_gym.benchmarks.plants import friction_option
from pendubot_gym.training.sweep.evalset import LADDER, LADDER_RUN, EvalSet

__all__ = ["LADDER", "categories", "describe", "evaluate_model"]


def categories(evalset: EvalSet) -> list[Any]:
    """The protocol categories of the set (seeds ``seed + 10000 c + i`` as the protocol's; the
    ladder uses ``seed + 200000 + i``, away from every protocol category)."""
    e = evalset
    plant = pr.PLANTS[e.plant]
    cats = []
    if e.episodes or e.randomized_episodes:
        base = pr.build_categories(plant, episodes=max(e.episodes, e.randomized_episodes), levels=2,
                                   repeats=1, pulse_runs=1, seed=e.seed,
                                   only=("nominal", "friction_randomized"))
        for c in base:
            n = e.episodes if c.name == "nominal" else e.randomized_episodes
            if n:
                cats.append(pr.Category(c.name, c.label, c.runs[:n], c.randomize, c.task, c.description))
    runs = []
    for j, s in enumerate(e.friction_levels):
        option = {"friction": friction_option(LADDER_RUN, s)}
        runs += [pr.Run(s, e.ladder_seed(j, r), LADDER_RUN, option) for r in range(e.runs_per_level)]
    cats.append(pr.Category(
        LADDER, "shoulder friction scale (paper-like law, g1 g4 g6 x level)", runs,
        description=f"the paper-like friction law on the shoulder with its amplitudes g1, g4, g6 scaled by "
                    f"each of {', '.join(f'{v:g}' for v in e.friction_levels)}; {e.runs_per_level} "
                    "seeded runs at each level"))
    return cats


def describe(evalset: EvalSet) -> list[str]:
    """One sentence per category, for the report."""
    return [f"`{c.name}` ({len(c.runs)} runs): {c.description}" for c in categories(evalset)]


def evaluate_model(folder: str, evalset: EvalSet) -> dict[str, Any]:
    """Every category of ``evalset`` for the model in ``folder`` (scripts/train.py's out folder),
    in one batch: ``{category: {"runs", "successes", "success", "time_to_balance_median" (s, over
    successes, None without), "levels": [{"level", "runs", "successes"}]}}``."""
    plant = pr.PLANTS[evalset.plant]
    policy = plant.policy(folder)
    cats = categories(evalset)
    results = pr.run_categories(policy, cats, plant)
    out: dict[str, Any] = {}
    for c in cats:
        res = results[c.name]
        ok = res.success
        t = res.time_to_balance[ok]
        levels = []
        for row in res.level_table():
            idx = [i for i, r in enumerate(c.runs) if round(r.level, 12) == row["level"]]
            levels.append({"level": float(row["level"]), "runs": len(idx), "successes": int(ok[idx].sum())})
        out[c.name] = {"runs": int(ok.size), "successes": int(ok.sum()), "success": float(ok.mean()),
                       "time_to_balance_median": float(np.median(t)) if t.size else None, "levels": levels}
    return out
