"""The disturbance-shifted equilibrium (S1) and the LQR about it (S2)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from agents.balance import LQRBalancer, balance_error
from agents.extended import MODES, ExtendedReferencePolicy
from agents.model import NominalModel
from agents.shifted_balance import ShiftedBalancer
from pendubot_gym.benchmarks.elbow_study import PLANT_KWARGS, POLICIES, run_episodes
from pendubot_gym.dynamics import kernel
from pendubot_gym.policies.spec import load_policy


@pytest.fixture(scope="module")
def balancer():
    model = NominalModel.from_params("dfki_c1", 6.0, 0.002)
    return ShiftedBalancer(LQRBalancer(model, discrete=True))


@pytest.mark.parametrize("d_a, d_u", [(0.0, 0.1), (0.2, -0.3), (-0.1, 0.7), (0.05, 0.0)])
def test_shifted_point_is_an_equilibrium_of_the_kernel(balancer, d_a, d_u):
    qu_ss, tau_ss = balancer.equilibrium(np.array([d_a]), np.array([d_u]))
    x = np.array([math.pi / 2, qu_ss[0], 0.0, 0.0])
    # the shoulder torque plus d_a on the shoulder, d_u on the elbow: no acceleration
    dx = kernel.rhs(x, tau_ss[0] + d_a, d_u, balancer.lqr.model.p)
    assert np.allclose(dx, 0.0, atol=1e-12)
    assert qu_ss[0] == pytest.approx(-math.asin(d_u / balancer.lqr.model.theta[4]), abs=1e-15)


def test_without_disturbance_the_law_is_the_papers_lqr(balancer):
    rng = np.random.default_rng(0)
    x = np.array([math.pi / 2, 0.0, 0.0, 0.0]) + rng.normal(0, 0.1, (20, 4))
    zero = np.zeros(20)
    assert np.array_equal(balancer.torque(x, zero, zero), -(balance_error(x) @ balancer.lqr.K))


def test_set_point_is_capped(balancer):
    th5 = balancer.lqr.model.theta[4]
    qu_ss, tau_ss = balancer.equilibrium(np.array([0.0]), np.array([10.0]))
    assert qu_ss[0] == pytest.approx(-math.asin(0.5)) and tau_ss[0] == pytest.approx(0.5 * th5)
    with pytest.raises(ValueError, match="max_ratio"):
        ShiftedBalancer(balancer.lqr, max_ratio=1.0)


def test_constant_elbow_torque_leaves_no_offset_and_no_limit_cycle():
    """A constant 0.1 N m on a frictionless elbow: the extended reference (free mode) rests at the
    shifted equilibrium, its estimate equals the torque; the paper's (40) balances far off."""
    kw = {**PLANT_KWARGS, "friction": "none", "torque_pulses": [(0.0, 100.0, 0.0, 0.1)]}
    options = [{"state": [math.pi / 2 + 0.02, -0.03, 0.0, 0.1]}]
    model = NominalModel.from_params("dfki_c1", 6.0, 0.002)
    qu_ss = -math.asin(0.1 / model.theta[4])
    r = run_episodes(lambda env: load_policy(POLICIES["extended"], env), kw, [0], duration=5.0, options=options,
                     keep_policy_state=True)
    final = r.states[0, -1]
    assert final[0] == pytest.approx(math.pi / 2, abs=1e-5)
    assert final[1] == pytest.approx(qu_ss, abs=1e-5)
    assert np.ptp(r.states[0, -500:, :2], axis=0).max() < 1e-4  # at rest: no limit cycle
    ps = r.final_policy_state[0]
    assert ps[ExtendedReferencePolicy.column("mode")] == MODES["free"]
    assert ps[ExtendedReferencePolicy.column("d_u")] == pytest.approx(0.1, abs=1e-6)
    assert abs(ps[ExtendedReferencePolicy.column("d_a")]) < 1e-6
    paper = run_episodes(lambda env: load_policy(POLICIES["paper"], env), kw, [0], duration=5.0, options=options)
    assert abs(paper.states[0, -1, 0] - math.pi / 2) > 0.3  # (40) cannot see the elbow's torque
