"""PendubotEnv: the Gymnasium contract, checkers, determinism, errors, randomisation, info."""

from __future__ import annotations

import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env

import pendubot_gym
from pendubot_gym import PendubotEnv
from pendubot_gym.dynamics import kernel
from pendubot_gym.dynamics.friction import PAPER_LIKE

IDS = list(pendubot_gym.ENV_IDS)


@pytest.mark.parametrize("env_id", IDS)
def test_gymnasium_check_env_with_render_checks_and_no_warnings(env_id):
    env = gym.make(env_id, render_mode="rgb_array")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        gym_check_env(env.unwrapped)  # also makes a "human" env and renders it
    assert [str(w.message) for w in caught] == []
    env.close()


@pytest.mark.parametrize("env_id", IDS)
def test_sb3_check_env_no_warnings(env_id):
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = gym.make(env_id)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sb3_check_env(env.unwrapped, warn=True)
    assert [str(w.message) for w in caught] == []


def test_make_with_module_prefix_and_time_limit():
    env = gym.make("pendubot_gym:pendubot_gym/PendubotSwingUp-v0")
    assert env.spec.max_episode_steps == 1000
    env.reset(seed=0)
    zero = np.zeros(1, dtype=np.float32)
    for _ in range(1000):
        _, _, terminated, truncated, info = env.step(zero)
        assert not terminated
    assert truncated and info["time"] == pytest.approx(10.0)


def _rollout(env, seed, n=200):
    obs, info = env.reset(seed=seed)
    rng = np.random.default_rng(123)
    out = [obs]
    for _ in range(n):
        obs, r, term, trunc, info = env.step(rng.uniform(-1, 1, 1).astype(np.float32))
        out.append(np.concatenate([obs, [r], info["state"]]))
        if term or trunc:
            break
    return np.concatenate(out)


@pytest.mark.parametrize("env_id", ["pendubot_gym/PendubotSwingUpRandomized-v0"])
def test_same_seed_same_rollout_and_different_seed_differs(env_id):
    kwargs = dict(measurement_noise=(0.01, 0.1), torque_noise=0.1)
    a = _rollout(gym.make(env_id, **kwargs), seed=7)
    b = _rollout(gym.make(env_id, **kwargs), seed=7)
    c = _rollout(gym.make(env_id, **kwargs), seed=8)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a[: c.size], c[: a.size])


def test_pickle_round_trip_continues_identically():
    env = gym.make("pendubot_gym/PendubotSwingUpRandomized-v0", measurement_noise=(0.01, 0.1), delay=2,
                   velocity_filter=True)
    env.reset(seed=3)
    for _ in range(50):
        env.step(np.array([0.4], dtype=np.float32))
    clone = pickle.loads(pickle.dumps(env))
    for _ in range(50):
        o1, r1, *_ , i1 = env.step(np.array([-0.3], dtype=np.float32))
        o2, r2, *_ , i2 = clone.step(np.array([-0.3], dtype=np.float32))
        np.testing.assert_array_equal(o1, o2)
        np.testing.assert_array_equal(i1["state"], i2["state"])
        assert r1 == r2


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({"params": {"m1": -1.0, "m2": 0.73, "l1": 0.15, "lc1": 0.09, "lc2": 0.08, "I1": 0.0073, "I2": 1e-4}},
         "params.m1"),
        ({"params": {"preset": "eom2015", "lc1": 0.5}}, "params.lc1"),
        ({"params": {"preset": "eom2015", "mass": 0.5}}, "mass"),
        ({"params": "nonexistent"}, "nonexistent"),
        ({"friction": {"actuated": (0.02, 200, 20, 0.05, 200)}}, "friction.actuated"),
        ({"friction": {"actuated": (0.02, 200, 20, -0.05, 200, 0.005)}}, "friction.actuated.g4"),
        ({"friction": {"elbow": None}}, "elbow"),
        ({"torque_limit": 0.0}, "torque_limit"),
        ({"control_dt": float("nan")}, "control_dt"),
        ({"sim_dt": 0.02}, "sim_dt"),
        ({"randomize": {"friction": {"actuated": (2.0, 0.5)}}}, "randomize.friction.actuated.scale"),
        ({"randomize": {"weather": 1}}, "weather"),
        ({"reward_weights": {"speed": 1.0}}, "speed"),
        ({"torque_response": 3.0}, "torque_response"),
        ({"delay": -1}, "delay"),
        ({"torque_pulses": [(1.0, -0.1, 1.0, 0.0)]}, "torque_pulses[0]"),
        ({"velocity_filter": {"wc": -1}}, "velocity_filter.wc"),
        ({"no_such_argument": 1}, "no_such_argument"),
        ({"task": "juggle"}, "task"),
    ],
)
def test_invalid_arguments_raise_value_error_naming_the_problem(kwargs, needle):
    with pytest.raises(ValueError, match=needle.replace("[", r"\[").replace("]", r"\]")):
        PendubotEnv(**kwargs)


