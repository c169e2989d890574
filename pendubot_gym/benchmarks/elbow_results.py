"""The elbow-friction study's results as types: what ``pendubot elbow-friction`` measured and its
``results.json`` (:meth:`ElbowStudyReport.to_json`).

Angles in rad (limit cycles: the larger of the two joints' half peak-to-peak over the last 2 s),
friction levels in N m (Coulomb ``g4``) or N m s/rad (viscous ``g6``), energies in J.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from pendubot_gym.benchmarks.records import from_json_dict, json_key, optional_field, to_json_dict

__all__ = ["EpisodeSummary", "HeldOut", "ScenarioRuns", "SweepCurve", "Obstruction", "BalanceLimitCycles",
           "StuckAuthority", "Evidence", "StudyMeta", "ElbowStudyReport"]


@dataclass(frozen=True)
class EpisodeSummary:
    """One policy's seeded episodes of one scenario (limit cycles and times over the successes,
    None without one; ``good``: a success with no limit cycle above the 5 mrad bar)."""

    n: int
    successes: int
    success_rate: float
    good: int
    good_rate: float
    limit_cycle_max_rad: float | None
    limit_cycle_median_rad: float | None
    median_time_to_balance: float | None  # s
    #: medians over the episodes: the final energy deficit and the work friction took per joint
    energy_budget_median_J: dict[str, float] | None = optional_field()  # noqa: N815 (the JSON key; J the unit)
    #: the extended reference: its estimate of the elbow's Coulomb level over the true one
    c_hat_over_true: dict[str, float] | None = optional_field()


@dataclass(frozen=True)
class HeldOut:
    """The extended reference on the held-out seeds (``seeds``: the first and the last)."""

    extended: EpisodeSummary
    seeds: list[int]


@dataclass(frozen=True)
class ScenarioRuns:
    """The C.1 friction scenario per reading of the friction mapping, by policy."""

    mapped: dict[str, EpisodeSummary]
    unit_level: dict[str, EpisodeSummary] = json_key("unit-level")
    mapped_held_out: HeldOut


@dataclass(frozen=True)
class SweepCurve:
    """Success against one kind of elbow friction, per level (``limit_cycle_median``: rad over the
    successes, NaN without one)."""

    levels: list[float]
    success: list[float]
    good: list[float]
    limit_cycle_median: list[float]


@dataclass(frozen=True)
class Obstruction:
    """Why a static linear balance cannot hold both a free and a locked elbow
    (:func:`pendubot_gym.benchmarks.elbow_study.static_feedback_obstruction`)."""

    b2: float
    b3: float
    phi_a: float
    phi_u: float
    k3_interval_for_k2_1: list[float]
    rigid_gravity: float
    conflict: bool


@dataclass(frozen=True)
class BalanceLimitCycles:
    """Balancing from near the top against a Coulomb elbow alone, per level."""

    levels: list[float]
    limit_cycle_median_rad: list[float]  # NaN where no episode stayed up
    upright_rate: list[float]


@dataclass(frozen=True)
class StuckAuthority:
    """What a sticking elbow lets the shoulder do, per Coulomb level."""

    levels: list[float]
    pump_per_rad: list[float]  # rad/s² per N m
    capture_band_rad: list[float]


@dataclass(frozen=True)
class Evidence:
    static_feedback_obstruction: dict[str, Obstruction]  # by plant
    lqr_damping_margin_Nms: float  # noqa: N815 (the JSON key; N m s/rad the unit)
    balance_limit_cycles: dict[str, BalanceLimitCycles]  # by policy
    stuck_authority: StuckAuthority


@dataclass(frozen=True)
class StudyMeta:
    """How the study was run."""

    command: str
    episodes: int
    seed: int
    held_out_seed: int
    sweep_episodes: int
    quick: bool
    figures: list[str]
    wall_seconds: float


@dataclass(frozen=True)
class ElbowStudyReport:
    """Everything the study reports (``meta``: set by the command)."""

    done_when: ScenarioRuns
    sweep: dict[str, dict[str, SweepCurve]]  # by policy, then kind ("coulomb", "viscous")
    compensated_rig: dict[str, dict[str, EpisodeSummary]]  # by elbow-motor model, then policy
    evidence: Evidence
    meta: StudyMeta | None = optional_field()

    def to_json(self) -> dict[str, Any]:
        """The ``results.json`` dict."""
        return to_json_dict(self)

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> ElbowStudyReport:
        """Read a ``results.json`` dict; a bad field raises ``ValueError`` naming it."""
        return from_json_dict(cls, data)
