"""ReferencePolicy: closed-loop success, the policy interface, batching, and what it may read."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import pendubot_gym  # noqa: F401
from agents import ReferencePolicy, as_policy
from agents.policy import SB3Policy
from agents.reference import N_STATE, load_reference_config
from pendubot_gym.rollout.loop import run_lockstep, success_and_time

SWING = "pendubot_gym/PendubotSwingUp-v0"
KW = {"control_dt": 0.001, "max_episode_steps": 6000}


def _env(**kwargs):
    return gym.make(SWING, **{**KW, **kwargs})


@pytest.mark.parametrize("design", ["discrete", "continuous"])
def test_swing_up_and_balance_on_the_nominal_env(design):
    policy = ReferencePolicy.from_env(_env(), design=design)
    r = run_lockstep(SWING, policy, [0, 1], env_kwargs=KW)
    success, t_bal = success_and_time(r)
    assert success.all(), (design, r.diverged)
    assert np.all(t_bal < 4.0)


def test_default_design_meets_the_bar_at_10ms():
    kw = {"control_dt": 0.01, "max_episode_steps": 600}
    policy = ReferencePolicy.from_env(gym.make("pendubot_gym/PendubotSwingUpRandomized-v0", **kw))
    assert policy.design == "discrete"
    r = run_lockstep("pendubot_gym/PendubotSwingUpRandomized-v0", policy, range(4), env_kwargs=kw)
    assert success_and_time(r)[0].all()


def test_policy_never_reads_the_true_friction(nominal_only):
    base = _env()
    # 1. Building it touches only the nominal preset, torque limit and control period.
    policy = ReferencePolicy.from_env(nominal_only(base))
    reference = ReferencePolicy.from_env(base)
    assert np.array_equal(policy.balancer.K, reference.balancer.K)
    # 2. Envs with other true friction give the same internal model and the same actions.
    strong = {"actuated": (0.2, 200, 20, 0.5, 200, 0.05), "unactuated": (0, 0, 0, 0.01, 200, 1e-3)}
    others = [ReferencePolicy.from_env(_env(friction=strong)),
              ReferencePolicy.from_env(gym.make("pendubot_gym/PendubotSwingUpRandomized-v0", **KW)),
              ReferencePolicy.from_env(_env(friction="none"))]
    env = _env()
    obs, _ = env.reset(seed=3, options={"friction": strong})
    for other in others:
        assert np.array_equal(other.model.p, reference.model.p)
        assert np.all(other.model.p[5:] == 0.0)
        assert np.array_equal(other.balancer.K, reference.balancer.K)
        assert other.describe() == reference.describe()
    states = [None] * (len(others) + 1)
    pols = [reference, *others]
    for _ in range(300):
        actions = []
        for j, pol in enumerate(pols):
            a, states[j] = pol.predict(obs, states[j])
            actions.append(a)
        assert all(np.array_equal(actions[0], a) for a in actions[1:])
        obs, *_ = env.step(actions[0])
    # 3. The friction the env drew is not in the policy's model after stepping either.
    assert np.array_equal(reference.model.p, ReferencePolicy.from_env(_env()).model.p)


def _random_obs(rng, n):
    qa, qu = rng.uniform(-np.pi, np.pi, n), rng.uniform(-np.pi, np.pi, n)
    return np.column_stack([np.cos(qa), np.sin(qa), np.cos(qu), np.sin(qu),
                            rng.uniform(-5, 5, n), rng.uniform(-5, 5, n)]).astype(np.float32)


@pytest.mark.parametrize("measured", [False, True])
def test_batch_predict_equals_row_by_row_predict(measured):
    rng = np.random.default_rng(0)
    n, steps = 6, 60
    batch_pol = ReferencePolicy.from_env(_env(), measured_angles=measured)
    row_pols = [ReferencePolicy.from_env(_env(), measured_angles=measured) for _ in range(n)]
    # A mix of states: near the top (balancing), hanging, random.
    near_top = np.array([[0.0, 1.0, 1.0, 0.0, 0.1, -0.1]], dtype=np.float32)
    obs = np.vstack([near_top, _random_obs(rng, n - 1)])
    state, row_states = None, [None] * n
    modes = set()
    for k in range(steps):
        start = np.zeros(n, dtype=bool)
        if k == 30:
            start[2] = True  # one row starts a new episode mid-way
        a_batch, state = batch_pol.predict(obs, state, episode_start=start if k else None)
        assert a_batch.shape == (n, 1) and a_batch.dtype == np.float32
        assert state.shape == (n, N_STATE)
        for i in range(n):
            a_i, row_states[i] = row_pols[i].predict(obs[i], row_states[i],
                                                     episode_start=start[i:i + 1] if k else None)
            assert a_i.shape == (1,)
            assert a_i[0] == a_batch[i, 0], (k, i)
            assert np.array_equal(row_states[i][0], state[i], equal_nan=True)
        modes.update(state[:, batch_pol.column("mode")].tolist())
        # Move the observations a little, as a plant would.
        obs = obs.copy()
        obs[:, 4:] += 0.01 * a_batch
    assert modes == {0.0, 1.0}  # both controllers were exercised


def test_predict_state_handling_like_sb3():
    policy = ReferencePolicy.from_env(_env())
    env = _env()
    obs, _ = env.reset(seed=0)
    a1, s1 = policy.predict(obs)  # state None: a fresh state
    a2, s2 = policy.predict(obs, s1)  # explicit state
    policy.reset()
    b1, t1 = policy.predict(obs)
    assert np.array_equal(a1, b1) and np.array_equal(s1, t1, equal_nan=True)
    # state=None continues from the kept state; episode_start restarts.
    c2, _ = policy.predict(obs)
    assert np.array_equal(c2, a2)
    d1, u1 = policy.predict(obs, episode_start=np.array([True]))
    assert np.array_equal(d1, a1) and np.array_equal(u1, s1, equal_nan=True)
    # The extra friction features of observe_friction=True are ignored.
    obs18 = np.concatenate([obs, np.full(12, 7.0, dtype=np.float32)])
    policy.reset()
    e1, _ = policy.predict(obs18)
    assert np.array_equal(e1, a1)
    assert as_policy(policy) is policy
    assert isinstance(as_policy(type("M", (), {"predict": lambda self, *a, **k: (None, None)})()), SB3Policy)
    with pytest.raises(ValueError):
        policy.predict(np.zeros(4))


def test_measured_angles_ignore_the_observed_velocities():
    policy = ReferencePolicy.from_env(_env(), measured_angles=True)
    obs = np.array([0.0, -1.0, 1.0, 0.0, 0.0, 0.0], dtype=np.float32)
    a, s = policy.predict(obs)
    fast = obs.copy()
    fast[4:] = (3.0, -4.0)
    policy.reset()
    b, t = policy.predict(fast)
    assert np.array_equal(a, b) and np.array_equal(s, t, equal_nan=True)
    # ... and the derivative filter turns moving angles into a velocity estimate.
    st = s
    for k in range(1, 200):
        q = -math.pi / 2 + 0.5 * k * 0.001
        _, st = policy.predict(np.array([math.cos(q), math.sin(q), 1, 0, 0, 0], dtype=np.float32), st)
    assert policy.velocity_filter.wc == 10.0
    assert st[0, policy.column("qa")] == pytest.approx(-math.pi / 2 + 0.5 * 0.199, abs=1e-6)


def test_configuration_is_loaded_and_validated():
    cfg = load_reference_config()
    assert set(cfg["designs"]) >= {"continuous", "discrete"}
    policy = ReferencePolicy.from_env(_env(), design="continuous")
    d = policy.describe()
    assert d["swing_up"]["KD"] / d["swing_up"]["KE"] > 2 * policy.model.theta[0] * policy.model.e_top
    assert d["region"] == [0.35, 0.4, 0.3, 0.3]
    with pytest.raises(ValueError, match="KD / KE"):
        ReferencePolicy.from_env(_env(), overrides={"swing_up": {"KD": 0.01}})
    with pytest.raises(ValueError, match="unknown reference design"):
        ReferencePolicy.from_env(_env(), design="nope")
    with pytest.raises(ValueError, match="region"):
        ReferencePolicy.from_env(_env(), overrides={"supervisor": {"region": [0.1, 0.1]}})


def test_torque_is_saturated_at_the_env_limit():
    policy = ReferencePolicy.from_env(_env(torque_limit=0.5))
    rng = np.random.default_rng(1)
    a, _ = policy.predict(_random_obs(rng, 50))
    assert np.all(np.abs(a) <= 1.0) and np.any(np.abs(a) == 1.0)



def test_dfki_c1_design_swings_up_and_balances():
    # RealAIGym's pendubot preset at their leaderboard settings; the design is chosen explicitly.
    kw = {"params": "dfki_c1", "torque_limit": 6.0, "control_dt": 0.002, "max_episode_steps": 5000,
          "friction": "none", "upright_region": (0.35, 0.35, 1.0, 1.0)}
    policy = ReferencePolicy.from_env(_env(**kw), design="dfki_c1")
    assert policy.swing_up.KD / policy.swing_up.KE > policy.swing_up.kd_ke_bound(policy.model)
    assert policy.region.tolist() == [0.35, 0.4, 1.0, 3.0]  # the design's own supervisor
    assert ReferencePolicy.from_env(_env()).region.tolist() == [0.35, 0.4, 0.3, 0.3]  # default unchanged
    r = run_lockstep(SWING, policy, range(4), env_kwargs=kw)
    success, _ = success_and_time(r, hold=2.0)
    assert success.all(), r.diverged