@pytest.mark.parametrize(
    ("action", "needle"),
    [(np.array([np.nan], dtype=np.float32), "finite"), (np.array([np.inf]), "finite"),
     (np.zeros(2), "shape"), (np.zeros((1, 1)), "shape"), (0.5, "shape")],
)
def test_bad_actions_raise_value_error(action, needle):
    env = PendubotEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match=needle):
        env.step(action)


def test_out_of_range_actions_are_clipped():
    env = PendubotEnv()
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([7.0]))
    assert info["torque"] == pytest.approx(5.0)
    _, _, _, _, info = env.step(np.array([-7.0]))
    assert info["torque"] == pytest.approx(-5.0)


def test_reset_options_start_exactly_there_and_override_friction_and_params():
    env = PendubotEnv(randomize=True)
    state = (0.3, -0.2, 1.0, -2.0)
    obs, info = env.reset(seed=0, options={"state": state, "friction": {"actuated": None}, "params": "dfki_c1"})
    np.testing.assert_array_equal(info["state"], state)
    np.testing.assert_allclose(obs, [np.cos(0.3), np.sin(0.3), np.cos(-0.2), np.sin(-0.2), 1.0, -2.0], rtol=1e-6)
    assert np.all(info["friction"] == 0.0)
    assert info["params"] == pendubot_gym.PRESETS["dfki_c1"]
    with pytest.raises(ValueError, match="teleport"):
        env.reset(options={"teleport": True})
    with pytest.raises(ValueError, match="options\\['state'\\]"):
        env.reset(options={"state": (0.0, 0.0, np.nan, 0.0)})


def test_default_randomisation_scales_actuated_friction_log_uniformly_and_leaves_elbow_frictionless():
    env = gym.make("pendubot_gym/PendubotSwingUpRandomized-v0")
    ratios = []
    for seed in range(400):
        _, info = env.reset(seed=seed)
        assert np.all(info["friction"][1] == 0.0)
        ratios.append(info["friction"][0] / np.asarray(PAPER_LIKE))
    ratios = np.array(ratios)
    assert ratios.min() >= 0.5 and ratios.max() <= 2.0
    logs = np.log2(ratios)  # log-uniform on [0.5, 2] is uniform on [-1, 1] in log2
    assert abs(logs.mean()) < 0.06 and abs(logs.std() - 1 / np.sqrt(3)) < 0.04
    assert abs(np.corrcoef(logs[:, 3], logs[:, 4])[0, 1]) < 0.15  # coefficients drawn independently


