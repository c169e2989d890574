"""Rotor inertia and gear ratio per joint: validation, the C.1 hardware preset, DFKI's mass matrix."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import pendubot_gym  # noqa: F401
from pendubot_gym import data
from pendubot_gym.dynamics import kernel
from pendubot_gym.dynamics.params import PRESETS, PendubotParams, resolve_params

EOM = PRESETS["eom2015"]


@pytest.mark.parametrize("name", ["Ir1", "Ir2"])
@pytest.mark.parametrize("bad", [-1e-6, math.nan, math.inf, "x", True])
def test_rotor_inertia_validated_naming_the_field(name, bad):
    with pytest.raises(ValueError, match=rf"params\.{name}\b"):
        EOM.replace(**{name: bad})


@pytest.mark.parametrize("name", ["gr1", "gr2"])
@pytest.mark.parametrize("bad", [0.0, -6.0, math.nan, -math.inf])
def test_gear_ratio_validated_naming_the_field(name, bad):
    with pytest.raises(ValueError, match=rf"params\.{name}\b"):
        EOM.replace(**{name: bad})


def test_reflected_inertia_must_be_finite():
    with pytest.raises(ValueError, match=r"params\.gr1\b.*not finite"):
        EOM.replace(gr1=1e200, Ir1=1.0)


def test_defaults_are_no_rotor():
    for preset in ("eom2015", "dfki_c1"):
        p = PRESETS[preset]
        assert (p.Ir1, p.Ir2, p.gr1, p.gr2) == (0.0, 0.0, 1.0, 1.0)
        assert np.all(p.rotor == 0.0) and not np.signbit(p.rotor).any()
    # a mapping may set them, alone or over a preset
    q = resolve_params({"preset": "eom2015", "Ir1": 1e-5, "gr1": 10})
    np.testing.assert_allclose(q.rotor, [1e-3, 0.0, 0.0])


def test_rotor_terms_per_joint():
    p = EOM.replace(Ir1=2e-5, gr1=9.0, Ir2=3e-5, gr2=4.0)
    np.testing.assert_allclose(p.rotor, [81 * 2e-5 + 3e-5, -4 * 3e-5, 16 * 3e-5], rtol=1e-15)


def test_dfki_c1_hw_is_their_model_1_0():
    """The yml values of DFKI's model_1.0 (inertias about the joints there, about the centres of
    mass here) and their plant's mass matrix: M11 += gr^2 Ir + Ir, M12 += -gr Ir, M22 += gr^2 Ir."""
    hw = PRESETS["dfki_c1_hw"]
    m1, m2, r1, r2 = 0.5234602302310271, 0.6255677234174437, 0.2, 0.25569305436052964
    i1, i2, ir, gr, l1 = 0.031887199591513114, 0.05086984812807257, 6.287203962819607e-05, 6.0, 0.2
    assert (hw.m1, hw.m2, hw.lc1, hw.lc2, hw.l1, hw.l2, hw.g) == (m1, m2, r1, r2, l1, 0.3, 9.81)
    assert hw.I1 + m1 * r1**2 == pytest.approx(i1, rel=1e-14)
    assert hw.I2 + m2 * r2**2 == pytest.approx(i2, rel=1e-14)
    rng = np.random.default_rng(0)
    p = kernel.model_vector(hw.theta, np.zeros((2, 6)), hw.rotor)
    for _ in range(20):
        q1, q2, dq1, dq2 = rng.uniform(-3, 3, 4)
        c = math.cos(q2)
        # their M, in their coordinates (q1 from hanging; q2 relative as ours)
        m = np.array([[i1 + i2 + m2 * l1**2 + 2 * m2 * l1 * r2 * c + gr**2 * ir + ir, i2 + m2 * l1 * r2 * c - gr * ir],
                      [i2 + m2 * l1 * r2 * c - gr * ir, i2 + gr**2 * ir]])
        s = math.sin(q2)
        cor = np.array([-m2 * l1 * r2 * s * (2 * dq1 * dq2 + dq2**2), m2 * l1 * r2 * s * dq1**2])
        grav = np.array([-m1 * 9.81 * r1 * math.sin(q1) - m2 * 9.81 * (l1 * math.sin(q1) + r2 * math.sin(q1 + q2)),
                         -m2 * 9.81 * r2 * math.sin(q1 + q2)])
        u = rng.uniform(-2, 2, 2)
        theirs = np.linalg.solve(m, u - cor + grav)
        ours = kernel.accelerations(q1 - math.pi / 2, q2, dq1, dq2, u[0], u[1], p)
        np.testing.assert_allclose(ours, theirs, rtol=1e-10, atol=1e-10)


