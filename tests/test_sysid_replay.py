"""Replay: batched windows through the kernel, jittered times, torques on both joints, delay."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from scipy.integrate import solve_ivp

import pendubot_gym  # noqa: F401
from pendubot_gym.dynamics import kernel
from pendubot_gym.dynamics.params import PRESETS
from pendubot_gym.sysid import record_episode
from pendubot_gym.sysid.replay import replay_windows, simulate, window_starts

HW = PRESETS["dfki_c1_hw"]
FRICTION = np.array([[0.01, 60.0, 8.0, 0.15, 80.0, 0.002], [0.0, 0.0, 0.0, 0.1, 60.0, 0.001]])
P = kernel.model_vector(HW.theta, FRICTION, HW.rotor)


def _inputs(n_windows, k, rng, jitter=True):
    dt = np.full((n_windows, k - 1), 0.002)
    if jitter:
        dt += rng.choice([0.0, 0.0, 0.0, 1e-5, 1.5e-3], size=dt.shape)
    start = rng.uniform(0, 5, (n_windows, 1))
    times = np.concatenate([np.zeros((n_windows, 1)), np.cumsum(dt, axis=1)], axis=1) + start
    tau = np.stack([0.6 * np.sin(7 * times + rng.uniform(0, 6, (n_windows, 1))),
                    0.4 * np.sin(11 * times + rng.uniform(0, 6, (n_windows, 1)))], axis=-1)
    x0 = rng.uniform([-2.5, -1, -3, -3], [-0.5, 1, 3, 3], (n_windows, 4))
    return x0, times, tau


def test_uniform_samples_no_delay_are_the_kernels_steps_bit_for_bit():
    rng = np.random.default_rng(0)
    x0, times, tau = _inputs(5, 40, rng, jitter=False)
    times = times[:, :1] + 0.002 * np.arange(40)  # the same period to the bit: h = 0.002 / 2
    sim = simulate(P, x0, times, times, tau, sim_dt=1e-3)
    for w in range(5):
        x = x0[w].copy()
        for k in range(39):
            h = times[w, k + 1] - times[w, k]
            kernel.integrate(x, tau[w, k, 0], tau[w, k, 1], P, h / 2, 2, 1e3)
            assert sim.states[w, k + 1].tobytes() == x.tobytes()
    assert not sim.diverged.any()


def _reference(x0, times, torque_times, torques, delay, p):
    """solve_ivp across each piece where the delayed torque is constant (independent of the
    replay's segment logic)."""
    switches = torque_times + delay
    events = np.union1d(times, switches[(switches > times[0]) & (switches < times[-1])])
    x, out = np.array(x0, dtype=float), [np.array(x0, dtype=float)]
    for a, b in zip(events[:-1], events[1:], strict=True):
        j = np.searchsorted(switches, a + 1e-12, side="right") - 1
        ua, uu = torques[j]
        sol = solve_ivp(lambda t, y, ua=ua, uu=uu: kernel.rhs(y, ua, uu, p), (a, b), x, method="DOP853", rtol=1e-11,
                        atol=1e-12)
        x = sol.y[:, -1]
        if np.any(np.isclose(times, b, rtol=0, atol=1e-12)):
            out.append(x.copy())
    return np.array(out)


@pytest.mark.parametrize("delay", [0.0, 0.0037, 0.004])
def test_jittered_times_and_delay_match_an_accurate_solver(delay):
    rng = np.random.default_rng(1)
    x0, times, tau = _inputs(3, 60, rng)
    # commands from 5 samples before the window so that the delay has a history
    t_cmd = np.concatenate([times[:, :1] - 0.002 * np.arange(5, 0, -1), times], axis=1)
    tq = np.concatenate([np.repeat(tau[:, :1], 5, axis=1) * -1.0, tau], axis=1)
    p = kernel.model_vector(HW.theta, np.array([[0.0, 0, 0, 0.1, 20.0, 0.002], [0, 0, 0, 0.05, 20.0, 0.001]]),
                            HW.rotor)
    sim = simulate(p, x0, times, t_cmd, tq, delay=delay, sim_dt=2.5e-4)
    for w in range(3):
        ref = _reference(x0[w], times[w], t_cmd[w], tq[w], delay, p)
        assert ref.shape == sim.states[w].shape
        np.testing.assert_allclose(sim.states[w], ref, rtol=0, atol=5e-8)
    # the delay matters at this size: a replay without it is far off
    if delay > 0:
        undelayed = simulate(p, x0, times, t_cmd, tq, sim_dt=2.5e-4)
        assert np.abs(undelayed.states - sim.states)[:, :, :2].max() > 1e-4


def test_delay_is_a_shift_of_the_command_times():
    rng = np.random.default_rng(2)
    x0, times, tau = _inputs(4, 50, rng)
    t_cmd = np.concatenate([times[:, :1] - 0.01, times], axis=1)
    tq = np.concatenate([tau[:, :1], tau], axis=1)
    a = simulate(P, x0, times, t_cmd, tq, delay=0.0031)
    b = simulate(P, x0, times, t_cmd + 0.0031, tq, delay=0.0)
    np.testing.assert_allclose(a.states, b.states, rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match="no torque command before"):
        simulate(P, x0, times, times, tau, delay=0.001)


def test_a_diverging_window_is_flagged_and_does_not_touch_the_others():
    rng = np.random.default_rng(3)
    x0, times, tau = _inputs(6, 80, rng)
    tau[2] *= 500.0  # spins far past v_max
    sim = simulate(P, x0, times, times, tau, v_max=100.0)
    assert sim.diverged.tolist() == [False, False, True, False, False, False]
    assert np.isnan(sim.states[2, -1]).all() and np.isfinite(sim.states[2, 0]).all()
    keep = [0, 1, 3, 4, 5]
    alone = simulate(P, x0[keep], times[keep], times[keep], tau[keep], v_max=100.0)
    assert alone.states.tobytes() == sim.states[keep].tobytes()


def test_replay_of_an_env_episode_reproduces_its_true_states():
    """An env episode (rotors, friction on both joints, torque response, an elbow pulse) recorded
    with record_episode: replaying the applied torques from the first true state gives the true
    states; the commanded torques do not (the torque response)."""
    env = gym.make("pendubot_gym/PendubotSwingUp-v0", params="dfki_c1_hw", control_dt=0.002, torque_limit=6.0,
                   friction={"actuated": FRICTION[0], "unactuated": FRICTION[1]}, torque_response=0.3,
                   max_episode_steps=5000)
    rng = np.random.default_rng(4)
    rec = record_episode(env, rng.uniform(-0.2, 0.2, (300, 1)).astype(np.float32), seed=0,
                         options={"torque_pulses": [(0.1, 0.2, 0.0, 0.3)]})
    true = rec.meta["true_state"]
    windows = window_starts([rec], duration=0.5, stride=0.1)
    assert windows.length == 251 and len(windows) == 1
    sim = replay_windows(P, [rec], windows,
                         true[windows.start], torque="measured")
    np.testing.assert_allclose(sim.states[0], true[:251], rtol=0, atol=1e-9)
    cmd = replay_windows(kernel.model_vector(HW.theta, FRICTION, HW.rotor), [rec], windows, true[windows.start])
    assert np.abs(cmd.states[0, :, :2] - true[:251, :2]).max() > 1e-3


def test_window_starts_and_errors():
    rng = np.random.default_rng(5)
    from pendubot_gym.sysid import Recording

    recs = [Recording(np.arange(n) * 0.002, rng.normal(size=(n, 2)), rng.normal(size=(n, 2)), name=f"r{n}")
            for n in (300, 700)]
    w = window_starts(recs, duration=0.25, stride=0.1, margin=0.02)
    assert w.length == 126 and w.start.min() == 10
    assert all(s + w.length <= recs[r].n for r, s in zip(w.rec, w.start, strict=True))
    assert set(w.rec.tolist()) == {0, 1}
    with pytest.raises(ValueError, match="no window"):
        window_starts(recs, duration=10.0)
    with pytest.raises(ValueError, match="margin"):
        replay_windows(P, recs, window_starts(recs, 0.25), np.zeros((len(window_starts(recs, 0.25)), 4)), delay=0.004)
    with pytest.raises(ValueError, match="x0"):
        simulate(P, np.full((1, 4), math.nan), np.array([[0.0, 1.0]]), np.array([[0.0, 1.0]]), np.zeros((1, 2, 2)))


def test_argument_types_are_cast_once_so_the_kernel_compiles_once():
    """np.float32 / np.int32 / int numbers and float32 / int arrays give the float64 run's numbers
    and add no compiled signature to the kernel (each would take a minute to compile)."""
    rng = np.random.default_rng(5)
    x0, times, tau = _inputs(3, 20, rng)
    ref = simulate(P, x0, times, times, tau, sim_dt=float(np.float32(1e-3)))
    before = len(kernel.integrate_batch.signatures)
    for v_max in (np.float32(1e3), np.int32(1000), 1000, np.float64(1e3)):
        sim = simulate(list(P), x0, times, times, tau, sim_dt=np.float32(1e-3), v_max=v_max, delay=np.int64(0))
        np.testing.assert_array_equal(sim.states, ref.states)
    sim = simulate(list(P), x0.tolist(), times, times, tau.astype(np.float32).astype(np.float64))
    assert np.all(np.isfinite(sim.states))
    assert len(kernel.integrate_batch.signatures) == before


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"v_max": 0}, r"v_max \(rad/s\) must be a number > 0"),
        ({"v_max": -1.0}, r"v_max"),
        ({"v_max": math.nan}, r"v_max"),
        ({"v_max": True}, r"v_max \(rad/s\) must be a real number"),
        ({"v_max": "1e3"}, r"v_max"),
        ({"sim_dt": 1e-12}, r"sim_dt 1e-12 s needs .* RK4 substeps"),
        ({"sim_dt": 5e-324}, r"sim_dt 4.94066e-324 s needs inf RK4 substeps"),
        ({"sim_dt": 10**400}, r"sim_dt \(s\) must be a finite number"),
        ({"v_max": -10**400}, r"v_max"),
        ({"sim_dt": 0.0}, r"sim_dt"),
        ({"sim_dt": math.inf}, r"sim_dt"),
        ({"delay": math.nan}, r"delay"),
        ({"delay": -0.001}, r"delay"),
        ({"x0": "complex"}, r"x0 must be an array of real numbers"),
        ({"torques": "bool"}, r"torques must be an array of real numbers"),
        ({"times": "nan"}, r"times and torque_times must be finite"),
    ],
)
def test_nonsense_arguments_are_refused_naming_them(kwargs, match):
    rng = np.random.default_rng(6)
    x0, times, tau = _inputs(2, 10, rng)
    args = {"x0": x0, "times": times, "torques": tau}
    if kwargs.get("x0") == "complex":
        kwargs["x0"] = x0 + 0j
    if kwargs.get("torques") == "bool":
        kwargs["torques"] = tau > 0
    if kwargs.get("times") == "nan":
        kwargs["times"] = np.where(np.arange(10) == 3, np.nan, times)
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        simulate(P, args.pop("x0"), args.pop("times"), times, args.pop("torques"), **args)


def test_v_max_inf_counts_only_non_finite_states_as_diverged():
    rng = np.random.default_rng(7)
    x0, times, tau = _inputs(2, 10, rng)
    sim = simulate(P, x0, times, times, tau, v_max=math.inf)
    assert not sim.diverged.any()


@pytest.mark.parametrize(
    ("args", "match"),
    [
        ((math.nan,), r"window duration \(s\) must be a finite number > 0"),
        ((math.inf,), r"window duration"),
        ((0.5, math.nan), r"window stride"),
        ((0.5, math.inf), r"window stride"),
        ((0.5, None, math.nan), r"window margin"),
        ((0.5, None, -1.0), r"window margin"),
        ((1e-9,), r"under half a sample period"),
        ((1e9,), r"no window of 1e\+09 s"),
    ],
)
def test_bad_window_starts_are_refused_naming_them(args, match):
    env = gym.make("pendubot_gym/PendubotSwingUp-v0", control_dt=0.002, max_episode_steps=200)
    rec = record_episode(env, np.zeros((100, 1), np.float32), seed=0)
    with pytest.raises(ValueError, match=match):
        window_starts([rec], *args)
    with pytest.raises(ValueError, match="non-empty sequence of Recording"):
        window_starts([], 0.1)
