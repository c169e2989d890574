"""The comparison's results as types: what ``compare`` measured and its ``results.json``.

:class:`ComparisonResults` is one run of the comparison command: the plant, the protocol's
settings (:class:`ComparisonConfig`), the categories in words (:class:`CategoryDescription`),
each policy's :class:`PolicySummary` (one :class:`CategorySummary` per category it ran, with its
:class:`LevelSummary` rows), the trajectories the figures draw, the timing and the batched
speed-up (:class:`Speedup`). :meth:`ComparisonResults.to_json` is exactly the ``results.json``
the command writes (the trajectories left out); :meth:`ComparisonResults.from_json` reads one
back. Times are in s, angles in rad (``limit_cycle_qa``: half the peak-to-peak of ``qa - pi/2``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np

from pendubot_gym.benchmarks.records import from_json_dict, not_in_json, optional_field, to_json_dict

__all__ = ["LevelSummary", "CategorySummary", "PolicySummary", "CategoryDescription", "ComparisonConfig", "Timing",
           "LoopTime", "Speedup", "Trajectory", "ComparisonResults"]


@dataclass(frozen=True)
class LevelSummary:
    """The runs of a category at one level of one sub-parameter (``sub``: ``""`` where the
    category varies one quantity)."""

    sub: str
    level: float  # in the category's unit (its label)
    runs: int
    success: float  # fraction of the runs
    #: fraction of the runs that kept both angles in the success box for the final hold window
    held: float | None = optional_field()
    #: noise categories: the level passes (more than 50 % successes)
    passed: bool | None = optional_field()


@dataclass(frozen=True)
class CategorySummary:
    """One policy's numbers on one category."""

    runs: int
    successes: int
    success: float  # successes / runs
    score: float  # the category's robustness score (noise: passing levels; else successes / runs)
    diverged: int
    v2_score_mean: float  # RealAIGym's v2 score, mean over all runs (failures count 0)
    #: metric means (times: medians) over the successful runs, None without one
    metrics_over_successes: dict[str, float | None]
    levels: list[LevelSummary]
    wall_time_s: float
    env_steps: int
    threaded_runs: int
    held: int | None = optional_field()  # runs that kept the arm up (see LevelSummary.held)
    falls: int | None = optional_field()  # balance categories: runs that left the fall limits

    @property
    def count(self) -> str:
        """``successes/runs``."""
        return f"{self.successes}/{self.runs}"

    def metric(self, name: str) -> float | None:
        """A metric over the successful runs (None where there is none)."""
        return self.metrics_over_successes.get(name)


@dataclass(frozen=True)
class PolicySummary:
    """One policy's numbers: its categories (by name, in the order run) and robustness scores."""

    categories: dict[str, CategorySummary]
    robustness_score: float | None  # mean of the seven robustness categories' scores
    robustness_score_v2_six: float | None  # the same over RealAIGym v2's six
    tasks: tuple[str, ...] = ("swing_up", "balance")  # what the policy was built for

    def with_tasks(self, tasks: tuple[str, ...]) -> PolicySummary:
        return dataclasses.replace(self, tasks=tuple(tasks))


@dataclass(frozen=True)
class CategoryDescription:
    """A category in words and counts (a row of the report's categories table)."""

    name: str
    task: str  # "swing-up" or "balance"
    description: str  # what is varied
    sub_parameters: int
    levels: str  # "21", "5 × 21" or "50 random draws"
    runs_per_level: str  # "10", or "1-10" where it varies
    runs: int
    score: str  # how the score is computed
    realaigym: str  # how it differs from RealAIGym's v2 category
    one_run_per_level: bool


@dataclass(frozen=True)
class ComparisonConfig:
    """The settings of a comparison run."""

    command: str
    protocol: str  # the protocol in words
    env_id: str
    env_kwargs: dict[str, Any]
    duration: float  # episode length (s)
    control_dt: float  # s
    sim_dt: float  # s
    success_rule: str
    seed: int
    episodes: int
    levels: int
    repeats: int
    pulse_runs: int
    policies: list[str]
    notes: list[str]


@dataclass(frozen=True)
class Timing:
    """Wall times of the run (s) and the machine they ran on."""

    total_s: float
    per_policy_s: dict[str, float]
    load_start: float | None  # 1-minute load average (None where the OS has none)
    load_end: float | None
    cores: int | None
    numba_threads: int
    torch_threads: int


@dataclass(frozen=True)
class LoopTime:
    """The one-env-at-a-time loop on one category."""

    loop_runs: int
    loop_per_run_ms: float
    runs: int  # the category's runs


@dataclass(frozen=True)
class Speedup:
    """The batched robustness benchmark of one policy against the same runs stepped one env at a time."""

    policy: str
    plant: str
    runs: int
    env_steps: int
    control_steps: int
    batched_s: float
    batched_per_run_ms: float
    loop_runs: int
    loop_s: float
    loop_per_run_ms: float
    same_success: bool
    ratio: float  # estimated loop time of all runs / batched time
    loop_estimate_full_s: float
    per_category: dict[str, LoopTime]
    substeps: int  # plant steps per control step
    threads: str
    threaded_runs: int
    load_loop_start: float | None
    load_loop_end: float | None


@dataclass(frozen=True)
class Trajectory:
    """One episode for the figures: times ``t`` (T,) s, ``states`` (T, 4) ``(qa, qu, dqa, dqu)``
    (``qa`` from the horizontal, ``qu`` relative), shoulder ``torque`` (T,) N m."""

    t: np.ndarray
    states: np.ndarray
    torque: np.ndarray
    seed: int
    success: bool


@dataclass
class ComparisonResults:
    """One comparison run (see the module docstring)."""

    plant: str
    config: ComparisonConfig
    categories: list[CategoryDescription]
    labels: dict[str, str]  # each category's level label (axis text)
    policies: dict[str, PolicySummary]
    #: the first nominal and the first balance episode of each policy (for the figures)
    trajectories: dict[str, Trajectory] = not_in_json(default_factory=dict)
    balance_trajectories: dict[str, Trajectory] = not_in_json(default_factory=dict)
    timing: Timing | None = None
    speedup: list[Speedup] = dataclasses.field(default_factory=list)

    def to_json(self) -> dict[str, Any]:
        """The ``results.json`` dict."""
        return to_json_dict(self)

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> ComparisonResults:
        """Read a ``results.json`` dict; a bad field raises ``ValueError`` naming it."""
        return from_json_dict(cls, data)