def test_env_simulates_the_rotors():
    """The env's model vector carries the preset's rotor terms, and they change the motion."""
    env = gym.make("pendubot_gym/PendubotSwingUp-v0", params="dfki_c1_hw", friction="none", control_dt=0.002)
    env0 = gym.make("pendubot_gym/PendubotSwingUp-v0", params="dfki_c1", friction="none", control_dt=0.002)
    np.testing.assert_array_equal(env.unwrapped.episode.p[17:20], PRESETS["dfki_c1_hw"].rotor)
    s = []
    for e in (env, env0):
        e.reset(seed=0, options={"state": (-1.0, 0.3, 0.0, 0.0)})
        for _ in range(100):
            _, _, _, _, info = e.step(np.array([0.3], np.float32))
        s.append(info["state"])
    assert np.abs(s[0] - s[1]).max() > 1e-3
    vec = gym.make_vec("pendubot_gym/PendubotSwingUp-v0", num_envs=3, params="dfki_c1_hw")
    vec.reset(seed=0)
    np.testing.assert_array_equal(vec.unwrapped.model_vectors[:, 17:20], np.tile(PRESETS["dfki_c1_hw"].rotor, (3, 1)))


def test_rotor_fields_round_trip_through_a_mapping():
    hw = PRESETS["dfki_c1_hw"]
    assert PendubotParams.from_mapping(hw.as_dict()) == hw


# -- the actuation delay and the model file in the envs -------------------------------------------

MODEL = data.model_file("dfki_c1_model_1.0")


def _episode(env, actions, state=(-1.2, 0.3, 0.0, 0.0)):
    _, info = env.reset(seed=0, options={"state": state})
    out = [info["state"]]
    for a in actions:
        _, _, _, _, info = env.step(a)
        out.append(info["state"])
    return np.array(out), info


@pytest.mark.slow
@pytest.mark.parametrize(("delay", "control_dt"), [(0.004, 0.002), (0.0035, 0.01), (0.02, 0.01), (0.0055, 0.002)])
def test_actuation_delay_is_the_replays_delayed_command(delay, control_dt):
    """The env with actuation_delay: the torque of step k acts from t_k + delay (zero before the
    first command), whole or fractional control steps. Checked against the replay
    (pendubot_gym.sysid.replay, the delay as delayed torque switches)."""
    from pendubot_gym.sysid.replay import simulate

    env = gym.make("pendubot_gym/PendubotSwingUp-v0", model=str(MODEL), control_dt=control_dt, torque_limit=6.0,
                   actuation_delay=delay, max_episode_steps=10_000)
    actions = np.random.default_rng(0).uniform(-0.3, 0.3, (300, 1)).astype(np.float32)
    states, info = _episode(env, actions)
    t = control_dt * np.arange(301)
    tau = np.vstack([[0.0, 0.0], np.column_stack([actions[:, 0].astype(np.float64) * 6.0, np.zeros(300)])])
    sim = simulate(env.unwrapped.episode.p, states[:1], t[None], np.concatenate([[-1.0], t[:-1]])[None], tau[None],
                   delay=delay)
    np.testing.assert_allclose(sim.states[0], states, rtol=0, atol=1e-5)
    # the delay matters: without it the same actions give another motion
    plain = gym.make("pendubot_gym/PendubotSwingUp-v0", model=str(MODEL), control_dt=control_dt, torque_limit=6.0,
                     actuation_delay=0.0, max_episode_steps=10_000)
    assert np.abs(_episode(plain, actions)[0] - states).max() > 1e-3
    # info["torque"]: the torque acting at the end of the last step, sent delay seconds before
    k_sent = 300 - int(np.floor(delay / control_dt + 1e-9)) - 1
    assert info["torque"] == pytest.approx(float(actions[k_sent, 0]) * 6.0)


def test_actuation_delay_batched_env_equals_single_env_bit_for_bit():
    kwargs = dict(model=str(MODEL), control_dt=0.002, torque_limit=6.0, actuation_delay=0.0055, torque_noise=0.05)
    rng = np.random.default_rng(1)
    actions = rng.uniform(-0.4, 0.4, (150, 4, 1)).astype(np.float32)
    vec = gym.make_vec("pendubot_gym/PendubotSwingUpRandomized-v0", num_envs=4, **kwargs)
    vec.reset(seed=10)
    singles = [gym.make("pendubot_gym/PendubotSwingUpRandomized-v0", max_episode_steps=1000, **kwargs)
               for _ in range(4)]
    for i, e in enumerate(singles):
        e.reset(seed=10 + i)
    for a in actions:
        obs, reward, *_ , infos = vec.step(a)
        for i, e in enumerate(singles):
            o, r, *_ , info = e.step(a[i])
            assert o.tobytes() == obs[i].tobytes() and r == reward[i]
            assert info["state"].tobytes() == infos["state"][i].tobytes()


def test_model_kwarg_sets_the_plant_and_refuses_a_second_one():
    from pendubot_gym.dynamics.model_file import load_model

    m = load_model(MODEL)
    env = gym.make("pendubot_gym/PendubotSwingUp-v0", model=str(MODEL))
    cfg = env.unwrapped.config
    assert cfg.params == m.params and np.array_equal(cfg.friction, m.friction) and cfg.actuation_delay == 0.0
    with pytest.raises(ValueError, match="model sets params, friction and coulomb"):
        gym.make("pendubot_gym/PendubotSwingUp-v0", model=str(MODEL), params="dfki_c1")
    with pytest.raises(ValueError, match="actuation_delay"):
        gym.make("pendubot_gym/PendubotSwingUp-v0", actuation_delay=-0.001)
    with pytest.raises(ValueError, match="does not exist"):
        gym.make("pendubot_gym/PendubotSwingUp-v0", model="no/such/model.yaml")
