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

The set is checked when it is read, before any cell trains: at most :data:`MAX_RUNS` runs in all
(every run of a cell's evaluation is stepped in one batch), and every ladder level a plant the
env accepts (its friction needs at most ``kernel.MAX_SUBSTEPS`` RK4 substeps per control step).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from pendubot_gym.benchmarks import comparison as pr
from pendubot_gym.benchmarks.comparison import PLANTS

__all__ = ["EvalSet", "LADDER", "MAX_RUNS", "evaluate_model"]

#: Most runs an evaluation set may hold: one cell's evaluation steps them all in one batch, which
#: keeps per run a few arrays of the episode's length (24 bytes a step for its noise draws: 10 s
#: of 10 ms steps, 24 kB a run; 20,000 runs about 0.5 GB).
MAX_RUNS = 20_000

#: name of the friction ladder category
LADDER = "shoulder_friction"
_FIELDS = ("plant", "seed", "episodes", "randomized_episodes", "friction_levels", "runs_per_level")


@dataclass(frozen=True)
class EvalSet:
    """The evaluation of every cell: plant name (``protocol.PLANTS``), base seed, run counts and
    the ladder's shoulder friction scale levels (dimensionless; 1 = the plant's paper-like law)."""

    plant: str = "eom2015"
    seed: int = 0
    episodes: int = 100
    randomized_episodes: int = 0
    friction_levels: tuple[float, ...] = (0.0, 0.5, 1.0, 1.5, 2.0, 3.0)
    runs_per_level: int = 20

    @classmethod
    def from_mapping(cls, data: Any, source: str = "evaluation") -> EvalSet:

        if not isinstance(data, dict):
            raise ValueError(f"{source}: must be a mapping of {', '.join(_FIELDS)}")
        unknown = sorted(set(data) - set(_FIELDS))
        if unknown:
            raise ValueError(f"{source}: unknown field(s) {', '.join(map(str, unknown))}; the fields are "
                             f"{', '.join(_FIELDS)}")
        kw = {**{f: getattr(cls, f) for f in _FIELDS}, **data}
        if kw["plant"] not in PLANTS:
            raise ValueError(f"{source}.plant: unknown plant {kw['plant']!r}; the plants are {', '.join(PLANTS)}")
        for name, low in (("seed", 0), ("episodes", 0), ("randomized_episodes", 0), ("runs_per_level", 1)):
            v = kw[name]
            if not isinstance(v, int) or isinstance(v, bool) or v < low:
                raise ValueError(f"{source}.{name}: must be an integer >= {low}, got {v!r}")
        levels = kw["friction_levels"]
        if not isinstance(levels, list | tuple) or not levels:
            raise ValueError(f"{source}.friction_levels: must be a non-empty list of scales >= 0")
        for v in levels:
            if not isinstance(v, int | float) or isinstance(v, bool) or not math.isfinite(v) or v < 0:
                raise ValueError(f"{source}.friction_levels: every level must be a finite number >= 0, got {v!r}")
        if len(set(levels)) != len(levels):
            raise ValueError(f"{source}.friction_levels: a level is listed twice: {list(levels)}")
        kw["friction_levels"] = tuple(float(v) for v in levels)
        out = cls(**kw)
        out.check(source)
        return out

    @property
    def n_runs(self) -> int:
        """Runs of one cell's evaluation: ``episodes + randomized_episodes + levels x runs_per_level``."""
        return self.episodes + self.randomized_episodes + len(self.friction_levels) * self.runs_per_level

    def check(self, source: str = "evaluation") -> None:
        """``ValueError`` naming the field when the set cannot run: more than :data:`MAX_RUNS` runs,
        or a ladder level whose friction the plant's env refuses (an env reset with each level's
        friction, the evaluation's own path)."""
        if self.n_runs > MAX_RUNS:
            plant = PLANTS[self.plant]
            gib = self.n_runs * plant.n_steps * 24 / 2**30
            raise ValueError(
                f"{source}: {self.n_runs} runs (episodes {self.episodes} + randomized_episodes "
                f"{self.randomized_episodes} + {len(self.friction_levels)} friction_levels x runs_per_level "
                f"{self.runs_per_level}) exceed {MAX_RUNS}, the most one batch holds (this one: about {gib:.3g} GiB)")
        plant = PLANTS[self.plant]
        env = gym.make(plant.env_id, **plant.env_kwargs)
        try:
            ladder = self.categories()[-1].runs[:: self.runs_per_level]
            for run in ladder:
                try:
                    env.reset(seed=run.seed, options=run.options)
                except ValueError as exc:
                    raise ValueError(f"{source}.friction_levels: level {run.level:g}: the plant {self.plant} "
                                     f"refuses its friction: {' '.join(str(exc).split())}") from None
        finally:
            env.close()

    def categories(self) -> list[Any]:
        """The protocol categories of this set (seeds ``seed + 10000 c + i`` as the protocol's;
        the ladder uses ``seed + 200000 + i``, away from every protocol category)."""

        plant = pr.PLANTS[self.plant]
        cats = []
        if self.episodes or self.randomized_episodes:
            base = pr.build_categories(plant, episodes=max(self.episodes, self.randomized_episodes), levels=2,
                                       repeats=1, pulse_runs=1, seed=self.seed,
                                       only=("nominal", "friction_randomized"))
            for c in base:
                n = self.episodes if c.name == "nominal" else self.randomized_episodes
                if n:
                    cats.append(pr.Category(c.name, c.label, c.runs[:n], c.randomize, c.task, c.description))
        runs = []
        for j, s in enumerate(self.friction_levels):
            option = {"friction": pr._friction_option("shoulder (all)", s)}
            runs += [pr.Run(s, self.seed + 200_000 + j * self.runs_per_level + r, "shoulder (all)", option)
                     for r in range(self.runs_per_level)]
        cats.append(pr.Category(
            LADDER, "shoulder friction scale (paper-like law, g1 g4 g6 x level)", runs,
            description=f"the paper-like friction law on the shoulder with its amplitudes g1, g4, g6 scaled by "
                        f"each of {', '.join(f'{v:g}' for v in self.friction_levels)}; {self.runs_per_level} "
                        "seeded runs at each level"))
        return cats

    def describe(self) -> list[str]:
        """One sentence per category, for the report."""
        return [f"`{c.name}` ({len(c.runs)} runs): {c.description}" for c in self.categories()]


def evaluate_model(folder: str, evalset: EvalSet) -> dict[str, Any]:
    """Every category of ``evalset`` for the model in ``folder`` (scripts/train.py's out folder),
    in one batch: ``{category: {"runs", "successes", "success", "time_to_balance_median" (s, over
    successes, None without), "levels": [{"level", "runs", "successes"}]}}``."""
    plant = pr.PLANTS[evalset.plant]
    policy = plant.policy(folder)
    cats = evalset.categories()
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
