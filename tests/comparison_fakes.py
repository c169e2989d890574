"""Hand-made comparison results for the report's tests: every field a report does not look at gets
a neutral value, so that a test states only the numbers it is about."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

from pendubot_gym.benchmarks.comparison_results import (
    CategorySummary,
    ComparisonConfig,
    ComparisonResults,
    LevelSummary,
    PolicySummary,
)


def level(sub: str = "", level: float = 0.0, runs: int = 1, success: float = 1.0, **kw: Any) -> LevelSummary:
    return LevelSummary(sub=sub, level=level, runs=runs, success=success, **kw)


def category(successes: int = 1, runs: int = 1, success: float | None = None, score: float | None = None,
             levels: Iterable[LevelSummary | Mapping[str, Any]] = (), metrics: Mapping[str, float | None] | None = None,
             **kw: Any) -> CategorySummary:
    frac = successes / runs if success is None else success
    return CategorySummary(
        runs=runs, successes=successes, success=frac, score=frac if score is None else score, diverged=0,
        v2_score_mean=0.0, metrics_over_successes=dict(metrics or {}),
        levels=[lv if isinstance(lv, LevelSummary) else LevelSummary(**lv) for lv in levels],
        wall_time_s=0.0, env_steps=0, threaded_runs=0, **kw)


def policy(categories: Mapping[str, CategorySummary], tasks: Iterable[str] = ("swing_up", "balance"),
           robustness_score: float | None = None) -> PolicySummary:
    return PolicySummary(dict(categories), robustness_score, None, tuple(tasks))


def config(success_rule: str = "final true state in upright_region, no divergence") -> ComparisonConfig:
    return ComparisonConfig(command="", protocol="", env_id="", env_kwargs={}, duration=10.0, control_dt=0.01,
                            sim_dt=0.001, success_rule=success_rule, seed=0, episodes=1, levels=1, repeats=1,
                            pulse_runs=1, policies=[], notes=[])


def results(policies: Mapping[str, PolicySummary], plant: str = "eom2015") -> ComparisonResults:
    return ComparisonResults(plant=plant, config=config(), categories=[], labels={}, policies=dict(policies))
