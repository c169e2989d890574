"""The kernel's Coulomb-form switch (``p[20]``): the ``atan`` form is RealAIGym's law
``b v + cf atan(100 v)`` exactly, the ``tanh`` form (eq. (7)) is what it was, and every plant of
the C.1 rig (the RealAIGym protocols, the C.1 id, DFKI's model file) runs the exact law."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import pendubot_gym  # noqa: F401  (registers the ids)
from pendubot_gym import data
from pendubot_gym.dynamics import friction, kernel
from pendubot_gym.dynamics import realaigym_params as pl
from pendubot_gym.dynamics.model_file import load_model
from pendubot_gym.dynamics.params import PRESETS
from pendubot_gym.envs.realism import compensation_torque, validate_compensation

C1_ID = "pendubot_gym/PendubotC1SwingUpFriction-v0"


def _unit(coulomb: float) -> np.ndarray:
    """A friction spec whose law is the bare Coulomb shape: ``(0, 0, 0, 1, 1, 0)``."""
    return np.array([0.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0, coulomb])


def test_kernel_atan_is_within_an_ulp_of_numpy():
    rng = np.random.default_rng(0)
    x = np.concatenate([np.linspace(-30.0, 30.0, 6001), np.geomspace(1e-12, 1e12, 2001),
                        -np.geomspace(1e-12, 1e12, 2001), 5.0 * rng.standard_normal(4000), [0.0, 0.66, 2.41421356]])
    spec = _unit(kernel.COULOMB_ATAN)
    got = np.array([kernel.friction_torque(v, spec, 0, spec[7]) for v in x])
    want = np.arctan(x)
    assert np.all(np.abs(got - want) <= np.spacing(np.abs(want)))
    assert np.all(got[x > 0] > 0) and np.array_equal(got[x < 0], -np.array(
        [kernel.friction_torque(-v, spec, 0, spec[7]) for v in x[x < 0]]))  # exactly odd
    assert kernel.friction_torque(1e300, spec, 0, spec[7]) == np.pi / 2


def test_realaigym_friction_is_their_law():
    """F = b v + cf atan(100 v) on both joints of their plant, through the kernel, to an ulp (before:
    a two-tanh fit 3.2 % of cf off)."""
    v = np.concatenate([np.linspace(-20.0, 20.0, 8001), np.geomspace(1e-8, 1e3, 500)])
    for par in (pl.C1_MODEL_1_0, pl.LEADERBOARD.replace(b1=-0.1, cf1=-0.2, b2=0.05, cf2=0.13)):
        p = par.model_vector()
        assert p[20] == kernel.COULOMB_ATAN and p.shape == (kernel.NP,)
        for offset, b, cf in ((5, par.b1, par.cf1), (11, par.b2, par.cf2)):
            got = np.array([kernel.friction_torque(x, p, offset, p[20]) for x in v])
            want = b * v + cf * np.arctan(100.0 * v)
            assert np.abs(got - want).max() <= 2 * np.spacing(np.abs(want).max())
    np.testing.assert_array_equal(friction.atan_law(0.001, 0.16), [0, 0, 0, 0.16, 100.0, 0.001])
    with pytest.raises(ValueError, match="atan law: cf"):
        friction.atan_law(0.0, float("nan"))
    with pytest.raises(ValueError, match="coulomb must be one of"):
        kernel.model_vector(pl.LEADERBOARD.theta, np.zeros((2, 6)), None, "sine")


def _rows(n_steps: int = 400) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Model vectors of the tanh form ``(4, 21)``: eom2015 with the paper-like shoulder friction,
    eom2015 with both joints' friction, and the C.1 plant with the old two-tanh fit of DFKI's law
    (with and without rotors); a torque schedule ``(n_steps, 4)``; start states ``(4, 4)``."""
    eom = PRESETS["eom2015"]
    fit = np.vstack([friction.atan_law_coefficients(0.001, 0.16), friction.atan_law_coefficients(0.001, 0.12)])
    hw = PRESETS["dfki_c1_hw"]
    p = np.stack([
        kernel.model_vector(eom.theta, np.array([friction.PAPER_LIKE, np.zeros(6)])),
        kernel.model_vector(eom.theta, np.array([friction.PAPER_LIKE, [0.01, 150.0, 15.0, 0.03, 150.0, 0.002]])),
        kernel.model_vector(PRESETS["dfki_c1"].theta, fit),
        kernel.model_vector(hw.theta, fit, hw.rotor),
    ])
    k = np.arange(n_steps)[:, None]
    torques = 1.5 * np.sin(0.02 * k + np.arange(4)) + 0.3 * np.sign(np.sin(0.11 * k))
    x0 = np.array([[-np.pi / 2, 0.0, 0.0, 0.0], [-1.4, 0.1, 0.3, -0.2], [-np.pi / 2, 0.0, 0.0, 0.0],
                   [0.2, -0.3, 1.0, 2.0]])
    return p, torques, x0


