"""PendubotVectorEnv through gym.make_vec: spaces, NEXT_STEP autoreset, the seeding contract with the
single env, bad actions, divergence, infos, Gymnasium's vector wrappers and the random streams."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.error import ResetNeeded
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

import pendubot_gym
from pendubot_gym import PendubotVectorEnv
from pendubot_gym.envs.vector_env import _NormalStreams

IDS = list(pendubot_gym.ENV_IDS)
N = 8
SWING_UP = "pendubot_gym/PendubotSwingUp-v0"
RANDOMIZED = "pendubot_gym/PendubotSwingUpRandomized-v0"

#: Option sets for the seeding contract: randomisation, every realism option, autoresets within the run.
REALISM = [
    pytest.param(RANDOMIZED, {"max_episode_steps": 40}, id="randomized"),
    pytest.param(
        "pendubot_gym/PendubotBalanceRandomized-v0",
        {"max_episode_steps": 60, "randomize": {"friction": {"actuated": (0.5, 2.0)}, "params": {"m2": (0.8, 1.2)}}},
        id="balance-falls-params-randomized",
    ),
    pytest.param(
        RANDOMIZED,
        {"max_episode_steps": 35, "measurement_noise": (0.01, 0.1), "torque_noise": 0.3, "torque_response": 0.5,
         "delay": 2},
        id="noise-response-delay",
    ),
    pytest.param(
        RANDOMIZED,
        {"max_episode_steps": 35, "measurement_noise": (0.02, 0.0), "velocity_filter": True, "observe_friction": True,
         "torque_pulses": [(0.05, 0.05, 1.0, -0.5), (0.2, 0.03, -2.0, 0.0)]},
        id="filter-pulses-friction-obs",
    ),
    pytest.param(
        SWING_UP,
        {"max_episode_steps": 200, "friction": "none", "max_velocity": 25.0, "torque_noise": 0.2,
         "measurement_noise": (0.0, 0.2)},
        id="divergence-with-noise",
    ),
]


def _actions(rng: np.random.Generator, n: int = N) -> np.ndarray:
    return rng.uniform(-1.3, 1.3, (n, 1)).astype(np.float32)  # some outside [-1, 1]: clipped


class _SingleEnvsNextStep:
    """``n`` single envs from ``gym.make``, seeded ``seed + i``, with NEXT_STEP autoreset by hand."""

    def __init__(self, env_id: str, n: int, seed: int, **kwargs):
        self.envs = [gym.make(env_id, **kwargs) for _ in range(n)]
        self.done = np.zeros(n, dtype=bool)
        self.first = [env.reset(seed=seed + i) for i, env in enumerate(self.envs)]

    def step(self, actions):
        out = []
        for i, env in enumerate(self.envs):
            if self.done[i]:
                obs, info = env.reset()
                out.append((obs, 0.0, False, False, info))
            else:
                out.append(env.step(actions[i]))
            self.done[i] = out[-1][2] or out[-1][3]
        return out


def test_make_vec_builds_the_native_batched_env_for_every_id_with_batched_spaces():
    for env_id in IDS:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            env = gym.make_vec(env_id, num_envs=N)
        assert [str(w.message) for w in caught] == []
        assert isinstance(env, PendubotVectorEnv) and env.num_envs == N
        assert env.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP
        assert env.max_episode_steps == gym.spec(env_id).max_episode_steps and env.spec.id == env_id
        single = gym.make(env_id)
        assert env.single_observation_space == single.observation_space
        assert env.single_action_space == single.action_space
        assert env.observation_space == batch_space(single.observation_space, N)
        assert env.action_space == batch_space(single.action_space, N)
        obs, info = env.reset(seed=0)
        assert obs.dtype == np.float32 and obs.shape == (N, 6) and env.observation_space.contains(obs)
        assert info["state"].shape == (N, 4) and info["_state"].all()
        env.action_space.seed(0)
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert env.observation_space.contains(obs)
        assert reward.dtype == np.float64 and reward.shape == (N,)
        assert terminated.dtype == np.bool_ and truncated.dtype == np.bool_ and terminated.shape == (N,)
        env.close()
        env.close()


@pytest.mark.parametrize(("env_id", "kwargs"), REALISM)
def test_seeding_contract_sub_env_i_is_the_single_env_seeded_s_plus_i(env_id, kwargs):
    seed = 17
    vec = gym.make_vec(env_id, num_envs=N, **kwargs)
    ref = _SingleEnvsNextStep(env_id, N, seed, **kwargs)
    obs, info = vec.reset(seed=seed)
    for i, (obs_i, info_i) in enumerate(ref.first):
        np.testing.assert_array_equal(info["state"][i], info_i["state"])
        np.testing.assert_array_equal(info["friction"][i], info_i["friction"])
        assert info["params"][i] == info_i["params"]
        np.testing.assert_array_equal(obs[i], obs_i)
    rng = np.random.default_rng(3)
    restarts = diverged = 0
    for k in range(150):
        actions = _actions(rng)
        obs, reward, terminated, truncated, info = vec.step(actions)
        for i, (obs_i, r_i, term_i, trunc_i, info_i) in enumerate(ref.step(actions)):
            np.testing.assert_allclose(info["state"][i], info_i["state"], rtol=0, atol=1e-12, err_msg=f"step {k}")
            np.testing.assert_allclose(obs[i], obs_i, rtol=0, atol=1e-6, err_msg=f"step {k}")
            assert abs(reward[i] - r_i) <= 1e-12 and terminated[i] == term_i and truncated[i] == trunc_i
            assert info["time"][i] == pytest.approx(info_i["time"], abs=1e-12)
            assert info["torque"][i] == pytest.approx(info_i["torque"], abs=1e-12)
            assert info["diverged"][i] == info_i["diverged"]
            if info.get("_friction", np.zeros(N, bool))[i]:
                restarts += 1
                np.testing.assert_array_equal(info["friction"][i], info_i["friction"])
                assert info["params"][i] == info_i["params"]
            diverged += bool(info["diverged"][i])
        assert np.all(np.isfinite(obs)) and np.all(np.isfinite(reward))
    assert restarts >= N  # the contract holds across autoresets too
    if "max_velocity" in kwargs:
        assert diverged > 0


def test_autoreset_is_next_step_and_ignores_the_actions_of_finishing_sub_envs():
    env = gym.make_vec(SWING_UP, num_envs=N, max_episode_steps=5)
    twin = gym.make_vec(SWING_UP, num_envs=N, max_episode_steps=5)
    env.reset(seed=1)
    twin.reset(seed=1)
    zeros = np.zeros((N, 1), dtype=np.float32)
    for k in range(5):
        _, _, terminated, truncated, info = env.step(zeros)
        twin.step(zeros)
        assert not terminated.any() and truncated.all() == (k == 4)
    assert np.allclose(info["time"], 0.05)
    # The autoreset step: reward 0, not done, time 0, new episode drawn; actions ignored.
    obs, reward, terminated, truncated, info = env.step(np.ones((N, 1), dtype=np.float32))
    obs_t, *_ = twin.step(-np.ones((N, 1), dtype=np.float32))
    np.testing.assert_array_equal(obs, obs_t)
    assert np.all(reward == 0.0) and not terminated.any() and not truncated.any()
    assert np.all(info["time"] == 0.0) and info["_friction"].all() and info["_params"].all()
    assert np.all(np.abs(info["state"] - np.array([-np.pi / 2, 0, 0, 0])) <= 0.05)
    _, _, _, _, info = env.step(zeros)
    assert np.allclose(info["time"], 0.01) and "friction" not in info


def test_only_finished_sub_envs_restart_balance_falls():
    env = gym.make_vec("pendubot_gym/PendubotBalance-v0", num_envs=N)
    env.reset(seed=0)
    env.unwrapped.reset_subenvs([0, 1], options={"state": (np.pi / 2 + 0.5, 0.0, 0.0, 0.0)})  # these fall
    zeros = np.zeros((N, 1), dtype=np.float32)
    for _ in range(300):
        _, reward, terminated, _, info = env.step(zeros)
        if terminated.any():
            break
    assert terminated[:2].all() and not terminated[2:].any()
    _, reward, terminated, _, info = env.step(zeros)
    np.testing.assert_array_equal(info["_friction"], [True, True] + [False] * (N - 2))
    assert np.all(info["time"][:2] == 0.0) and np.all(info["time"][2:] > 0.1)
    assert np.all(reward[:2] == 0.0)


@pytest.mark.parametrize(
    ("actions", "needle"),
    [
        (np.full((N, 1), np.nan, dtype=np.float32), "finite"),
        (np.r_[np.zeros(N - 1), np.inf].reshape(N, 1), "finite"),
        (np.zeros(N), "shape"),
        (np.zeros((N, 2)), "shape"),
        (np.zeros((N - 1, 1)), "shape"),
        (0.5, "shape"),
        ([["a"]] * N, "numeric"),
    ],
)
def test_bad_actions_raise_value_error_and_leave_the_env_unchanged(actions, needle):
    env = gym.make_vec(SWING_UP, num_envs=N)
    env.reset(seed=0)
    before = env.unwrapped.state
    with pytest.raises(ValueError, match=needle):
        env.step(actions)
    np.testing.assert_array_equal(env.unwrapped.state, before)
    env.step(np.zeros((N, 1), dtype=np.float32))


def test_divergence_is_flagged_never_nan_and_the_sub_env_restarts_next_step():
    env = gym.make_vec(SWING_UP, num_envs=N, friction="none", max_velocity=30.0)
    env.reset(seed=0)
    ones = np.ones((N, 1), dtype=np.float32)
    last_obs = None
    for _ in range(2000):
        obs, reward, terminated, _, info = env.step(ones)
        assert np.all(np.isfinite(obs)) and np.all(np.isfinite(reward)) and np.all(np.isfinite(info["state"]))
        if info["diverged"].any():
            break
        last_obs = obs
    div = info["diverged"]
    assert terminated[div].all() and np.all(reward[div] < -50)
    assert list(info["divergence"][div]) == ["velocity_limit"] * div.sum()
    np.testing.assert_array_equal(info["_divergence"], div)
    np.testing.assert_array_equal(obs[div], last_obs[div])  # the observation repeats
    assert np.all(np.abs(info["state"][div, 2:]) <= 30.0)
    obs, reward, terminated, _, info = env.step(ones)
    assert not info["diverged"][div].any() and np.all(info["time"][div] == 0.0) and np.all(reward[div] == 0.0)
    assert np.all(np.isfinite(obs))


def test_results_match_sync_vector_env_of_the_single_env_with_infos():
    kwargs = {"max_episode_steps": 30, "measurement_noise": (0.01, 0.1), "torque_noise": 0.2}
    native = gym.make_vec(RANDOMIZED, num_envs=N, **kwargs)
    sync = gym.make_vec(RANDOMIZED, num_envs=N, vectorization_mode="sync", **kwargs)
    assert native.single_observation_space == sync.single_observation_space
    obs_n, info_n = native.reset(seed=5)
    obs_s, info_s = sync.reset(seed=5)
    np.testing.assert_array_equal(obs_n, obs_s)
    rng = np.random.default_rng(0)
    for _ in range(100):
        actions = _actions(rng)
        obs_n, r_n, te_n, tr_n, info_n = native.step(actions)
        obs_s, r_s, te_s, tr_s, info_s = sync.step(actions)
        np.testing.assert_allclose(obs_n, obs_s, rtol=0, atol=1e-6)
        np.testing.assert_allclose(r_n, r_s, rtol=0, atol=1e-12)
        np.testing.assert_array_equal(te_n, te_s)
        np.testing.assert_array_equal(tr_n, tr_s)
        for key in ("state", "time", "torque", "upright", "diverged"):
            np.testing.assert_allclose(info_n[key], info_s[key], rtol=0, atol=1e-12)
        np.testing.assert_allclose(info_n["external_torque"], np.array([list(e) for e in info_s["external_torque"]]))


def test_threads_or_not_give_identical_results():
    kwargs = {"max_episode_steps": 25, "torque_noise": 0.1}
    runs = []
    for parallel in (False, True, None):
        env = PendubotVectorEnv(num_envs=32, parallel=parallel, randomize=True, **kwargs)
        obs, _ = env.reset(seed=2)
        rng = np.random.default_rng(1)
        trace = [obs]
        for _ in range(60):
            obs, reward, *_ = env.step(_actions(rng, 32))
            trace += [obs, reward, env.state]
        runs.append(trace)
    for other in runs[1:]:
        for a, b in zip(runs[0], other, strict=True):
            np.testing.assert_array_equal(a, b)


def test_reset_with_seed_list_reset_mask_and_options():
    env = gym.make_vec(RANDOMIZED, num_envs=4)
    _, info = env.reset(seed=[10, None, 12, 13])
    single = gym.make(RANDOMIZED)
    _, ref = single.reset(seed=12)
    np.testing.assert_array_equal(info["friction"][2], ref["friction"])
    for _ in range(3):
        env.step(np.zeros((4, 1), dtype=np.float32))
    mask = np.array([False, True, False, False])
    state = (0.1, 0.2, 0.0, 0.0)
    obs, info = env.reset(options={"reset_mask": mask, "state": state})
    np.testing.assert_array_equal(info["_state"], mask)
    np.testing.assert_array_equal(info["state"][1], state)
    assert info["time"][1] == 0.0 and info["time"][0] == pytest.approx(0.03)
    with pytest.raises(ValueError, match="reset_mask"):
        env.reset(options={"reset_mask": np.zeros(4, dtype=bool)})
    with pytest.raises(ValueError, match="one seed per sub-env"):
        env.reset(seed=[1, 2])
    with pytest.raises(ValueError, match="teleport"):
        env.reset(options={"teleport": True})


def test_invalid_construction_and_order_errors():
    with pytest.raises(ValueError, match="num_envs"):
        PendubotVectorEnv(num_envs=0)
    with pytest.raises(ValueError, match="max_episode_steps"):
        PendubotVectorEnv(num_envs=2, max_episode_steps=0)
    with pytest.raises(ValueError, match="no_such_argument"):
        gym.make_vec(SWING_UP, num_envs=2, no_such_argument=1)
    with pytest.raises(ValueError, match="torque_limit"):
        PendubotVectorEnv(num_envs=2, torque_limit=-1.0)
    with pytest.raises(ValueError, match="render_mode"):
        PendubotVectorEnv(num_envs=2, render_mode="human")
    env = PendubotVectorEnv(num_envs=2)
    with pytest.raises(ResetNeeded):
        env.step(np.zeros((2, 1), dtype=np.float32))


def test_gymnasium_vector_wrappers_record_episodes_and_list_infos():
    env = gym.make_vec(SWING_UP, num_envs=N, max_episode_steps=20)
    env = gym.wrappers.vector.RecordEpisodeStatistics(env)
    env = gym.wrappers.vector.DictInfoToList(env)
    env.reset(seed=0)
    episodes = []
    for _ in range(21):
        _, _, _, _, infos = env.step(np.zeros((N, 1), dtype=np.float32))
        assert isinstance(infos, list) and len(infos) == N
        episodes += [info["episode"] for info in infos if "episode" in info]
    assert len(episodes) == N and all(int(ep["l"]) == 20 for ep in episodes)


def test_render_rgb_array_one_frame_per_sub_env():
    env = gym.make_vec(SWING_UP, num_envs=2, render_mode="rgb_array")
    env.reset(seed=0)
    frames = env.render()
    assert len(frames) == 2 and all(f.shape == (500, 500, 3) and f.dtype == np.uint8 for f in frames)
    env.close()
    env.close()


def test_normal_streams_hand_out_the_generator_sequence_and_rewind_exactly():
    streams = _NormalStreams(3, length=7)
    for i in range(3):
        streams.seed(i, 100 + i)
    refs = [seeding.np_random(100 + i)[0] for i in range(3)]
    got = [[], [], []]
    rng = np.random.default_rng(0)
    for _ in range(40):
        rows = np.flatnonzero(rng.random(3) < 0.7)
        k = int(rng.integers(1, 4))
        for row, values in zip(rows, streams.take(rows, k), strict=True):
            got[row] += list(values)
        if rng.random() < 0.1:  # a new episode: the generator is used directly
            i = int(rng.integers(3))
            np.testing.assert_array_equal(refs[i].standard_normal(len(got[i])), got[i])
            got[i] = []
            assert streams.generator(i).uniform() == refs[i].uniform()
    for i in range(3):
        np.testing.assert_array_equal(refs[i].standard_normal(len(got[i])), got[i])


_TWO_THREADS = """
import threading

