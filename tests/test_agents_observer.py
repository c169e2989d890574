"""The nonlinear disturbance observer: convergence to a constant disturbance, in both discretisations."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import pendubot_gym  # noqa: F401
from agents.model import NominalModel
from agents.observer import DisturbanceObserver
from agents.reference import ReferencePolicy


@pytest.mark.parametrize("discretization", ["euler", "exact"])
@pytest.mark.parametrize("dt", [0.001, 0.01])
def test_estimate_converges_to_a_constant_disturbance_on_the_sampled_model(discretization, dt):
    """Rows with different constant disturbances, a moving arm and varying torque: the estimate
    converges geometrically to each row's disturbance."""
    model = NominalModel.from_params(control_dt=dt)
    obs = DisturbanceObserver(50.0, dt, discretization)
    omega = np.array([-7.0, 0.0, 3.5])
    x = np.array([[0.3, 0.5, 1.0, -2.0], [1.0, -1.0, 0.0, 0.5], [-1.0, 2.0, -0.5, 0.2]])
    z = obs.initial_z(x[:, 2])
    rng = np.random.default_rng(0)
    n = int(round(1.0 / dt))
    for _ in range(n):
        terms = model.terms(x)
        tau = 0.2 * rng.standard_normal(3)
        z = obs.update(z, x[:, 2], terms[:, 0], terms[:, 1], tau)
        # The sampled plant the observer models: velocities advance by dt * acceleration.
        acc_a = terms[:, 0] + terms[:, 1] * tau + omega
        acc_u = terms[:, 2] + terms[:, 3] * tau
        x = x + dt * np.column_stack([x[:, 2], x[:, 3], acc_a, acc_u])
    est = obs.estimate(z, x[:, 2])
    assert np.allclose(est, omega, atol=1e-6 * max(1.0, np.abs(omega).max()))


def test_euler_observer_is_the_euler_step_of_the_continuous_observer():
    obs = DisturbanceObserver(80.0, 0.001, "euler")
    lg, dt = 80.0, 0.001
    z, dqa, fa, ga, tau = 0.3, 1.2, -4.0, 100.0, 0.05
    expected = z + dt * (-lg * z - lg * (lg * dqa + fa + ga * tau))
    assert obs.update(np.array([z]), np.array([dqa]), np.array([fa]), np.array([ga]), np.array([tau]))[0] == \
        pytest.approx(expected, rel=1e-12)
    assert obs.velocity_gain == pytest.approx(lg)


def test_observer_parameter_checks():
    with pytest.raises(ValueError):
        DisturbanceObserver(0.0, 0.001)
    with pytest.raises(ValueError):
        DisturbanceObserver(300.0, 0.01, "euler")  # L dt >= 2
    assert DisturbanceObserver(300.0, 0.01, "exact").beta == pytest.approx(1 - math.exp(-3.0))


def test_constant_external_torque_is_estimated_and_cancelled_on_the_env():
    """Frictionless plant, a constant 0.1 N m external torque on the shoulder while balancing:
    Omega_a = Ga * 0.1; the observer-based law estimates it and returns the arm to the top."""
    env = gym.make("pendubot_gym/PendubotSwingUp-v0", control_dt=0.001, friction="none",
                   torque_pulses=[(0.0, 100.0, 0.1, 0.0)], max_episode_steps=4000)
    policy = ReferencePolicy.from_env(env)
    obs, info = env.reset(seed=0, options={"state": (math.pi / 2 + 0.02, -0.02, 0.0, 0.0)})
    state = None
    for _ in range(4000):
        action, state = policy.predict(obs, state)
        obs, _, terminated, truncated, info = env.step(action)
        assert not terminated
    x = info["state"]
    ga = policy.model.terms(x[None])[0, 1]
    omega_hat = state[0, policy.column("omega_hat")]
    assert omega_hat == pytest.approx(ga * 0.1, rel=1e-3)
    assert abs(x[0] - math.pi / 2) < 1e-4 and abs(x[1]) < 1e-4
