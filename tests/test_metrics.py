"""Trajectory metrics against hand-computed values on short synthetic trajectories."""

from __future__ import annotations

import numpy as np
import pytest

from pendubot_gym.rollout import metrics as m

T = np.array([0.0, 0.5, 1.0, 1.5, 2.0])


def test_final_stretch_start_and_failures():
    mask = np.array([[1, 0, 1, 1, 1], [1, 1, 1, 1, 1], [0, 0, 0, 0, 0], [1, 1, 1, 1, 0]], bool)
    np.testing.assert_array_equal(m.time_to_stay(T, mask), [1.0, 0.0, np.inf, np.inf])


def test_swing_up_time_uses_tip_height_above_ninety_percent_of_reach():
    l1, l2 = 0.2, 0.3
    up, down = (np.pi / 2, 0.0, 0.0, 0.0), (-np.pi / 2, 0.0, 0.0, 0.0)
    bent = (np.pi / 2, 0.7, 0.0, 0.0)  # tip at 0.2 + 0.3 cos 0.7 = 0.429 < 0.45
    x = np.array([down, up, bent, up, up])
    assert m.end_effector_height(np.array(bent), l1, l2) == pytest.approx(0.2 + 0.3 * np.cos(0.7))
    assert m.swing_up_time(T, x, l1, l2) == 1.5
    assert m.swing_up_time(T, x[[0, 1, 2, 3, 2]], l1, l2) == np.inf


def test_upright_mask_wraps_angles():
    x = np.array([[np.pi / 2 + 2 * np.pi, 2 * np.pi, 0.1, -0.1], [np.pi / 2, 0.5, 0.0, 0.0], [np.pi / 2, 0, 0.31, 0]])
    np.testing.assert_array_equal(m.upright_mask(x), [True, False, False])


def test_torque_and_energy_criteria_by_hand():
    x = np.zeros((5, 4))
    x[:, 0] = [0.0, 0.1, 0.3, 0.2, 0.2]
    x[:, 2:] = [[1, 0], [0, 2], [1, 1], [0, 0], [5, 5]]
    u = np.array([1.0, -2.0, 3.0, 0.0, 4.0])
    # |0.1*1| + |0.2*-2| + |-0.1*3| + |0*0| = 0.8
    assert m.energy(x, u) == pytest.approx(0.8)
    assert m.max_torque(u) == 4.0
    assert m.integrated_torque(T, u) == pytest.approx(0.5 * (1 + 2 + 3 + 0))
    assert m.torque_cost(T, u) == pytest.approx(0.5 * (1 + 4 + 9 + 0))
    assert m.torque_smoothness(u) == pytest.approx(np.std([-3.0, 5.0, -3.0, 4.0]))
    assert m.velocity_cost(T, x) == pytest.approx(0.5 * (1 + 4 + 2 + 0))


def test_metrics_broadcast_over_a_batch():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(3, 5, 4))
    u = rng.normal(size=(3, 5))
    batch = m.torque_cost(T, u)
    assert batch.shape == (3,)
    np.testing.assert_allclose(batch, [m.torque_cost(T, u[i]) for i in range(3)])
    np.testing.assert_allclose(m.energy(x, u), [m.energy(x[i], u[i]) for i in range(3)])
    assert m.limit_cycle_amplitude(T, x).shape == (3, 2)


def test_limit_cycle_amplitude_of_a_sine():
    t = np.linspace(0.0, 10.0, 10_001)
    x = np.zeros((t.size, 4))
    x[:, 0] = np.pi / 2 + 0.02 * np.sin(2 * np.pi * 3 * t)
    x[:, 1] = -0.05 * np.cos(2 * np.pi * 3 * t)
    np.testing.assert_allclose(m.limit_cycle_amplitude(t, x, window=2.0), [0.02, 0.05], rtol=1e-3)


def test_v2_score_formula():
    crit = {"swing_up_time": 2.0, "energy": 6.0, "torque_cost": 2.0, "torque_smoothness": 0.01, "velocity_cost": 40.0}
    # every criterion is a tenth of its normalisation constant
    assert m.v2_score(True, crit) == pytest.approx(1.0 - np.tanh(np.pi / 10))
    assert m.v2_score(False, crit) == 0.0
    batch = {k: np.array([v, np.inf]) for k, v in crit.items()}
    np.testing.assert_allclose(m.v2_score(np.array([True, False]), batch), [1.0 - np.tanh(np.pi / 10), 0.0])


def test_break_at_wraps_inserts_a_gap_at_each_wrap_only():
    t = np.arange(6.0)
    angle = np.array([3.0, 3.1, 3.2, 3.3, 0.0, -0.1])  # wraps once between 3.1 and 3.2 (past pi)
    tt, yy = m.break_at_wraps(t, angle)
    assert tt.size == yy.size == 7
    assert np.isnan(yy[2]) and np.isnan(tt[2])
    finite = np.isfinite(yy)
    np.testing.assert_allclose(yy[finite], m.wrap(angle))
    np.testing.assert_array_equal(tt[finite], t)
    # a fast move that does not wrap (2.5 rad in one sample) is kept as it is
    tt, yy = m.break_at_wraps(t[:2], np.array([-1.2, 1.3]))
    assert np.isfinite(yy).all() and yy.size == 2
