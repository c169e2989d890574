"""Friction law eq. (7): properties, the kernel's copy, and coefficient validation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pendubot_gym.dynamics import kernel
from pendubot_gym.dynamics.friction import (
    COEFFICIENT_NAMES,
    JOINTS,
    PAPER_LIKE,
    friction_slope_at_zero,
    friction_torque,
    resolve_friction,
    validate_coefficients,
)
from pendubot_gym.dynamics.params import PRESETS


@st.composite
def coefficient_sets(draw) -> np.ndarray:
    """Valid coefficients: all >= 0 and g2 >= g3 (each term may be switched off by a zero)."""
    g1 = draw(st.one_of(st.just(0.0), st.floats(0.0, 0.2)))
    g2 = draw(st.floats(0.0, 1000.0))
    g3 = g2 * draw(st.floats(0.0, 1.0))
    g4 = draw(st.one_of(st.just(0.0), st.floats(0.0, 0.2)))
    g5 = draw(st.floats(0.0, 1000.0))
    g6 = draw(st.one_of(st.just(0.0), st.floats(0.0, 0.05)))
    return np.array([g1, g2, g3, g4, g5, g6])


speeds = st.floats(-200.0, 200.0, allow_nan=False)


@pytest.fixture
def paper_like() -> np.ndarray:
    return np.array(PAPER_LIKE)


def _valid() -> list[float]:
    return list(PAPER_LIKE)


# --- properties of eq. (7) --------------------------------------------------------------------


def test_paper_like_values():
    assert PAPER_LIKE == (0.02, 200.0, 20.0, 0.05, 200.0, 0.005)
    np.testing.assert_array_equal(validate_coefficients(PAPER_LIKE), PAPER_LIKE)


def test_formula_at_known_points(paper_like):
    g1, g2, g3, g4, g5, g6 = paper_like
    for v in (-3.0, -0.01, 0.0, 0.002, 0.5, 40.0):
        expected = g1 * (math.tanh(g2 * v) - math.tanh(g3 * v)) + g4 * math.tanh(g5 * v) + g6 * v
        assert friction_torque(v, paper_like) == pytest.approx(expected, rel=1e-14, abs=1e-300)
    # far from zero: the Stribeck hump has died out, Coulomb + viscous remain
    assert friction_torque(10.0, paper_like) == pytest.approx(0.05 + 0.05, rel=1e-9)
    # the hump: at low speed the torque exceeds the Coulomb level
    v = np.linspace(0.001, 0.5, 2000)
    assert friction_torque(v, paper_like).max() > 0.05 + 0.01


def test_vectorised_shape(paper_like):
    v = np.linspace(-1, 1, 12).reshape(3, 4)
    out = friction_torque(v, paper_like)
    assert out.shape == (3, 4)
    np.testing.assert_array_equal(out.ravel(), [friction_torque(x, paper_like) for x in v.ravel()])


@settings(max_examples=200, deadline=None)
@given(coefficient_sets(), speeds)
def test_odd(c, v):
    assert friction_torque(-v, c) == pytest.approx(-friction_torque(v, c), rel=1e-15, abs=1e-300)
    assert friction_torque(0.0, c) == 0.0


@settings(max_examples=300, deadline=None)
@given(coefficient_sets(), speeds)
def test_dissipative(c, v):
    assert v * friction_torque(v, c) >= 0.0


def test_stribeck_needs_g2_ge_g3():
    """The property the validation protects: with g2 < g3 the law pushes at low speed."""
    bad = np.array([0.02, 20.0, 200.0, 0.0, 0.0, 0.0])
    assert 0.01 * friction_torque(0.01, bad) < 0.0


def _one_sided_derivatives(c: np.ndarray, v0: float, d: float) -> tuple[float, float, float]:
    """Second-order forward, backward and central differences of ``f`` at ``v0``."""
    f = lambda v: float(friction_torque(v, c))  # noqa: E731
    forward = (-3.0 * f(v0) + 4.0 * f(v0 + d) - f(v0 + 2 * d)) / (2 * d)
    backward = (3.0 * f(v0) - 4.0 * f(v0 - d) + f(v0 - 2 * d)) / (2 * d)
    central = (f(v0 + d) - f(v0 - d)) / (2 * d)
    return forward, backward, central


@settings(max_examples=150, deadline=None)
@given(coefficient_sets())
def test_c1_at_zero_and_slope(c):
    slope = friction_slope_at_zero(c)
    g1, g2, g3, g4, g5, g6 = c
    assert slope == pytest.approx(g1 * (g2 - g3) + g4 * g5 + g6, rel=1e-14, abs=1e-300)
    assert slope >= 0.0
    d = 1e-4 / max(g2, g5, 1.0)
    forward, backward, central = _one_sided_derivatives(c, 0.0, d)
    scale = g1 * g2 + g4 * g5 + g6 + 1e-12
    # left and right derivatives agree (no kink at 0) and equal f'(0)
    assert abs(forward - backward) <= 1e-6 * scale
    assert abs(central - slope) <= 1e-6 * scale
    assert abs(forward - slope) <= 1e-6 * scale
    # the derivative is continuous: just left and right of zero it is close to f'(0)
    for v0 in (-5 * d, 5 * d):
        _, _, near = _one_sided_derivatives(c, v0, d)
        assert abs(near - slope) <= 1e-3 * scale


def test_kink_would_be_detected():
    """Control for the C1 test: a sign-like Coulomb term (tanh with a huge g5) shows a kink at the
    resolution used above, so the test can fail."""
    c = np.array([0.0, 0.0, 0.0, 0.05, 1e12, 0.0])
    d = 1e-4 / 1000.0
    forward, backward, central = _one_sided_derivatives(c, 1e-8, d)
    assert abs(forward - backward) > 1e-3 * (0.05 * 1000)


def test_slope_at_zero_paper_like(paper_like):
    assert friction_slope_at_zero(paper_like) == pytest.approx(0.02 * 180 + 0.05 * 200 + 0.005, rel=1e-14)


# --- the kernel evaluates the same formula ----------------------------------------------------


@settings(max_examples=200, deadline=None)
@given(coefficient_sets(), coefficient_sets(), speeds)
def test_kernel_friction_matches_numpy(ca, cu, v):
    p = kernel.model_vector(PRESETS["eom2015"].theta, np.vstack([ca, cu]))
    assert kernel.friction_torque(v, p, 5) == pytest.approx(float(friction_torque(v, ca)), rel=1e-13, abs=1e-15)
    assert kernel.friction_torque(v, p, 11) == pytest.approx(float(friction_torque(v, cu)), rel=1e-13, abs=1e-15)


def test_model_vector_layout(paper_like):
    theta = PRESETS["eom2015"].theta
    fu = np.arange(1.0, 7.0)
    p = kernel.model_vector(theta, np.vstack([paper_like, fu]))
    assert p.shape == (kernel.NP,) and p.dtype == np.float64
    np.testing.assert_array_equal(p[0:5], theta)
    np.testing.assert_array_equal(p[5:11], paper_like)
    np.testing.assert_array_equal(p[11:17], fu)


# --- validation -------------------------------------------------------------------------------


@pytest.mark.parametrize("joint", JOINTS)
@pytest.mark.parametrize("index", range(6))
@pytest.mark.parametrize("bad", [-1e-9, -1.0, math.nan, math.inf, -math.inf])
def test_bad_value_named(joint, index, bad):
    coeffs = _valid()
    coeffs[index] = bad
    name = f"friction.{joint}.{COEFFICIENT_NAMES[index]}"
    with pytest.raises(ValueError) as info:
        resolve_friction({joint: coeffs})
    assert name in str(info.value), str(info.value)
    with pytest.raises(ValueError) as info:
        validate_coefficients(coeffs, f"friction.{joint}")
    assert name in str(info.value), str(info.value)


@pytest.mark.parametrize("joint", JOINTS)
@pytest.mark.parametrize("coeffs", [[0.1] * 5, [0.1] * 7, [], [[0.1] * 6], 0.1])
def test_wrong_length_named(joint, coeffs):
    with pytest.raises(ValueError, match=f"friction\\.{joint}\\b") as info:
        resolve_friction({joint: coeffs})
    assert "6" in str(info.value)


@pytest.mark.parametrize("joint", JOINTS)
def test_non_numeric_named(joint):
    with pytest.raises(ValueError, match=f"friction\\.{joint}\\b"):
        resolve_friction({joint: [0.1, 1, 1, 0.1, 1, "x"]})


@pytest.mark.parametrize("joint", JOINTS)
def test_g2_below_g3_with_hump_rejected(joint):
    with pytest.raises(ValueError) as info:
        resolve_friction({joint: [0.02, 20.0, 200.0, 0.05, 200.0, 0.005]})
    message = str(info.value)
    assert f"friction.{joint}" in message and "g2" in message and "g3" in message, message


def test_g2_below_g3_allowed_without_hump():
    """With g1 = 0 the hump is off and g2, g3 do not matter; g2 == g3 is fine with a hump."""
    out = resolve_friction({"actuated": [0.0, 20.0, 200.0, 0.05, 200.0, 0.005]})
    np.testing.assert_array_equal(out[0], [0.0, 20.0, 200.0, 0.05, 200.0, 0.005])
    out = resolve_friction({"unactuated": [0.02, 50.0, 50.0, 0.0, 0.0, 0.0]})
    np.testing.assert_array_equal(out[1], [0.02, 50.0, 50.0, 0.0, 0.0, 0.0])


@pytest.mark.parametrize("key", ["elbow", "Actuated", "shoulder", "g1"])
def test_unknown_joint_key_named(key):
    with pytest.raises(ValueError, match=key):
        resolve_friction({"actuated": PAPER_LIKE, key: PAPER_LIKE})


def test_not_a_mapping_rejected():
    with pytest.raises(ValueError, match="friction must be a mapping"):
        resolve_friction([list(PAPER_LIKE), [0.0] * 6])  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="friction must be a mapping"):
        resolve_friction("paper")  # type: ignore[arg-type]


def test_array_rejected_with_a_clear_message():
    """A (2, 6) array (what resolve_friction itself returns) is not a valid argument; it must be
    rejected with the package's message, not numpy's 'truth value of an array is ambiguous'."""
    with pytest.raises(ValueError, match="friction must be a mapping"):
        resolve_friction(np.zeros((2, 6)))  # type: ignore[arg-type]


def test_resolve_friction_defaults(paper_like):
    for arg in (None, "default", {}):
        out = resolve_friction(arg)
        assert out.shape == (2, 6) and out.dtype == np.float64
        np.testing.assert_array_equal(out[0], paper_like)
        np.testing.assert_array_equal(out[1], np.zeros(6))
    np.testing.assert_array_equal(resolve_friction("none"), np.zeros((2, 6)))
    np.testing.assert_array_equal(resolve_friction({"actuated": None}), np.zeros((2, 6)))
    fu = [0.0, 0.0, 0.0, 0.001, 100.0, 1e-4]
    out = resolve_friction({"unactuated": fu})
    np.testing.assert_array_equal(out, np.vstack([paper_like, fu]))
    out = resolve_friction({"actuated": fu, "unactuated": None})
    np.testing.assert_array_equal(out, np.vstack([fu, np.zeros(6)]))
    # the default is not shared mutable state
    out[0, 0] = 123.0
    np.testing.assert_array_equal(resolve_friction(None)[0], paper_like)
