"""The realism pieces the env, the batched env, the comparison and RealAIGym's simulator share:
the delay line (per-row delays, rows started afresh) and the actuator (response, noise, limit)."""

from __future__ import annotations

import numpy as np
import pytest

from pendubot_gym.envs.realism import Actuator, DelayLine, noisy_torque, respond


def test_a_per_row_delay_line_gives_each_row_its_own_past():
    delays = np.array([0, 1, 3])
    line = DelayLine(delays, (3, 2), depth=5)
    line.fill(np.full((3, 2), -1.0))
    history: list[list[np.ndarray]] = [[np.full(2, -1.0)] for _ in range(3)]  # a list per row, fill first
    rng = np.random.default_rng(0)
    for k in range(12):
        if k == 6:  # row 2 starts afresh with another delay
            line.set_delay(np.array([2]), np.array([4]))
            line.fill_rows(np.array([2]), np.full((1, 2), 9.0))
            history[2] = [np.full(2, 9.0)]
            delays[2] = 4
        x = rng.standard_normal((3, 2))
        got = line.push(x)
        for i in range(3):
            history[i].append(x[i])
            want = history[i][max(len(history[i]) - 1 - delays[i], 0)]
            np.testing.assert_array_equal(got[i], want)


def test_one_delay_for_all_rows_is_the_env_delay_line():
    line = DelayLine(2, (4,))
    line.fill(np.zeros(4))
    out = [line.push(np.full(4, float(k))).copy() for k in range(1, 5)]
    np.testing.assert_array_equal(np.array(out)[:, 0], [0.0, 0.0, 1.0, 2.0])
    assert DelayLine(0, (4,)).push(np.ones(4)) is not None
    with pytest.raises(ValueError, match="delay"):
        DelayLine(-1, (4,))
    with pytest.raises(ValueError, match="depth"):
        DelayLine(np.array([3, 1]), (2, 4), depth=2)


def test_the_actuator_starts_from_the_command_or_from_what_was_applied():
    k = np.array([0.5, 0.5])
    cmd = np.array([2.0, -2.0])
    env_like = Actuator((2,), 5.0, k)
    theirs = Actuator((2,), np.array([5.0, 5.0]), k, memory="applied", clip="always")
    noise = np.array([1.0, 1.0])
    a1 = env_like.step(cmd, noise)
    b1 = theirs.step(cmd, noise)
    np.testing.assert_array_equal(a1, b1)  # the first step: from zero, the same
    np.testing.assert_array_equal(a1, noisy_torque(respond(np.zeros(2), cmd, k), noise, 5.0))
    theirs.applied(b1 + 0.25)  # a perturbation added after the motor
    a2 = env_like.step(cmd)
    b2 = theirs.step(cmd)
    np.testing.assert_array_equal(a2, respond(respond(np.zeros(2), cmd, k), cmd, k))  # noise forgotten
    np.testing.assert_array_equal(b2, np.clip(respond(b1 + 0.25, cmd, k), -5.0, 5.0))  # noise remembered


def test_the_actuator_limit_and_k_one():
    over = Actuator((1,), 1.0, 1.9)  # the env: a response's overshoot passes without noise
    assert over.step(np.array([1.0]))[0] > 1.0
    clipped = Actuator((1,), 1.0, 1.9, clip="always")
    assert clipped.step(np.array([1.0]))[0] == 1.0
    cmd = np.array([0.1, 0.7])
    exact = Actuator((2,), 5.0, np.array([1.0, 0.3]), exact_at_one=True)
    exact.step(np.array([0.7, 0.7]))
    got = exact.step(cmd)
    assert got[0] == cmd[0]  # k = 1: the command itself
    assert respond(0.7, cmd[0], 1.0) != cmd[0]  # which the formula misses by a rounding
    out = np.empty(2)
    assert Actuator((2,), 5.0).step(cmd, out=out) is out and (out == cmd).all()
    with pytest.raises(ValueError, match="memory"):
        Actuator((1,), 1.0, memory="later")
    with pytest.raises(ValueError, match="clip"):
        Actuator((1,), 1.0, clip="never")


def test_noisy_torque_of_floats_is_the_array_formula():
    for tau, n in ((0.3, 0.2), (4.9, 0.3), (-4.8, -1.0)):
        assert noisy_torque(tau, n, 5.0) == float(np.clip(np.array([tau]) + n, -5.0, 5.0)[0])
        assert isinstance(noisy_torque(tau, n, 5.0), float)
