"""RealAIGym's leaderboards v2 on our policies, as types: what ``compare --protocol realaigym-v2``
measured and its ``results.json``.

:class:`RealAIGymResults` holds one :class:`PolicyResult` per policy spec: the simulation
leaderboard's criteria and scores (:class:`SimulationScores`, with the run's trajectory for the
figure) and, where it ran, the robustness leaderboard's category scores
(:class:`RobustnessScores`) and per-level successes (:class:`RobustnessLevel`); and the check of
the batch against one run at a time (:class:`LoopCheck`). :meth:`RealAIGymResults.to_json` is
the ``results.json`` the report writes (the trajectories left out, RealAIGym's published rows
added). Their coordinates: ``x = (q1, q2, dq1, dq2)`` with ``q1`` from hanging.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np

from pendubot_gym.benchmarks.realaigym import leaderboard as lb
from pendubot_gym.benchmarks.records import from_json_dict, not_in_json, optional_field, to_json_dict

__all__ = ["SimulationScores", "SimTrajectory", "RobustnessScores", "RobustnessLevel", "LoopCheck", "PolicyResult",
           "RealAIGymResults"]


@dataclass(frozen=True)
class SimulationScores:
    """The simulation leaderboard v2 run of a policy: success (1 or 0), their criteria (s, J,
    N m, N m s, N² m² s, N m, rad²/s; NaN where the run diverged) and the v2 and v1 scores."""

    success: float
    swingup_time: float
    energy: float
    max_tau: float
    integ_tau: float
    tau_cost: float
    tau_smoothness: float
    velocity_cost: float
    score_v2: float
    score_v1: float


@dataclass(frozen=True)
class SimTrajectory:
    """The simulation run: ``t`` (N,) s, ``x`` (N, 4) (their coordinates), ``u`` (N, 2) N m."""

    t: np.ndarray
    x: np.ndarray
    u: np.ndarray


@dataclass(frozen=True)
class RobustnessScores:
    """The robustness leaderboard v2's category scores (fractions) and ``overall``, their mean."""

    model: float
    measurement_noise: float
    u_noise: float
    u_responsiveness: float
    delay: float
    perturbation: float
    overall: float


@dataclass(frozen=True)
class RobustnessLevel:
    """The runs of one robustness category at one level (and model parameter ``sub``)."""

    sub: str
    level: float
    runs: int
    successes: int
    passed: bool  # their rule: noise levels above 50 %, else the run's success


@dataclass(frozen=True)
class LoopCheck:
    """Runs of one policy's robustness benchmark stepped one at a time against the batch (s, ms)."""

    policy: str
    same_success: bool
    loop_runs: int
    loop_s: float
    loop_per_run_ms: float
    runs: int
    batched_s: float
    batched_per_run_ms: float
    loop_estimate_full_s: float  # the loop's time for every run, estimated per category
    ratio: float | None  # that estimate / the batched time


@dataclass(frozen=True, kw_only=True)
class PolicyResult:
    """Both leaderboards on one policy; the robustness fields are ``None`` where it did not run."""

    simulation: SimulationScores
    trajectory: SimTrajectory | None = not_in_json()
    robustness: RobustnessScores | None = optional_field()
    robustness_levels: dict[str, list[RobustnessLevel]] | None = optional_field()
    robustness_runs: int | None = optional_field()
    robustness_wall_s: float | None = optional_field()
    #: every run of the benchmark (not a sample, the rotor-inertia runs included)
    complete: bool | None = optional_field()
    include_rotor_inertia: bool | None = optional_field()
    sampled: bool | None = optional_field()
    wall_s: float  # both leaderboards


@dataclass(frozen=True)
class RealAIGymResults:
    """Both leaderboards on every policy (see the module docstring)."""

    protocol: str  # "realaigym-v2"
    seed: int  # of the noise draws and perturbation profiles
    sample: int | None  # robustness runs per category when sampled, else None
    command: str | None
    loop_check: LoopCheck | None
    policies: dict[str, PolicyResult]

    def to_json(self) -> dict[str, Any]:
        """The ``results.json`` dict: these results and RealAIGym's published rows."""
        return {**to_json_dict(self), "published": {"simulation_v2": lb.SIMULATION_V2,
                                                    "robustness_v2": lb.ROBUSTNESS_V2,
                                                    "real_hardware_v2": lb.REAL_HARDWARE_V2, "source": lb.SOURCE}}

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> RealAIGymResults:
        """Read a ``results.json`` dict (the published rows are not read back: they are constants);
        a bad field raises ``ValueError`` naming it."""
        return from_json_dict(cls, {k: v for k, v in data.items() if k != "published"})

    def with_command(self, command: str | None) -> RealAIGymResults:
        return dataclasses.replace(self, command=command)
