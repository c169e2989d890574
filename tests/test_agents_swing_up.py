"""The energy swing-up (18): the gain condition, the adaptation (18b), the Lyapunov decrease."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import pendubot_gym  # noqa: F401
from agents.model import NominalModel
from agents.reference import ReferencePolicy
from agents.swing_up import EnergySwingUp
from pendubot_gym.dynamics.angles import wrap
from pendubot_gym.rollout.loop import run_lockstep

MODEL = NominalModel.from_params(control_dt=0.001)


def test_gain_condition_is_enforced():
    bound = EnergySwingUp.kd_ke_bound(MODEL)
    assert bound == pytest.approx(2 * MODEL.theta[0] * (MODEL.theta[3] + MODEL.theta[4]))
    EnergySwingUp(MODEL, KE=1.0, KD=1.01 * bound)
    with pytest.raises(ValueError, match="KD / KE"):
        EnergySwingUp(MODEL, KE=1.0, KD=0.99 * bound)


def test_denominator_positive_over_the_whole_state_space():
    sw = EnergySwingUp(MODEL, KE=1.0, KD=1.001 * EnergySwingUp.kd_ke_bound(MODEL))
    rng = np.random.default_rng(0)
    x = np.column_stack([rng.uniform(-np.pi, np.pi, 20000), rng.uniform(-np.pi, np.pi, 20000),
                         rng.uniform(-1, 1, 20000), rng.uniform(-1, 1, 20000)])
    terms = MODEL.terms(x)
    den = sw.KE * (MODEL.energy(x) - MODEL.e_top) + sw.KD * terms[:, 1]
    assert den.min() > 0


def test_adaptation_dead_zone_and_plain_law():
    sw = EnergySwingUp(MODEL, dw=0.1, delta=0.5, Dhat_max=1.0)
    dhat = np.zeros(3)
    out = sw.adapt(dhat, np.array([0.05, -0.5, 2.0]), 0.01)
    assert out[0] == 0.0  # inside the dead zone
    assert out[1] == pytest.approx(0.01 * 0.5 * 0.5)
    assert sw.adapt(np.array([0.999]), np.array([10.0]), 1.0)[0] == 1.0  # capped
    plain = EnergySwingUp(MODEL, robust=False)
    assert plain.initial_dhat == 0.0
    assert np.array_equal(plain.adapt(dhat, np.array([5.0, 5.0, 5.0]), 0.01), dhat)
    # The plain law ignores Dhat.
    x = np.array([[0.3, 0.2, 1.0, -1.0]])
    terms, e = MODEL.terms(x), MODEL.energy(x)
    assert plain.torque(x, terms, e, np.array([5.0])) == pytest.approx(plain.torque(x, terms, e, np.array([0.0])))
    assert sw.torque(x, terms, e, np.array([0.5]))[0] != pytest.approx(sw.torque(x, terms, e, np.array([0.0]))[0])


def test_lyapunov_function_decreases_on_the_frictionless_plant():
    """V = KE/2 Et^2 + KD/2 dqa^2 + KP/2 qt^2 is non-increasing under (18a) (continuous time:
    dV/dt = -dqa^2). Sampled at 0.2 ms with the midpoint evaluation, from hanging, with the
    supervisor's switch disabled."""
    dt = 0.0002
    kw = {"control_dt": dt, "sim_dt": dt, "friction": "none", "torque_limit": 50.0, "max_episode_steps": int(3.0 / dt)}
    env_id = "pendubot_gym/PendubotSwingUp-v0"
    policy = ReferencePolicy.from_env(gym.make(env_id, **kw), robust_swing_up=False, overrides={
        "swing_up_lead": 0.5, "supervisor": {"region": [1e-9, 1e-9, 1e-9, 1e-9], "fallback": None},
        "observer": {"compensate_swing_up": False}})
    r = run_lockstep(env_id, policy, [0], env_kwargs=kw, record=True)
    s = r.states[0]
    sw = policy.swing_up
    v = sw.KE / 2 * (MODEL.energy(s) - MODEL.e_top) ** 2 + sw.KD / 2 * s[:, 2] ** 2 \
        + sw.KP / 2 * wrap(s[:, 0] - np.pi / 2) ** 2
    assert np.abs(r.torque[0]).max() < policy.model.torque_limit  # no saturation: the theory applies
    k = int(0.1 / dt)
    v_coarse = v[::k]
    assert np.all(np.diff(v_coarse) <= 1e-4 * v[0])
    assert v[-1] < 0.05 * v[0]
