"""The shipped swing-up tracker for RealAIGym's leaderboards (``pendubot realaigym-optimize``):
an optimised swing-up tracked by time-varying LQR, saved as a controller folder and evaluated.

1. iLQR (:func:`pendubot_gym.training.trajopt.optimize`) from a gentle sine warm start (amplitude
   N m at a frequency over the warm-up horizon) to upright without an elbow revolution;
2. the horizon extended to ``duration`` s and iLQR again, asking for the tip up from ``up_from`` s
   (the swing-up time in the score);
3. time-varying LQR along the result (weights ``Q``, ``R``) and the top's LQR after it (the same
   weights; a stiffer one, ``R_strong``, beyond ``strong_above`` rad from upright); the reference
   controller takes over for good where an angle is more than ``max_deviation`` rad off the
   trajectory (:class:`pendubot_gym.policies.controller_folder.FallbackPolicy`);
4. saved to a folder (``controller.yaml``, ``trajectory.npz``) and evaluated by the exact
   simulation benchmark and the robustness benchmark at the given seeds.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from agents.balance import LQRBalancer
from agents.trajectory import TrajectoryPolicy, nominal_model
from pendubot_gym.benchmarks.realaigym import protocol as rp
from pendubot_gym.training import trajopt as to

__all__ = ["TrackerDesign", "check_weights", "build_tracker"]


@dataclass(frozen=True)
class TrackerDesign:
    """The tracker's settings (s, Hz, N m; ``Q`` on ``(qa - pi/2, qu, dqa, dqu)``, ``R`` on the
    torque); see the module docstring for each step's use of them."""

    warm_duration: float = 1.8
    warm_frequency: float = 0.6
    warm_amplitude: float = 1.5
    duration: float = 2.2
    up_from: float = 1.3
    iterations: int = 120
    terminal_weight: float = 10.0
    Q: tuple[float, float, float, float] = (3.0, 10.0, 0.3, 1.0)
    R: float = 10.0
    R_strong: float = 1.0
    strong_above: float = 0.2
    max_deviation: float = 1.0


def check_weights(design: TrackerDesign) -> LQRBalancer:
    """The top's LQR of ``design``'s weights; ``ValueError`` (or an ``ArithmeticError`` /
    ``LinAlgError``) for weights without a stabilising LQR, the stiffer one's included."""
    if design.duration < design.warm_duration or design.up_from >= design.duration:
        raise ValueError(f"need --warm-duration <= --duration and --up-from < --duration, got "
                         f"{design.warm_duration:g}, {design.duration:g}, {design.up_from:g}")
    model = nominal_model()
    top = LQRBalancer(model, Q=design.Q, R=design.R, discrete=True)
    LQRBalancer(model, Q=design.Q, R=design.R_strong, discrete=True)
    return top


def build_tracker(design: TrackerDesign, out: str | Path, seeds: list[int]) -> dict[str, Any]:
    """Optimise, save to ``out`` (an existing folder) and evaluate (``seeds``: the robustness
    benchmark's); ``{"evaluation": evaluation.json's content, "optimiser": first stage's and final
    cost and terms, "wall_time_s": the design's seconds, evaluation excluded}``."""
    out = Path(out)
    top = check_weights(design)
    model = nominal_model()
    t0 = time.perf_counter()
    n0 = int(round(design.warm_duration / to.DT))
    t = to.DT * np.arange(n0)
    u0 = design.warm_amplitude * np.sin(2 * math.pi * design.warm_frequency * t) * np.clip(
        (design.warm_duration - t) / 0.3, 0.0, 1.0)
    first = to.optimize(u0, w_term=design.terminal_weight, iterations=design.iterations, branch=(0, 0))
    n = int(round(design.duration / to.DT))
    u1 = np.concatenate([first.u, np.zeros(n - n0)])
    sol = to.optimize(u1, w_term=design.terminal_weight, iterations=design.iterations, branch=(0, 0),
                      up_from=design.up_from)
    q = tuple(design.Q)
    gains = to.tvlqr(sol.x, sol.u, np.diag(q), design.R, top.P)
    primary = TrajectoryPolicy(sol.u, sol.x, gains, q, design.R, model, R_strong=design.R_strong,
                               strong_above=design.strong_above)
    fallback = {"policy": "reference", "max_deviation": design.max_deviation}
    primary.save(out, description="iLQR swing-up for the v2 score, tracked by TVLQR, LQR at the top; the "
                 "reference takes over when the arm is far off the trajectory", fallback=fallback)
    wall = time.perf_counter() - t0
    evaluation = rp.evaluate_folder(out, seeds)
    return {"evaluation": evaluation, "wall_time_s": wall,
            "optimiser": {"first_stage_cost": first.cost, "cost": sol.cost, "terms": sol.terms}}
