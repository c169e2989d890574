"""Both-row observer, its torques, the inertia/bias recovered from the kernel, the Coulomb fit."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import pendubot_gym  # noqa: F401
from agents.elbow_observer import CoulombEstimator, JointObserver
from agents.model import NominalModel
from pendubot_gym.dynamics import kernel


@pytest.mark.parametrize("preset", ["eom2015", "dfki_c1", "dfki_c1_hw"])
def test_inertia_and_bias_reproduce_the_kernel(preset):
    model = NominalModel.from_params(preset)
    rng = np.random.default_rng(0)
    x = rng.uniform([-4, -4, -8, -8], [4, 4, 8, 8], (50, 4))
    terms = model.terms(x)
    m11, m12, ha, hu = model.inertia_and_bias(terms)
    th2 = model.m22
    for i in range(0, 50, 7):
        for tau, tau_u in ((0.0, 0.0), (1.3, 0.0), (-0.4, 0.25)):
            ddq = kernel.rhs(x[i], tau, tau_u, model.p)[2:]
            # M ddq + h = (tau, tau_u): eq. (3) without friction
            assert m11[i] * ddq[0] + m12[i] * ddq[1] + ha[i] == pytest.approx(tau, abs=1e-9)
            assert m12[i] * ddq[0] + th2 * ddq[1] + hu[i] == pytest.approx(tau_u, abs=1e-9)
    # M is the mass matrix: symmetric positive definite, m12 = th2 + th3 cos qu
    assert np.all(m11 * th2 - m12**2 > 0)
    assert np.allclose(m12, model.theta[1] + model.rotor[1] + model.theta[2] * np.cos(x[:, 1]))


def test_estimates_converge_to_constant_disturbances_on_the_sampled_model():
    model = NominalModel.from_params("dfki_c1", 6.0, 0.002)
    obs = JointObserver(model, 100.0)
    omega = np.array([[0.7, -2.0]])
    dq = np.array([[0.3, -0.1]])
    z = obs.initial_z(dq)
    terms = model.terms(np.array([[1.0, 0.2, 0.3, -0.1]]))
    tau = np.array([0.4])
    for _ in range(200):
        acc = terms[:, [0, 2]] + terms[:, [1, 3]] * tau[:, None] + omega
        z = obs.update(z, dq, terms, tau)
        dq = dq + model.control_dt * acc
    assert np.allclose(obs.estimate(z, dq), omega, atol=1e-12)


def test_constant_elbow_torque_is_estimated_on_the_env():
    kw = dict(params="dfki_c1", torque_limit=6.0, control_dt=0.002, sim_dt=0.002, friction="none", init_noise=0.0,
              torque_pulses=[(0.0, 100.0, 0.0, 0.1)])
    env = gym.make("pendubot_gym/PendubotSwingUp-v0", **kw)
    model = NominalModel.from_env(env)
    obs = JointObserver(model, 100.0)
    _, info = env.reset(seed=0)
    x = info["state"][None, :].copy()
    z = obs.initial_z(x[:, 2:])
    est = []
    for k in range(1000):
        tau = np.array([np.float32(0.5 * np.sin(np.pi * k * 0.002) / 6.0) * 6.0])
        terms = model.terms(x)
        est.append(obs.torques(obs.estimate(z, x[:, 2:]), terms))
        z = obs.update(z, x[:, 2:], terms, tau)
        _, _, _, _, info = env.step(np.array([tau[0] / 6.0], dtype=np.float32))
        x = info["state"][None, :].copy()
    est = np.array(est)[:, :, 0]
    assert est[0, 1] == 0.0
    assert abs(est[25, 1] - 0.1) < 0.02  # 5 / L later
    assert np.abs(est[200:, 1] - 0.1).max() < 5e-3  # the lag of a moving arm only
    assert np.abs(est[200:, 0]).max() < 1e-2  # nothing on the shoulder


def test_coulomb_estimator_recovers_the_law_from_sliding_samples():
    est = CoulombEstimator(v_min=0.1, n_min=20)
    rng = np.random.default_rng(1)
    sums = np.zeros((3, 5))
    c, b = np.array([0.19, 0.05, 0.0]), np.array([1e-3, 0.0, 2e-3])
    for k in range(60):
        dqu = rng.uniform(-6, 6, 3)
        dqu[k % 3] = 0.05  # below v_min: ignored
        d_u = -(c * np.sign(dqu) + b * dqu)
        d_u[np.abs(dqu) <= 0.1] = 123.0  # would spoil the fit if used
        sums = est.update(sums, dqu, d_u)
        if k == 10:
            assert not est.estimate(sums)[2].any()
    c_hat, b_hat, known = est.estimate(sums)
    assert known.all()
    assert np.allclose(c_hat, c, atol=1e-12) and np.allclose(b_hat, b, atol=1e-12)
    # a negative fit is clipped at 0
    neg = est.update(np.zeros((1, 5)), np.array([1.0]), np.array([0.5]))
    for _ in range(30):
        neg = est.update(neg, np.array([2.0]), np.array([0.5]))
        neg = est.update(neg, np.array([-1.5]), np.array([-0.5]))
    assert est.estimate(neg)[0][0] == 0.0
    with pytest.raises(ValueError, match="n_min"):
        CoulombEstimator(n_min=1)