import gymnasium as gym
import numba
import numpy as np

import pendubot_gym  # noqa: F401

ID = "pendubot_gym/PendubotSwingUpRandomized-v0"
actions = np.random.default_rng(0).uniform(-1, 1, (150, 64, 1)).astype(np.float32)


def run(parallel, out, k):
    env = gym.make_vec(ID, num_envs=64, parallel=parallel, measurement_noise=(0.01, 0.1))
    env.reset(seed=k)
    for a in actions:
        obs, *_ = env.step(a)
    out[k] = (env.unwrapped.state, obs)


threaded, serial = {}, {}
threads = [threading.Thread(target=run, args=(True, threaded, k)) for k in range(2)]
for t in threads:
    t.start()
for t in threads:
    t.join()
for k in range(2):
    run(False, serial, k)
    assert all(np.array_equal(a, b) for a, b in zip(threaded[k], serial[k]))
print("layer", numba.threading_layer())
"""


def test_two_threads_stepping_threaded_batched_envs_under_numbas_workqueue_layer():
    """numba's workqueue layer aborts the process when two threads launch parallel regions at
    once; the batched env serialises its launches there (and steps serially when it would wait)."""
    import os
    import subprocess
    import sys

    env = {**os.environ, "NUMBA_THREADING_LAYER": "workqueue"}
    done = subprocess.run([sys.executable, "-c", _TWO_THREADS], env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.split()[-1] == "workqueue"
