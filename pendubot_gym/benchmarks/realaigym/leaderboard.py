"""RealAIGym's published pendubot leaderboards (their numbers, as published); the table of ours
beside them is :func:`pendubot_gym.reporting.realaigym.leaderboard_table`.

Source: https://dfki-ric-underactuated-lab.github.io/real_ai_gym_leaderboard/ (the pendubot
simulation performance v1 and v2, simulation robustness v2 and real-system v2 pages), read
2026-12. The criteria are published rounded (2-3 decimals), so a score recomputed from a row
agrees with the published one to a few thousandths (tested), not exactly; the exact check of the
scorer is on their published trajectories (``tests/data/realaigym``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

__all__ = ["SIMULATION_V2", "SIMULATION_V1", "ROBUSTNESS_V2", "REAL_HARDWARE_V2", "SOURCE"]

SOURCE = "https://dfki-ric-underactuated-lab.github.io/real_ai_gym_leaderboard/"

_V2_KEYS = ("swingup_time", "energy", "tau_cost", "tau_smoothness", "velocity_cost", "score")
_V1_KEYS = ("swingup_time", "energy", "max_tau", "integ_tau", "tau_cost", "tau_smoothness", "velocity_cost", "score")
_ROB_KEYS = ("model", "measurement_noise", "u_noise", "u_responsiveness", "delay", "perturbation", "overall")


def _rows(keys: Sequence[str], table: Mapping[str, Sequence[float]]) -> dict[str, dict[str, float]]:
    return {name: dict(zip(keys, values, strict=True)) for name, values in table.items()}


#: Pendubot simulation performance leaderboard v2 (each run a success): criteria and score.
SIMULATION_V2 = _rows(_V2_KEYS, {
    "History SAC": (1.15, 7.67, 2.36, 0.007, 62.07, 0.682),
    "AR-EAPO": (1.15, 7.72, 2.43, 0.01, 64.33, 0.659),
    "evolsac": (0.71, 9.83, 4.37, 0.014, 58.15, 0.596),
    "iLQR Riccati Gains": (4.13, 9.53, 1.25, 0.005, 211.34, 0.536),
    "TVLQR": (4.13, 9.53, 1.26, 0.007, 211.12, 0.526),
    "mcpilco": (1.14, 8.35, 2.42, 0.054, 114.26, 0.48),
    "iLQR MPC stabilization": (4.12, 9.91, 1.77, 0.083, 211.98, 0.353),
})

#: Pendubot simulation performance leaderboard v1 (an older model of the rig; its score formula).
SIMULATION_V1 = _rows(_V1_KEYS, {
    "mcpilco": (1.43, 12.67, 2.4, 3.48, 7.77, 0.07, 94.68, 0.891),
    "SAC LQR": (0.66, 9.29, 5.0, 2.14, 8.51, 0.174, 44.99, 0.876),
    "iLQR MPC": (0.65, 9.98, 6.0, 2.39, 10.56, 0.026, 44.16, 0.861),
    "iLQR Riccati Gains": (4.2, 9.06, 1.66, 2.64, 1.97, 0.008, 137.2, 0.847),
    "iLQR MPC stabilization": (4.19, 9.14, 1.75, 2.8, 2.04, 0.019, 136.95, 0.845),
    "TVLQR": (4.2, 9.06, 2.82, 2.57, 2.0, 0.031, 137.31, 0.827),
    "DQN LQR": (1.95, 14.44, 5.0, 5.92, 25.44, 1.452, 34.79, 0.815),
    "Energy PFL": (4.8, 53.75, 3.0, 12.28, 33.06, 0.136, 870.16, 0.594),
})

#: Pendubot simulation robustness leaderboard v2: category scores (fractions) and overall.
ROBUSTNESS_V2 = _rows(_ROB_KEYS, {
    "AR-EAPO": (0.876, 0.810, 1.0, 1.0, 0.810, 0.98, 0.913),
    "evolsac": (0.752, 0.571, 1.0, 1.0, 0.714, 0.68, 0.786),
    "History SAC": (0.681, 0.476, 1.0, 1.0, 1.0, 0.46, 0.770),
    "TVLQR": (0.629, 0.905, 1.0, 1.0, 0.429, 0.64, 0.767),
    "iLQR MPC stabilization": (0.319, 0.905, 1.0, 1.0, 0.381, 0.44, 0.674),
    "mcpilco": (0.248, 0.762, 0.619, 0.952, 0.286, 0.82, 0.614),
    "iLQR Riccati Gains": (0.052, 0.381, 0.095, 0.857, 0.143, 0.0, 0.255),
})

#: Pendubot real-system leaderboard v2: successes of 10, the best run's criteria, best and
#: average score (real-hardware normalisers).
REAL_HARDWARE_V2 = {
    "MC-PILCO": {"successes": 10, "swingup_time": 1.37, "energy": 11.66, "tau_cost": 8.93, "tau_smoothness": 0.54,
                 "velocity_cost": 84.61, "best": 0.598, "average": 0.591},
    "ilqr_tvlqr_lqr": {"successes": 8, "swingup_time": 4.12, "energy": 34.02, "tau_cost": 51.88,
                       "tau_smoothness": 0.643, "velocity_cost": 242.34, "best": 0.227, "average": 0.175},
    "sac_lqr": {"successes": 4, "swingup_time": 0.67, "energy": 37.12, "tau_cost": 78.7, "tau_smoothness": 0.774,
                "velocity_cost": 114.04, "best": 0.338, "average": 0.124},
}
