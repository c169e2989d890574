"""The SB3 adapter: same episodes as SB3's make_vec_env on the single env, SB3 info conventions,
VecMonitor / VecNormalize on top, and PPO training on it."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
import stable_baselines3  # noqa: E402,F401  (the rl extra; CI installs it)
from stable_baselines3 import PPO  # noqa: E402
from stable_baselines3.common.env_util import make_vec_env  # noqa: E402
from stable_baselines3.common.vec_env import VecCheckNan, VecMonitor, VecNormalize  # noqa: E402

import pendubot_gym  # noqa: E402, F401
from pendubot_gym.envs.sb3 import PendubotSB3VecEnv, make_sb3_vec_env  # noqa: E402

BALANCE = "pendubot_gym/PendubotBalanceRandomized-v0"
SWING_UP = "pendubot_gym/PendubotSwingUpRandomized-v0"


@pytest.mark.parametrize(
    ("env_id", "kwargs"),
    [
        (BALANCE, {"max_episode_steps": 12}),  # terminations (falls) and truncations
        (SWING_UP, {"max_episode_steps": 60, "torque_noise": 0.2, "measurement_noise": (0.01, 0.1), "delay": 1}),
    ],
)
def test_adapter_episodes_match_make_vec_env_on_the_single_env(env_id, kwargs):
    n, seed = 3, 11
    ours = make_sb3_vec_env(env_id, n_envs=n, seed=seed, **kwargs)
    ref = make_vec_env(env_id, n_envs=n, seed=seed, env_kwargs=kwargs)
    np.testing.assert_array_equal(ours.reset(), ref.reset())
    rng = np.random.default_rng(5)
    ours_eps, ref_eps = [], []
    for _ in range(400):
        actions = rng.uniform(-1, 1, (n, 1)).astype(np.float32)
        obs, reward, done, infos = ours.step(actions)
        obs_r, reward_r, done_r, infos_r = ref.step(actions)
        np.testing.assert_allclose(obs, obs_r, rtol=0, atol=1e-6)
        np.testing.assert_allclose(reward, reward_r, rtol=1e-6, atol=1e-6)
        assert reward.dtype == np.float32 and done.dtype == np.bool_
        np.testing.assert_array_equal(done, done_r)
        for i in np.flatnonzero(done):
            np.testing.assert_allclose(infos[i]["terminal_observation"], infos_r[i]["terminal_observation"], atol=1e-6)
            assert infos[i]["TimeLimit.truncated"] == infos_r[i]["TimeLimit.truncated"]
            assert infos[i]["diverged"] == infos_r[i]["diverged"]
            ours_eps.append(infos[i]["episode"])
            ref_eps.append(infos_r[i]["episode"])
    assert len(ours_eps) >= n
    assert [int(e["l"]) for e in ours_eps] == [int(e["l"]) for e in ref_eps]
    # VecMonitor sums float32 rewards, Monitor float64 ones: equal to float32 precision.
    np.testing.assert_allclose([e["r"] for e in ours_eps], [e["r"] for e in ref_eps], rtol=1e-5, atol=1e-4)
    if env_id == BALANCE:
        lengths = [int(e["l"]) for e in ours_eps]
        assert min(lengths) < 12 and max(lengths) == 12  # some fell, some were truncated


def test_sb3_conventions_seed_options_attrs_and_infos():
    env = PendubotSB3VecEnv(
        gym.make_vec("pendubot_gym/PendubotSwingUp-v0", num_envs=4, max_episode_steps=3), info_keys=("upright",)
    )
    assert env.get_attr("render_mode") == [None] * 4 and env.env_is_wrapped(VecMonitor) == [False] * 4
    assert env.get_attr("num_envs", indices=[1, 2]) == [4, 4]
    state = (0.3, -0.1, 0.0, 0.0)
    env.seed(0)
    env.set_options({"state": state})
    obs = env.reset()
    np.testing.assert_allclose(obs[:, :4], [[np.cos(0.3), np.sin(0.3), np.cos(-0.1), np.sin(-0.1)]] * 4, atol=1e-6)
    np.testing.assert_array_equal(env.get_attr("state")[0][:, 0], 0.3)
    assert env.env_method("reset_subenvs", [2], indices=[2]) == [None]
    zeros = np.zeros((4, 1), dtype=np.float32)
    for _ in range(3):
        obs, _, done, infos = env.step(zeros)
        assert all("upright" in info for info in infos)
    assert done.all()
    for info in infos:
        assert info["TimeLimit.truncated"] and info["terminal_observation"].shape == (6,)
        assert info["state"].shape == (4,) and info["time"] == pytest.approx(0.03)
    # the new episodes (options are used once): started near hanging, not at `state`
    assert np.all(obs[:, 1] < -0.99)
    with pytest.raises(TypeError):
        PendubotSB3VecEnv(make_vec_env("pendubot_gym/PendubotSwingUp-v0", n_envs=1))
    env.close()


def test_ppo_trains_on_the_adapter_under_vecnormalize_and_vecmonitor():
    env = VecCheckNan(
        VecNormalize(make_sb3_vec_env("pendubot_gym/PendubotBalance-v0", n_envs=4, seed=0, max_episode_steps=100)),
        raise_exception=True,
    )
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        model = PPO("MlpPolicy", env, n_steps=64, batch_size=64, n_epochs=1, seed=0, device="cpu")
        model.learn(total_timesteps=512)
    assert [str(w.message) for w in caught] == []
    assert model.num_timesteps == 512 and len(model.ep_info_buffer) > 0
    normalize = env.venv
    assert normalize.obs_rms.count > 512 and np.all(np.isfinite(normalize.obs_rms.var))
    obs = env.reset()
    action, _ = model.predict(obs, deterministic=True)
    assert action.shape == (4, 1)
    _, _, done, infos = env.step(action)
    assert len(infos) == 4


@pytest.mark.parametrize("info_keys", ["upright", ("friction",), ("speed",), (1,), 5])
def test_info_keys_are_checked_at_construction(info_keys):
    """A key present only at some steps (``friction``) or unknown would raise KeyError mid-training."""
    with pytest.raises(ValueError, match="info_keys"):
        PendubotSB3VecEnv(gym.make_vec("pendubot_gym/PendubotSwingUp-v0", num_envs=2), info_keys=info_keys)
