"""ExtendedReferencePolicy: closed loop on the C.1 friction scenario, interface, what it reads, specs."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import pendubot_gym  # noqa: F401
from agents.extended import MODES, N_STATE, ExtendedReferencePolicy
from agents.model import NominalModel
from agents.reference import ReferencePolicy
from pendubot_gym.benchmarks.elbow_study import (
    PLANT_KWARGS,
    POLICIES,
    elbow_kwargs,
    run_episodes,
    scenario_kwargs,
    score,
    static_feedback_obstruction,
)
from pendubot_gym.policies.spec import load_policy

SWING = "pendubot_gym/PendubotSwingUp-v0"


def _env(**kwargs):
    return gym.make(SWING, **{**PLANT_KWARGS, **kwargs})


def _extended(env):
    return load_policy(POLICIES["extended"], env)


@pytest.fixture(scope="module")
def scenario_runs():
    seeds = [0, 1, 2, 3, 4, 5]
    ext = run_episodes(_extended, scenario_kwargs(), seeds, keep_policy_state=True)
    paper = run_episodes(lambda env: load_policy(POLICIES["paper"], env), scenario_kwargs(), seeds)
    return ext, paper


def test_extended_swings_up_and_balances_with_friction_on_both_joints(scenario_runs):
    ext, paper = scenario_runs
    sc = score(ext)
    assert sc["success"].all(), sc
    assert np.all(sc["limit_cycle"] <= 5e-3)
    assert not score(paper)["success"].any()  # the paper's controller cannot
    # the episodes went energy -> rigid -> stuck, and the Coulomb estimate is close to the truth
    mode = ext.policy_state[:, :, ExtendedReferencePolicy.column("mode")]
    for row in mode:
        seen = [int(m) for m in row[np.r_[True, np.diff(row) != 0]]]
        assert seen[:3] == [MODES["energy"], MODES["rigid"], MODES["stuck"]], seen
    c_hat = ext.final_policy_state[:, ExtendedReferencePolicy.column("c_hat")]
    assert np.allclose(c_hat, ext.friction[:, 1, 3], rtol=0.15)
    assert np.all(c_hat < ext.friction[:, 1, 3])  # the safe side


def test_balanced_state_has_link2_vertical_and_no_torque_across_the_elbow(scenario_runs):
    ext, _ = scenario_runs
    final = ext.states[:, -1]
    psi = (final[:, 0] + final[:, 1] - math.pi / 2 + math.pi) % (2 * math.pi) - math.pi
    assert np.abs(psi).max() < 1e-3
    assert np.abs(final[:, 2:]).max() < 1e-3


@pytest.mark.parametrize("shoulder", [False, True])
def test_frictionless_elbow_takes_the_papers_path(shoulder):
    kw = elbow_kwargs() if shoulder else {**elbow_kwargs(), "friction": "none"}
    r = run_episodes(lambda env: load_policy(POLICIES["extended"], env), kw, [0, 1], keep_policy_state=True)
    assert score(r)["good"].all()
    assert np.all(r.final_policy_state[:, ExtendedReferencePolicy.column("mode")] == MODES["free"])


def test_built_from_the_nominal_model_only(nominal_only):
    base = _env(friction="none")
    policy = ExtendedReferencePolicy.from_env(nominal_only(base))
    other = ExtendedReferencePolicy.from_env(_env(**scenario_kwargs()))
    assert policy.describe() == other.describe()
    assert np.all(policy.model.p[5:] == 0.0)


def test_an_episode_does_not_depend_on_its_batch():
    kw = scenario_kwargs()
    batch = run_episodes(_extended, kw, [7, 8, 9], duration=4.0, keep_policy_state=True)
    alone = run_episodes(_extended, kw, [8], duration=4.0, keep_policy_state=True)
    assert np.array_equal(batch.states[1], alone.states[0])
    assert np.array_equal(batch.policy_state[1], alone.policy_state[0], equal_nan=True)
    assert len(set(batch.policy_state[1, :, ExtendedReferencePolicy.column("mode")].tolist())) == 3


def test_predict_interface():
    policy = ExtendedReferencePolicy.from_env(_env())
    obs = np.array([0.0, -1.0, 1.0, 0.0, 0.1, -0.2], dtype=np.float32)
    a, st = policy.predict(obs)
    assert a.shape == (1,) and a.dtype == np.float32 and st.shape == (1, N_STATE)
    a2, st2 = policy.predict(np.stack([obs, obs]), episode_start=np.array([True, True]))
    assert a2.shape == (2, 1) and np.array_equal(a2[0], a) and np.array_equal(st2[0], st[0], equal_nan=True)
    with pytest.raises(ValueError, match="state"):
        policy.predict(np.stack([obs, obs]), state=np.zeros((3, N_STATE)))


def test_loader_specs():
    assert isinstance(load_policy("reference:extended", _env()), ExtendedReferencePolicy)
    env = gym.make(SWING)
    paper, alias = load_policy("reference", env), load_policy("reference:paper", env)
    assert type(alias) is ReferencePolicy and alias.describe() == paper.describe()
    obs = np.array([[0.0, -1.0, 1.0, 0.0, 0.1, -0.2]] * 3)
    assert np.array_equal(paper.predict(obs)[0], alias.predict(obs)[0])
    with pytest.raises(ValueError, match="no extended reference design"):
        load_policy("reference:extended", gym.make(SWING))  # eom2015: no extended gains


def test_configuration_is_validated():
    model = NominalModel.from_params("dfki_c1", 6.0, 0.002)
    with pytest.raises(ValueError, match="unknown extended reference design"):
        ExtendedReferencePolicy(model, design="nope")
    with pytest.raises(ValueError, match="stuck"):
        ExtendedReferencePolicy(model, overrides={"stuck": {"kp_typo": 1.0}})
    with pytest.raises(ValueError, match="hold_fraction"):
        ExtendedReferencePolicy(model, overrides={"stuck": {"hold_fraction": 1.2}})
    with pytest.raises(ValueError, match="v_filter"):
        ExtendedReferencePolicy(model, overrides={"stuck": {"v_filter": -0.1}})
    with pytest.raises(ValueError, match="unknown extended reference setting"):
        ExtendedReferencePolicy(model, overrides={"balance": {}})


def test_energy_offset_none_or_zero_is_the_papers_swing_up():
    model = NominalModel.from_params("dfki_c1", 6.0, 0.002)
    law = ReferencePolicy(model, design="dfki_c1").swing_up
    rng = np.random.default_rng(2)
    x = rng.uniform(-3, 3, (10, 4))
    dhat = rng.uniform(0, 0.5, 10)
    om = rng.normal(0, 1, 10)
    a = law.sampled_torque(x, dhat, om, 0.001)
    assert np.array_equal(a, law.sampled_torque(x, dhat, om, 0.001, None))
    assert np.array_equal(a, law.sampled_torque(x, dhat, om, 0.001, np.zeros(10)))
    assert not np.allclose(a, law.sampled_torque(x, dhat, om, 0.001, np.full(10, 0.5)))


@pytest.mark.parametrize("preset", ["eom2015", "dfki_c1"])
def test_no_static_linear_balance_holds_both_a_free_and_a_locked_elbow(preset):
    model = NominalModel.from_params(preset)
    ob = static_feedback_obstruction(model)
    th1, th2, th3, _, th5 = model.theta
    y = th1 * th2 - th3**2
    # the closed forms of docs/extended-reference.md
    assert ob.phi_u == pytest.approx(th5 / y) and ob.phi_a == pytest.approx(-th5 / y)
    assert ob.b2 / -ob.b3 == pytest.approx(th2 / (th2 + th3))
    assert ob.conflict


def test_swing_up_hook_replaces_only_the_energy_mode():
    """The hybrid's hook: a "learner" (here the paper's dfki_c1 controller, which pumps with (18a))
    in the energy mode; the rigid swing-up and the stuck balance are still the extended ones."""
    kw = scenario_kwargs()

    def hybrid(env):
        return ExtendedReferencePolicy.from_env(env, swing_up_policy=load_policy(POLICIES["paper"], env))

    r = run_episodes(hybrid, kw, [0, 1, 2], keep_policy_state=True)
    assert score(r)["good"].all()
    mode = r.policy_state[:, :, ExtendedReferencePolicy.column("mode")]
    assert np.all(mode[:, -1] == MODES["stuck"]) and np.all(mode[:, 0] == MODES["energy"])
    plain = run_episodes(lambda env: load_policy(POLICIES["extended"], env), kw, [0], keep_policy_state=True)
    assert not np.array_equal(plain.torque[0], r.torque[0])  # the hook was used