def _run_batch(p, torques, x0, n_sub=5, h=0.002):
    x = x0.copy()
    n = x.shape[0]
    status = np.zeros(n, dtype=np.int64)
    out = [x.copy()]
    for u in torques:
        kernel.integrate_batch(x, np.ascontiguousarray(u[:n]), np.zeros(n), p, np.full(n, h),
                               np.full(n, n_sub, dtype=np.int64), np.inf, status)
        assert np.all(status == kernel.STATUS_OK)
        out.append(x.copy())
    return np.array(out)


def test_tanh_form_is_untouched_by_the_atan_form_in_one_run():
    """Within one run: the eom2015 plants and the C.1 plant with the old tanh-form fit step the
    same trajectory, bit for bit, alone, in a batch beside atan-form rows and one at a time; and the
    atan form changes the Coulomb term only (with ``g4 = 0`` the two forms are the same plant, bit
    for bit)."""
    p, torques, x0 = _rows()
    alone = _run_batch(p, torques, x0)
    atan_rows = np.stack([pl.C1_MODEL_1_0.model_vector(), pl.LEADERBOARD.replace(cf2=-0.14).model_vector()])
    mixed = _run_batch(np.vstack([atan_rows[:1], p, atan_rows[1:]]),
                       np.hstack([torques[:, :1], torques, torques[:, :1]]), np.vstack([x0[:1], x0, x0[:1]]))
    np.testing.assert_array_equal(mixed[:, 1:5], alone)
    for i in range(p.shape[0]):  # the scalar integrator: the same numbers
        x = x0[i].copy()
        for k, u in enumerate(torques):
            assert kernel.integrate(x, float(u[i]), 0.0, p[i], 0.002, 5, np.inf) == kernel.STATUS_OK
            np.testing.assert_array_equal(x, alone[k + 1, i])
    no_coulomb = p.copy()
    no_coulomb[:, [8, 14]] = 0.0
    as_atan = no_coulomb.copy()
    as_atan[:, 20] = kernel.COULOMB_ATAN
    np.testing.assert_array_equal(_run_batch(as_atan, torques, x0), _run_batch(no_coulomb, torques, x0))
    # and the Coulomb term does matter: the atan form of the same coefficients is another plant
    atan_p = p.copy()
    atan_p[:, 20] = kernel.COULOMB_ATAN
    assert np.abs(_run_batch(atan_p, torques, x0)[-1] - alone[-1]).max() > 1e-6


def test_tanh_form_plant_unchanged_against_numpy_eq7():
    """The tanh form is eq. (7) as written: the kernel's friction of every tanh row equals numpy's
    eq. (7) to 2 ulp."""
    p, _, _ = _rows()
    v = np.linspace(-15.0, 15.0, 3001)
    for row in p:
        for offset in (5, 11):
            want = friction.friction_torque(v, row[offset:offset + 6])
            got = np.array([kernel.friction_torque(x, row, offset, row[20]) for x in v])
            assert np.abs(got - want).max() <= 4 * np.spacing(max(np.abs(want).max(), 1e-300))


