"""Realism options: derivative filter (50), delay, torque noise and response, pulses, sensor noise."""

from __future__ import annotations

import numpy as np
import pytest

from pendubot_gym import PendubotEnv
from pendubot_gym.envs.realism import DelayLine, DerivativeFilter, pulse_torques, validate_pulses


@pytest.mark.parametrize("dt", [0.001, 0.01])
def test_derivative_filter_matches_eq50_frequency_response(dt):
    filt = DerivativeFilter(dt=dt)
    wc, zeta = 10.0, 0.7
    for w in (0.5, 3.0, 10.0, 25.0):
        t = np.arange(0.0, 20.0, dt)
        y = np.sin(w * t)
        z = filt.rest_state(np.array([y[0]]))
        out = np.array([filt.step(z, np.array([yk]))[0] for yk in y])
        s = 1j * w
        expected = wc**2 * s / (s**2 + 2 * zeta * wc * s + wc**2) * np.exp(1j * w * t)
        tail = t > 10.0  # transient gone
        tol = 0.02 * abs(expected[0]) + 1e-3 * (w * dt) ** 0 * (1 if dt < 0.005 else 5)
        assert np.max(np.abs(out[tail] - expected[tail].imag)) < tol


def test_derivative_filter_at_rest_outputs_zero_and_tracks_a_ramp():
    filt = DerivativeFilter(dt=0.001)
    z = filt.rest_state(np.array([0.3, -1.2]))
    np.testing.assert_allclose(filt.step(z.copy(), np.array([0.3, -1.2])), 0.0, atol=1e-12)
    z = filt.rest_state(np.array([0.0, 0.0]))
    for k in range(3000):
        v = filt.step(z, np.array([2.0, -0.5]) * k * 0.001)
    np.testing.assert_allclose(v, [2.0, -0.5], rtol=1e-6)


def test_env_velocity_filter_estimates_velocity_from_angles_only():
    env = PendubotEnv(velocity_filter={"wc": 30.0}, control_dt=0.001, measurement_noise=(0.0, 5.0))
    obs, info = env.reset(seed=0, options={"state": (-np.pi / 2 + 0.3, 0.0, 0.0, 0.0)})
    filt = DerivativeFilter(dt=0.001, wc=30.0)
    z = filt.rest_state(info["state"][:2])
    filt.step(z, info["state"][:2])
    est, true = [], []
    for _ in range(1500):
        obs, _, _, _, info = env.step(np.zeros(1, dtype=np.float32))
        expected = filt.step(z, info["state"][:2])
        np.testing.assert_allclose(obs[4:], expected, rtol=1e-5, atol=1e-5)  # velocity noise not used
        est.append(obs[4])
        true.append(info["state"][2])
    est, true = np.array(est), np.array(true)
    # the estimate follows the swinging link (about 1.3 Hz) with the filter's lag, not exactly
    assert np.corrcoef(est[300:], true[300:])[0, 1] > 0.9
    assert np.max(np.abs(est - true)) > 1e-3


def test_delay_shifts_observations_by_whole_control_steps():
    plain, delayed = PendubotEnv(), PendubotEnv(delay=3)
    o0, _ = plain.reset(seed=4)
    d0, _ = delayed.reset(seed=4)
    np.testing.assert_array_equal(o0, d0)
    seq_plain, seq_delayed = [o0], []
    rng = np.random.default_rng(0)
    for _ in range(30):
        a = rng.uniform(-1, 1, 1).astype(np.float32)
        seq_plain.append(plain.step(a)[0])
        seq_delayed.append(delayed.step(a)[0])
    for k in range(3, 30):
        np.testing.assert_array_equal(seq_delayed[k], seq_plain[k - 2])
    for k in range(2):
        np.testing.assert_array_equal(seq_delayed[k], o0)


def test_delay_line_unit():
    line = DelayLine(2, (1,))
    line.fill(np.array([0.0]))
    assert [float(line.push(np.array([v]))[0]) for v in (1, 2, 3, 4)] == [0.0, 0.0, 1.0, 2.0]


def test_torque_response_is_first_order_per_control_step():
    env = PendubotEnv(torque_response=0.25)
    env.reset(seed=0)
    tau = 0.0
    for _ in range(10):
        _, _, _, _, info = env.step(np.array([0.8], dtype=np.float32))
        tau += 0.25 * (np.float32(0.8) * 5.0 - tau)
        assert info["torque"] == pytest.approx(tau)


def test_torque_noise_has_the_requested_spread_and_respects_the_limit():
    env = PendubotEnv(torque_noise=0.5)
    env.reset(seed=0)
    applied = [env.step(np.array([0.2], dtype=np.float32))[4]["torque"] for _ in range(1000)]
    assert np.std(applied) == pytest.approx(0.5, rel=0.1)
    assert np.mean(applied) == pytest.approx(1.0, abs=0.06)
    env = PendubotEnv(torque_noise=2.0)
    env.reset(seed=0)
    assert max(abs(env.step(np.ones(1, dtype=np.float32))[4]["torque"]) for _ in range(300)) <= 5.0


def test_measurement_noise_spread():
    env = PendubotEnv(measurement_noise=(0.01, 0.2))
    env.reset(seed=0, options={"state": (-np.pi / 2, 0.0, 0.0, 0.0)})
    obs = np.array([env.step(np.zeros(1, dtype=np.float32))[0] for _ in range(2000)])
    assert np.std(obs[:, 4]) == pytest.approx(0.2, rel=0.1)
    assert np.std(np.arctan2(obs[:, 3], obs[:, 2])) == pytest.approx(0.01, rel=0.15)


def test_torque_pulses_act_when_scheduled_and_move_the_plant():
    pulses = [(0.5, 0.1, 1.0, 0.0), (1.0, 0.05, 0.0, -0.3)]
    env, quiet = PendubotEnv(task="balance", torque_pulses=pulses), PendubotEnv(task="balance")
    start = {"state": (np.pi / 2, 0.0, 0.0, 0.0)}
    env.reset(seed=0, options=start)
    quiet.reset(seed=0, options=start)
    ext, diff = [], []
    for _ in range(120):
        _, _, _, _, info = env.step(np.zeros(1, dtype=np.float32))
        _, _, _, _, info_q = quiet.step(np.zeros(1, dtype=np.float32))
        ext.append(info["external_torque"])
        diff.append(np.abs(info["state"] - info_q["state"]).max())
    ext = np.array(ext)  # step k acts on [0.01 k, 0.01 (k + 1))
    assert np.all(ext[50:60, 0] == 1.0) and np.all(ext[:50, 0] == 0.0) and np.all(ext[60:, 0] == 0.0)
    assert np.all(ext[100:105, 1] == -0.3) and ext[105, 1] == 0.0
    assert diff[49] == 0.0 and diff[60] > 1e-3
    env.reset(seed=0, options={**start, "torque_pulses": None})
    assert env.step(np.zeros(1, dtype=np.float32))[4]["external_torque"] == (0.0, 0.0)


def test_pulse_torques_vectorised():
    pulses = validate_pulses([{"t_start": 0.0, "duration": 1.0, "tau_a": 2.0}, (0.5, 1.0, 1.0, 3.0)])
    ta, tu = pulse_torques(pulses, np.array([0.25, 0.75, 1.25, 2.0]))
    np.testing.assert_array_equal(ta, [2.0, 3.0, 1.0, 0.0])
    np.testing.assert_array_equal(tu, [0.0, 3.0, 3.0, 0.0])
