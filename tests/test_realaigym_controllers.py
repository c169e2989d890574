"""Trajectory optimisation (pendubot_gym.training.trajopt), the controllers built on it and the
shipped RealAIGym controller (models/realaigym_trajopt_tvlqr)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from agents.balance import LQRBalancer
from agents.policy import Policy
from agents.trajectory import TrajectoryPolicy, nominal_model
from pendubot_gym.benchmarks.realaigym import protocol as rp
from pendubot_gym.benchmarks.realaigym import scoring as sc
from pendubot_gym.dynamics import realaigym_params as pl
from pendubot_gym.policies import controller_folder as ct
from pendubot_gym.training import trajopt as to

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = ROOT / "models" / "realaigym_trajopt_tvlqr"


@pytest.fixture(scope="module")
def shipped():
    return ct.load_controller(SHIPPED, rp.make_policy)


def test_rollout_is_the_benchmarks_plant():
    u = 2.0 * np.sin(np.arange(400) * 0.02)
    x = to.rollout(u[None])[0]

    class Replay(Policy):
        def __init__(self):
            self.k = 0

        def reset(self):
            self.k = 0

        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            a = u[self.k] / 6.0 if self.k < u.size else 0.0
            self.k += 1
            return np.full((np.shape(obs)[0], 1), a, dtype=np.float32), None

    out = rp.simulate(Replay(), [rp.Run("simulation", 0.0)], record=True)
    uu = 6.0 * (u / 6.0).astype(np.float32).astype(np.float64)
    xx = to.rollout(uu[None])[0]
    assert np.abs(pl.to_ours(out.x[0, :401]) - xx).max() < 1e-12
    assert np.abs(x - xx).max() < 1e-4


def test_surrogate_equals_the_scorer_on_its_trajectory(shipped):
    """The optimiser's criteria are the scorer's: on the shipped trajectory (which comes to rest at
    the top) they agree with the benchmark's scoring of the full run to a few parts in a thousand."""
    traj = np.load(SHIPPED / "trajectory.npz")
    _, terms = to.swingup_cost(traj["u"][None], 0.0)
    res = rp.simulation_benchmark(shipped)
    for k in ("energy", "tau_cost", "tau_smoothness", "velocity_cost"):
        assert terms[k][0] == pytest.approx(res[k], rel=3e-3), k
    assert terms["swingup_time"][0] == pytest.approx(res["swingup_time"], abs=0.003)


def test_optimize_lowers_the_cost():
    # a short budget from the shipped trajectory's first stage warm start: the cost falls
    n = 900
    t = to.DT * np.arange(n)
    u0 = 1.5 * np.sin(2 * np.pi * 0.6 * t) * np.clip((1.8 - t) / 0.3, 0, 1)
    p_term = LQRBalancer(nominal_model(), discrete=True).P
    before = to._true_cost(to.rollout(u0[None])[0], u0, 10.0, p_term, 5.9, branch=(0, 0))
    sol = to.optimize(u0, w_term=10.0, iterations=15, branch=(0, 0))
    assert sol.cost < 0.2 * before
    assert sol.x.shape == (n + 1, 4) and np.abs(sol.u).max() <= 6.0


def test_tvlqr_tracks_from_a_perturbed_start():
    traj = np.load(SHIPPED / "trajectory.npz")
    u, x, k = traj["u"], traj["x"], traj["K"]
    model = nominal_model()
    q = (3.0, 10.0, 0.3, 1.0)
    gains = to.tvlqr(x, u, np.diag(q), 10.0, LQRBalancer(model, Q=q, R=10.0, discrete=True).P)
    assert np.allclose(gains, k, rtol=1e-6, atol=1e-9)  # the shipped gains are this design's
    # with feedback, a start 0.1 rad off still ends on the trajectory; open loop it does not
    pol = TrajectoryPolicy(u, x, gains, Q=q, R=10.0)
    x0 = x[0] + np.array([0.1, -0.1, 0.0, 0.0])
    xs = x0[None].copy()
    p = pl.LEADERBOARD.model_vector()[None]
    from pendubot_gym.dynamics import kernel

    pol.reset()
    st = np.zeros(1, dtype=np.int64)
    for step in range(u.size):
        a, _ = pol.predict(rp._observation(xs), episode_start=np.array([step == 0]))
        kernel.integrate_batch(xs, np.array([float(a[0, 0]) * 6.0]), np.zeros(1), p, np.full(1, to.DT),
                               np.ones(1, dtype=np.int64), np.inf, st)
    err = xs[0] - x[-1]
    assert np.abs(err[:2]).max() < 0.05
    xo = to.rollout(u[None], x0=x0)[0, -1]
    assert np.abs(xo[:2] - x[-1, :2]).max() > 0.3


def test_fallback_takes_over_far_from_the_trajectory():
    class Const(Policy):
        def __init__(self, a):
            self.a = a

        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            return np.full((np.shape(obs)[0], 1), self.a, dtype=np.float32), None

    traj = np.load(SHIPPED / "trajectory.npz")
    prim = TrajectoryPolicy(traj["u"], traj["x"], traj["K"])
    pol = ct.FallbackPolicy(prim, Const(0.5), after=10**9, max_deviation=0.5)
    hanging = rp._observation(np.array([[-np.pi / 2, 0, 0, 0], [-np.pi / 2 + 1.0, 0, 0, 0]]))
    a, _ = pol.predict(hanging, episode_start=np.ones(2, dtype=bool))
    assert a[1, 0] == np.float32(0.5) and a[0, 0] != np.float32(0.5)
    a, _ = pol.predict(hanging[[0, 0]])  # row 1 stays with the fallback for good
    assert a[1, 0] == np.float32(0.5)


def test_trajectory_policy_refuses_bad_shapes(tmp_path):
    with pytest.raises(ValueError, match="shapes"):
        TrajectoryPolicy(np.zeros(5), np.zeros((5, 4)), np.zeros((5, 4)))
    with pytest.raises(ValueError, match="non-finite"):
        TrajectoryPolicy(np.array([np.nan]), np.zeros((2, 4)), np.zeros((1, 4)))
    with pytest.raises(FileNotFoundError):
        ct.load_controller(tmp_path, rp.make_policy)


def test_shipped_controller_beats_the_simulation_leaderboard(shipped):
    res = rp.simulation_benchmark(shipped)
    assert res["success"] == 1.0
    assert res["score_v2"] > 0.682  # History-SAC, the best published simulation v2 score
    assert res["score_v2"] == pytest.approx(json.loads((SHIPPED / "evaluation.json").read_text())
                                            ["simulation_v2"]["score_v2"], abs=1e-9)
    again = sc.score_trajectory(res["t"], res["x"], res["u"])
    assert again["score_v2_simulation"] == res["score_v2"]


def test_shipped_controller_beats_the_robustness_leaderboard(shipped):
    """Seed 0 of the robustness benchmark v2 (all 722 runs) as recorded in evaluation.json, above
    AR-EAPO's 0.913."""
    rob = rp.robustness_benchmark(shipped, seed=0)
    assert len(rob.runs) == 722 and rob.include_rotor_inertia
    want = json.loads((SHIPPED / "evaluation.json").read_text())["robustness_v2"]["seed_0"]["scores"]
    assert rob.scores() == pytest.approx(want, abs=1e-12)
    assert rob.scores()["overall"] > 0.913