def test_c1_id_and_dfki_model_file_run_the_exact_law():
    env = gym.make(C1_ID)
    env.reset(seed=3)
    ep = env.unwrapped.episode
    assert ep.p[20] == kernel.COULOMB_ATAN and env.unwrapped.config.coulomb == "atan"
    drawn = ep.friction
    assert np.all(drawn[:, :3] == 0.0)  # their law: no Stribeck pair
    for j, (b, cf) in enumerate(((0.001, 0.16), (0.001, 0.12))):  # b, cf and the sharpness 100, x [0.5, 2]
        ratio = drawn[j, 3:] / np.array([cf, 100.0, b])
        assert np.all((ratio >= 0.5) & (ratio <= 2.0)) and len(set(ratio.round(12))) == 3
    env.close()
    model = load_model(data.model_file("dfki_c1_model_1.0"))
    assert model.coulomb == "atan"
    np.testing.assert_array_equal(model.friction, [[0, 0, 0, 0.16, 100.0, 0.001], [0, 0, 0, 0.12, 100.0, 0.001]])
    env = gym.make("pendubot_gym/PendubotSwingUp-v0", model="dfki_c1_model_1.0", control_dt=0.002, torque_limit=6.0)
    env.reset(seed=0)
    np.testing.assert_array_equal(env.unwrapped.episode.p, model.model_vector())
    assert env.unwrapped.episode.p[20] == kernel.COULOMB_ATAN
    env.close()
    # the default stays eq. (7)'s tanh form, a bad name is refused with the argument named
    env = gym.make("pendubot_gym/PendubotSwingUp-v0")
    env.reset(seed=0)
    assert env.unwrapped.episode.p[20] == kernel.COULOMB_TANH
    env.close()
    with pytest.raises(ValueError, match="coulomb must be one of"):
        gym.make("pendubot_gym/PendubotSwingUp-v0", coulomb="sin")
    with pytest.raises(ValueError, match="model sets params, friction and coulomb: pass either model or coulomb"):
        gym.make("pendubot_gym/PendubotSwingUp-v0", model="dfki_c1_model_1.0", coulomb="tanh")
    # a model replaces the C.1 id's plant, its Coulomb form included
    env = gym.make(C1_ID, model="dfki_c1_identified")
    env.reset(seed=0)
    assert env.unwrapped.config.coulomb == "tanh" and env.unwrapped.episode.p[20] == kernel.COULOMB_TANH
    env.close()


def test_batched_c1_env_matches_single_env_bit_for_bit():
    single = gym.make(C1_ID)
    vec = gym.make_vec(C1_ID, num_envs=3)
    vec.reset(seed=5)
    actions = np.random.default_rng(1).uniform(-1, 1, (200, 3, 1)).astype(np.float32)
    for i in range(3):
        single.reset(seed=5 + i)
        np.testing.assert_array_equal(single.unwrapped.episode.p, vec.unwrapped.model_vectors[i])
    states = []
    for a in actions:
        _, _, _, _, info = vec.step(a)
        states.append(info["state"].copy())
    single.reset(seed=6)
    for k, a in enumerate(actions):
        _, _, _, _, info = single.step(a[1])
        np.testing.assert_array_equal(info["state"], states[k][1])
    single.close()
    vec.close()


def test_elbow_compensation_follows_the_plants_coulomb_form():
    spec, _ = validate_compensation(True, np.array([0.0, 0.0, 0.0, 0.12, 100.0, 0.001]), "atan")
    assert spec.shape == (8,) and spec[7] == kernel.COULOMB_ATAN
    for v in (-0.3, 0.001, 0.02, 2.0):
        want = np.clip(0.001 * v + 0.12 * np.arctan(100 * v), -0.5, 0.5)
        assert compensation_torque(v, spec) == pytest.approx(want, rel=1e-15, abs=1e-17)
    tanh_spec, _ = validate_compensation(True, np.array(friction.PAPER_LIKE))
    assert tanh_spec[7] == kernel.COULOMB_TANH
    want = float(friction.friction_torque(0.01, friction.PAPER_LIKE))
    assert compensation_torque(0.01, tanh_spec) == pytest.approx(want, rel=1e-14)
