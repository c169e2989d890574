"""LQR balancing (36)-(39) and the observer-based law (40)."""

from __future__ import annotations

import control
import gymnasium as gym
import numpy as np
import pytest

import pendubot_gym  # noqa: F401
from agents.balance import LQRBalancer, balance_error
from agents.model import NominalModel
from agents.reference import ReferencePolicy
from pendubot_gym.benchmarks.paper import PAPER_START, limit_cycle_amplitude
from pendubot_gym.rollout.loop import run_lockstep


def test_lqr_gain_equals_python_control_for_35():
    model = NominalModel.from_params(control_dt=0.001)
    q, r = (10.0, 10.0, 1.0, 1.0), 1.0
    bal = LQRBalancer(model, Q=q, R=r)
    a, b = model.linearization()
    k, _, _ = control.lqr(a, b, np.diag(q), r)
    assert np.allclose(bal.K, np.asarray(k).ravel(), rtol=1e-10)
    # The closed loop of (35) is stable.
    assert np.linalg.eigvals(a - b @ bal.K[None]).real.max() < 0


def test_discrete_lqr_equals_dlqr_on_the_zoh_model_and_is_stable_at_10ms():
    model = NominalModel.from_params(control_dt=0.01)
    q, r = (10.0, 10.0, 1.0, 1.0), 1.0
    bal = LQRBalancer(model, Q=q, R=r, discrete=True)
    ad, bd = model.discrete_linearization()
    k, _, _ = control.dlqr(ad, bd, np.diag(q) * 0.01, r * 0.01)
    assert np.allclose(bal.K, np.asarray(k).ravel(), rtol=1e-10)
    assert np.abs(np.linalg.eigvals(ad - bd @ bal.K[None])).max() < 1
    # The continuous gain is unstable when held for 10 ms: why the discrete design exists.
    k_c = LQRBalancer(model, Q=q, R=r).K
    assert np.abs(np.linalg.eigvals(ad - bd @ k_c[None])).max() > 1


def test_balance_error_wraps_angles():
    e = balance_error(np.array([[np.pi / 2 + 2 * np.pi + 0.1, -2 * np.pi - 0.2, 1.0, -1.0]]))
    assert np.allclose(e, [[0.1, -0.2, 1.0, -1.0]])


def test_observer_based_law_removes_the_lqr_limit_cycle():
    """Default friction on the shoulder, the paper's start near the top, 1 ms, 8 s: the LQR
    alone keeps a limit cycle; the observer-based law (40) reduces its amplitude by >= 10x."""
    env_id = "pendubot_gym/PendubotSwingUp-v0"
    kw = {"control_dt": 0.001, "max_episode_steps": 8000}
    amp = {}
    for use_observer in (False, True):
        policy = ReferencePolicy.from_env(gym.make(env_id, **kw), use_observer=use_observer)
        r = run_lockstep(env_id, policy, [0], options={"state": list(PAPER_START)}, env_kwargs=kw, record=True)
        trace = {"t": r.times, "state": r.states[0]}
        amp[use_observer] = limit_cycle_amplitude(trace, last=4.0)
        assert not r.diverged[0]
    assert amp[False]["qa"] > 3e-3 and amp[False]["qu"] > 3e-3  # a real limit cycle
    for joint in ("qa", "qu"):
        assert amp[True][joint] <= 0.1 * amp[False][joint]


def test_lqr_rejects_bad_weights():
    with pytest.raises(ValueError):
        LQRBalancer(NominalModel.from_params(), Q=(1.0, 1.0, 1.0))
