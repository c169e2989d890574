"""A sweep's fixed evaluation set as the grid file gives it: its fields, checked when the file is
read (types, ranges, at most :data:`MAX_RUNS` runs in all), and against the plant's env (its name,
every ladder level's friction: :func:`check_plant`), with nothing heavier than gymnasium and the
plants' table imported, so that ``pendubot sweep`` refuses a bad grid before it loads its work
(SB3, torch). What the set runs is in :mod:`pendubot_gym.training.sweep.evaluation`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import gymnasium as gym

from pendubot_gym.benchmarks.plants import PLANT_ENVS, friction_option

__all__ = ["EvalSet", "LADDER", "LADDER_RUN", "MAX_RUNS", "FIELDS", "STEP_BYTES", "check_plant"]

#: name of the friction ladder category
LADDER = "shoulder_friction"
#: the protocol's friction run the ladder's levels scale (the paper-like law's amplitudes on the shoulder)
LADDER_RUN = "shoulder (all)"
#: the fields of ``evaluation:`` in a grid file
FIELDS = ("plant", "seed", "episodes", "randomized_episodes", "friction_levels", "runs_per_level")
#: Most runs an evaluation set may hold: one cell's evaluation steps them all in one batch, which
#: keeps per run a few arrays of the episode's length (:data:`STEP_BYTES` a step for its noise
#: draws: 10 s of 10 ms steps, 24 kB a run; 20,000 runs about 0.5 GB).
MAX_RUNS = 20_000
STEP_BYTES = 24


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
        """The set of a grid's ``evaluation:`` mapping; ``ValueError`` naming the field (the plant's
        name and the ladder's friction are checked by :func:`check_plant`)."""
        if not isinstance(data, dict):
            raise ValueError(f"{source}: must be a mapping of {', '.join(FIELDS)}")
        unknown = sorted(map(str, set(data) - set(FIELDS)))
        if unknown:
            raise ValueError(f"{source}: unknown field(s) {', '.join(unknown)}; the fields are "
                             f"{', '.join(FIELDS)}")
        kw = {**{f: getattr(cls, f) for f in FIELDS}, **data}
        if not isinstance(kw["plant"], str):
            raise ValueError(f"{source}.plant: must be a plant's name, got {kw['plant']!r}")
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
        if out.n_runs > MAX_RUNS:
            raise ValueError(
                f"{source}: {out.n_runs} runs (episodes {out.episodes} + randomized_episodes "
                f"{out.randomized_episodes} + {len(out.friction_levels)} friction_levels x runs_per_level "
                f"{out.runs_per_level}) exceed {MAX_RUNS}, the most one batch holds (about "
                f"{out.n_runs * 1000 * STEP_BYTES / 2**30:.3g} GiB for episodes of 1000 steps)")
        return out

    def ladder_seed(self, level_index: int, run: int) -> int:
        """Seed of the ladder's run ``run`` of level ``level_index``: ``seed + 200000 + ...``, away from
        every protocol category's seeds."""
        return self.seed + 200_000 + level_index * self.runs_per_level + run

    @property
    def n_runs(self) -> int:
        """Runs of one cell's evaluation: ``episodes + randomized_episodes + levels x runs_per_level``."""
        return self.episodes + self.randomized_episodes + len(self.friction_levels) * self.runs_per_level


def check_plant(evalset: EvalSet, source: str = "evaluation") -> None:
    """``ValueError`` naming the field when the set cannot run: an unknown plant, or a ladder level
    whose friction the plant's env refuses (an env of the plant reset with each level's friction
    and its first run's seed, the evaluation's own path; the env's modules load, nothing more)."""
    if evalset.plant not in PLANT_ENVS:
        raise ValueError(f"{source}.plant: unknown plant {evalset.plant!r}; the plants are {', '.join(PLANT_ENVS)}")
    env_id, env_kwargs = PLANT_ENVS[evalset.plant]
    env = gym.make(env_id, **env_kwargs)
    try:
        for j, level in enumerate(evalset.friction_levels):
            try:
                env.reset(seed=evalset.ladder_seed(j, 0), options={"friction": friction_option(LADDER_RUN, level)})
            except ValueError as exc:
                raise ValueError(f"{source}.friction_levels: level {level:g}: the plant {evalset.plant} "
                                 f"refuses its friction: {' '.join(str(exc).split())}") from None
    finally:
        env.close()
