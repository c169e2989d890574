"""The controllers' nominal model: kernel terms with the nominal parameters, linearisation (35)."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from scipy.signal import cont2discrete

import pendubot_gym  # noqa: F401
from agents.model import NominalModel
from pendubot_gym.dynamics import kernel
from pendubot_gym.dynamics.angles import wrap
from pendubot_gym.dynamics.params import PRESETS


@pytest.fixture(params=["eom2015", "dfki_c1"])
def model(request) -> NominalModel:
    return NominalModel.from_params(request.param, torque_limit=5.0, control_dt=0.001)


def test_linearization_matches_numerical_jacobian_of_kernel_rhs(model):
    a, b = model.linearization()
    an, bn = model.numerical_linearization()
    scale = np.abs(a).max()
    assert np.allclose(a, an, rtol=0, atol=1e-8 * scale * 10), np.abs(a - an).max()
    assert np.allclose(b, bn, rtol=1e-8, atol=1e-8)
    # The structure of (35): positions integrate velocities, the top is unstable.
    assert np.array_equal(a[:2], np.array([[0, 0, 1, 0], [0, 0, 0, 1.0]]))
    assert np.linalg.eigvals(a).real.max() > 1.0


def test_model_terms_are_the_kernel_with_zero_friction(model):
    rng = np.random.default_rng(1)
    x = rng.uniform(-3, 3, (7, 4))
    terms = model.terms(x)
    assert np.array_equal(terms, kernel.model_terms_batch(x, model.p))
    assert np.all(model.p[5:] == 0.0)
    assert np.all(terms[:, 1] > 0)  # Ga > 0
    # ddq = (Fa + Ga tau, Fu + Gu tau) is the kernel's frictionless right-hand side.
    for i in range(7):
        for tau in (-1.3, 0.0, 2.1):
            d = kernel.rhs(x[i], tau, 0.0, model.p)
            assert d[2] == pytest.approx(terms[i, 0] + terms[i, 1] * tau, rel=1e-12, abs=1e-9)
            assert d[3] == pytest.approx(terms[i, 2] + terms[i, 3] * tau, rel=1e-12, abs=1e-9)
    assert np.array_equal(model.energy(x), kernel.energy_batch(x, model.p))


def test_energy_at_the_top_and_hanging(model):
    x = np.array([[math.pi / 2, 0, 0, 0], [-math.pi / 2, 0, 0, 0]])
    e = model.energy(x)
    assert e[0] == pytest.approx(model.e_top)
    assert e[1] == pytest.approx(-model.e_top)


def test_discrete_linearization_is_zero_order_hold(model):
    a, b = model.linearization()
    ad, bd, *_ = cont2discrete((a, b, np.eye(4), np.zeros((4, 1))), 0.01, method="zoh")
    ad2, bd2 = model.discrete_linearization(0.01)
    assert np.allclose(ad, ad2, rtol=1e-9, atol=1e-12)
    assert np.allclose(bd, bd2, rtol=1e-9, atol=1e-12)


def test_from_env_reads_nominal_preset_limit_and_period_only():
    env = gym.make("pendubot_gym/PendubotSwingUpRandomized-v0", control_dt=0.002, torque_limit=3.0,
                   params="dfki_c1", friction={"actuated": (0.1, 100, 10, 0.2, 100, 0.05)})
    m = NominalModel.from_env(env)
    assert np.array_equal(m.theta, PRESETS["dfki_c1"].theta)
    assert m.torque_limit == 3.0 and m.control_dt == 0.002
    assert np.all(m.p[5:] == 0.0)


def test_wrap():
    assert wrap(np.array([math.pi + 0.1]))[0] == pytest.approx(-math.pi + 0.1)
    assert wrap(np.array([-0.2]))[0] == pytest.approx(-0.2)


def test_model_rejects_bad_values():
    with pytest.raises(ValueError):
        NominalModel(np.array([1.0, 1.0, 1.0, 1.0]))
    with pytest.raises(ValueError):
        NominalModel(PRESETS["eom2015"].theta, torque_limit=0.0)


def test_linearization_with_rotors_matches_numerical_jacobian_and_the_mass_matrix():
    """Rotors (DFKI's C.1 hardware, and three times that): eq. (35)'s general form against the
    kernel's numerical Jacobian, and the terms against the mass matrix with the rotor constants."""
    hw = PRESETS["dfki_c1_hw"]
    for scale in (1.0, 3.0):
        params = hw.replace(Ir1=scale * hw.Ir1, Ir2=scale * hw.Ir2)
        model = NominalModel.from_params(params, torque_limit=6.0, control_dt=0.002)
        np.testing.assert_array_equal(model.rotor, params.rotor)
        a, b = model.linearization()
        an, bn = model.numerical_linearization()
        assert np.allclose(a, an, rtol=0, atol=1e-7 * np.abs(a).max()), np.abs(a - an).max()
        assert np.allclose(b, bn, rtol=1e-7, atol=1e-7)
        # the rotors change the linearisation: it is not the rotor-free one
        a0, b0 = NominalModel.from_params(params.replace(Ir1=0.0, Ir2=0.0)).linearization()
        assert np.abs(b - b0).max() > 1e-3 * np.abs(b0).max()
        th1, th2, th3 = params.theta[:3]
        r = params.rotor
        m0 = np.array([[th1 + th2 + 2 * th3 + r[0], th2 + th3 + r[1]], [th2 + th3 + r[1], th2 + r[2]]])
        np.testing.assert_allclose(b[2:, 0], np.linalg.inv(m0)[:, 0], rtol=1e-12)
        x = np.random.default_rng(5).uniform(-3, 3, (6, 4))
        t = model.terms(x)
        for xi, (_, ga, _, gu) in zip(x, t, strict=True):
            c = math.cos(xi[1])
            m = np.array([[th1 + th2 + 2 * th3 * c + r[0], th2 + th3 * c + r[1]], [th2 + th3 * c + r[1], th2 + r[2]]])
            np.testing.assert_allclose([ga, gu], np.linalg.inv(m)[:, 0], rtol=1e-12)
            potential = params.theta[3] * math.sin(xi[0]) + params.theta[4] * math.sin(xi[0] + xi[1])
            assert model.energy(xi[None])[0] == pytest.approx(0.5 * xi[2:] @ m @ xi[2:] + potential, rel=1e-12)


def test_from_env_carries_the_rotors():
    env = gym.make("pendubot_gym/PendubotSwingUp-v0", params="dfki_c1_hw", control_dt=0.002)
    m = NominalModel.from_env(env)
    np.testing.assert_array_equal(m.rotor, PRESETS["dfki_c1_hw"].rotor)
    np.testing.assert_array_equal(m.p[17:20], PRESETS["dfki_c1_hw"].rotor)
    with pytest.raises(ValueError, match="rotor"):
        NominalModel(PRESETS["eom2015"].theta, rotor=np.array([0.0, np.nan, 0.0]))