def test_randomisation_of_params_and_absolute_elbow_ranges():
    env = PendubotEnv(randomize={"friction": {"unactuated": {"g6": (1e-5, 1e-3)}}, "params": {"m2": (0.9, 1.1)}})
    seen_m2, seen_b = set(), []
    for seed in range(50):
        _, info = env.reset(seed=seed)
        seen_m2.add(info["params"].m2)
        seen_b.append(info["friction"][1, 5])
        assert 0.9 * 0.73 <= info["params"].m2 <= 1.1 * 0.73
        np.testing.assert_array_equal(info["friction"][0], PAPER_LIKE)
    assert len(seen_m2) == 50 and 1e-5 <= min(seen_b) and max(seen_b) <= 1e-3


def test_randomisation_draws_one_uniform_per_range_in_order():
    """The episode draw consumes the generator as one uniform per randomised quantity in order
    (actuated g1..g6, unactuated g1..g6, then parameters), log-uniform as exp of a uniform in
    log space: the contract that keeps seeded episodes (and the shipped results) reproducible."""
    from pendubot_gym.dynamics.params import resolve_params
    from pendubot_gym.envs.randomize import Randomization

    spec = {"friction": {"actuated": {"scale": (0.5, 2.0), "g4": (0.01, 0.1)}, "unactuated": {"g6": (1e-5, 1e-3)}},
            "params": {"m2": (0.9, 1.1), "I1": (0.8, 1.2)}}
    r = Randomization.from_spec(spec)
    p0, f0 = resolve_params("eom2015"), np.array([PAPER_LIKE, [0.0] * 6])
    for seed in range(20):
        params, friction = r.sample(np.random.default_rng(seed), p0, f0)
        rng = np.random.default_rng(seed)

        def draw(lo, hi, rng=rng):
            return float(np.exp(rng.uniform(np.log(lo), np.log(hi))))

        want = f0.copy()
        for c in range(6):
            want[0, c] = draw(0.01, 0.1) if c == 3 else want[0, c] * draw(0.5, 2.0)
        want[1, 5] = draw(1e-5, 1e-3)
        m2 = p0.m2 * draw(0.9, 1.1)  # PendubotParams order: m1, m2, ..., I1
        i1 = p0.I1 * draw(0.8, 1.2)
        np.testing.assert_array_equal(friction, want)
        assert params.m2 == m2 and params.I1 == i1


def test_observe_friction_appends_normalised_coefficients():
    env = gym.make("pendubot_gym/PendubotSwingUpRandomized-v0", observe_friction=True)
    obs, info = env.reset(seed=1)
    assert obs.shape == (18,) and env.observation_space.contains(obs)
    np.testing.assert_allclose(obs[6:12], info["friction"][0] / np.asarray(PAPER_LIKE), rtol=1e-6)
    np.testing.assert_array_equal(obs[12:], 0.0)


def test_divergence_ends_episode_with_flag_and_no_nan():
    # a frictionless plant under full torque spins up past the velocity limit
    env = PendubotEnv(friction="none", max_velocity=30.0)
    obs, _ = env.reset(seed=0)
    for _ in range(2000):
        new_obs, reward, terminated, truncated, info = env.step(np.ones(1, dtype=np.float32))
        assert np.all(np.isfinite(new_obs)) and np.isfinite(reward)
        if terminated:
            break
        obs = new_obs
    assert terminated and info["diverged"] and info["divergence"] == "velocity_limit"
    np.testing.assert_array_equal(new_obs, obs)
    assert np.all(np.abs(info["state"][2:]) <= 30.0)
    assert reward < -50


def test_info_contents_and_upright_flag():
    env = PendubotEnv(task="balance")
    _, info = env.reset(seed=0, options={"state": (np.pi / 2, 0.0, 0.0, 0.0)})
    assert set(info) >= {"state", "time", "upright", "friction", "params", "diverged", "torque"}
    _, _, _, _, info = env.step(np.zeros(1, dtype=np.float32))
    assert info["upright"] and info["time"] == pytest.approx(0.01) and info["state"].dtype == np.float64
    _, info = env.reset(options={"state": (np.pi / 2 + 0.5, 0.0, 0.0, 0.0)})
    _, _, _, _, info = env.step(np.zeros(1, dtype=np.float32))
    assert not info["upright"]


def test_balance_task_terminates_when_fallen_swing_up_does_not():
    for task, expect in (("balance", True), ("swing_up", False)):
        env = PendubotEnv(task=task)
        env.reset(seed=0, options={"state": (np.pi / 2 + 0.3, 0.0, 0.0, 0.0)})
        ended = False
        for _ in range(300):
            _, _, terminated, _, info = env.step(np.zeros(1, dtype=np.float32))
            if terminated:
                ended = True
                err = abs((info["state"][0] - np.pi / 2 + np.pi) % (2 * np.pi) - np.pi)
                err_u = abs((info["state"][1] + np.pi) % (2 * np.pi) - np.pi)
                assert max(err, err_u) > 0.8
                break
        assert ended is expect


def test_reward_is_documented_formula():
    weights = {"height": 2.0, "velocity": 0.1, "torque": 0.5, "upright": 3.0}
    env = PendubotEnv(reward_weights=weights)
    env.reset(seed=0, options={"state": (0.2, 0.4, 1.0, -1.5)})
    _, reward, _, _, info = env.step(np.array([0.6], dtype=np.float32))
    qa, qu, dqa, dqu = info["state"]
    th = info["params"].theta
    h = (th[3] * np.sin(qa) + th[4] * np.sin(qa + qu)) / (th[3] + th[4])
    assert reward == pytest.approx(2.0 * h - 0.1 * (dqa**2 + dqu**2) - 0.5 * 0.36 + 3.0 * info["upright"])


def test_env_step_matches_the_kernel():
    env = PendubotEnv()
    env.reset(seed=0, options={"state": (-1.0, 0.5, 0.0, 0.0)})
    x = np.array([-1.0, 0.5, 0.0, 0.0])
    for a in (0.3, -0.7, 1.0):
        _, _, _, _, info = env.step(np.array([a], dtype=np.float32))
        kernel.integrate(x, float(np.float32(a)) * 5.0, 0.0, env.episode.p, 1e-3, 10, 1e9)
        np.testing.assert_array_equal(info["state"], x)


def test_stiff_randomised_friction_gets_more_substeps():
    env = PendubotEnv(friction={"actuated": np.asarray(PAPER_LIKE) * 2})
    env.reset(seed=0)
    assert env.episode.n_substeps > 10
    assert env.episode.n_substeps * 2.0 >= 0.01 * kernel.stiffness_bound(env.episode.p)


def test_render_rgb_array_shape():
    env = gym.make("pendubot_gym/PendubotSwingUp-v0", render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (500, 500, 3) and frame.dtype == np.uint8
    env.close()
    env.close()


def test_record_video_writes_a_file(tmp_path):
    from gymnasium.wrappers import RecordVideo

    env = RecordVideo(gym.make("pendubot_gym/PendubotSwingUp-v0", render_mode="rgb_array"),
                      video_folder=str(tmp_path / "videos"), episode_trigger=lambda k: k == 0, disable_logger=True)
    env.reset(seed=0)
    for _ in range(30):
        env.step(np.ones(1, dtype=np.float32))
    env.close()
    videos = list((tmp_path / "videos").glob("*.mp4"))
    assert len(videos) == 1 and videos[0].stat().st_size > 1000


def test_observation_space_covers_the_frictionless_whirl_from_the_top():
    env = gym.make("pendubot_gym/PendubotSwingUp-v0", friction="none")
    obs, _ = env.reset(seed=0, options={"state": (np.pi / 2 - 1e-3, 1e-3, 0.0, 0.0)})
    peak = 0.0
    for _ in range(1000):
        obs, _, terminated, truncated, info = env.step(np.zeros(1, dtype=np.float32))
        assert env.observation_space.contains(obs) and not terminated
        peak = max(peak, float(np.abs(info["state"][2:]).max()))
    assert truncated and peak > 60.0
