"""The one rollout loop (pendubot_gym.rollout.loop.run_batch) and its batches."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import pendubot_gym  # noqa: F401  (registers the ids)
from agents.policy import Policy
from pendubot_gym.rollout.batch import BatchedRows, LockstepEnvs
from pendubot_gym.rollout.loop import run_batch, run_lockstep

SWING = "pendubot_gym/PendubotSwingUp-v0"
BALANCE = "pendubot_gym/PendubotBalance-v0"


class Counting(Policy):
    """Constant action, a state counting the steps since each row's episode start."""

    def __init__(self, value: float) -> None:
        self.value = value
        self.starts: list[np.ndarray] = []
        self.resets = 0

    def reset(self) -> None:
        self.resets += 1

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        obs = np.asarray(obs)
        self.starts.append(np.array(episode_start))
        st = np.zeros((obs.shape[0], 1)) if state is None else state + 1.0
        st[np.asarray(episode_start, dtype=bool)] = 0.0
        return np.full((obs.shape[0], 1), self.value, dtype=np.float32), st


def test_a_row_past_its_end_repeats_its_last_step_and_the_loop_stops_when_all_ended():
    policy = Counting(0.3)
    # the balance task ends when the arm falls: the three rows end at different steps
    r = run_lockstep(BALANCE, policy, [3, 4, 5], n_steps=400, record=True)
    assert policy.resets == 1
    assert policy.starts[0].all() and not any(s.any() for s in policy.starts[1:])
    assert (r.length < 400).all() and len(set(r.length.tolist())) > 1
    assert r.terminated.all() and not r.truncated.any() and not r.diverged.any()
    last = int(r.length.max())
    assert len(policy.starts) == last  # stopped after the last row ended
    for i, n in enumerate(r.length):
        for arr in (r.states, r.torque, r.external, r.policy_state):
            np.testing.assert_array_equal(arr[i, n:], np.broadcast_to(arr[i, n - 1], arr[i, n:].shape))
        assert not r.upright[i, n:].any()
        assert r.final_policy_state[i, 0] == n - 1  # the state of the row's last step
    # a single env run alone gives the same episode (the lockstep rows are single envs)
    env = gym.make(BALANCE)
    obs, info = env.reset(seed=4)
    xs = []
    for _ in range(int(r.length[1])):
        obs, _, terminated, truncated, info = env.step(np.array([0.3], dtype=np.float32))
        xs.append(info["state"])
    env.close()
    assert terminated
    np.testing.assert_array_equal(np.array(xs), r.states[1, : r.length[1]])


def test_returns_sum_the_rewards_and_truncation_ends_a_row():
    r = run_lockstep(lambda: gym.make(SWING, max_episode_steps=50), Counting(0.0), [0, 1], n_steps=80,
                     record=("returns", "torque"))
    assert (r.length == 50).all() and r.truncated.all() and not r.terminated.any()
    env = gym.make(SWING)
    env.reset(seed=1)
    total = sum(env.step(np.zeros(1, dtype=np.float32))[1] for _ in range(50))
    env.close()
    assert r.returns[1] == pytest.approx(total, rel=0, abs=0)
    assert r.states is None and r.torque.shape == (2, 80)


def test_divergence_ends_a_row_in_the_batched_env_too():
    b = 3
    env = gym.make_vec(SWING, num_envs=b, vectorization_mode="vector_entry_point", max_episode_steps=200,
                       parallel=False, max_velocity=4.0)
    env.reset(seed=[7, 8, 9])
    try:
        r = run_batch(BatchedRows([(env, np.arange(b))]), Counting(1.0), 200, ("state",))
    finally:
        env.close()
    assert r.diverged.all() and r.terminated.all()
    ref = run_lockstep(lambda: gym.make(SWING, max_velocity=4.0, max_episode_steps=200), Counting(1.0), [7, 8, 9],
                       n_steps=200, record=("state",))
    np.testing.assert_array_equal(r.length, ref.length)
    np.testing.assert_array_equal(r.states, ref.states)  # autoreset rows past their end are not read


def test_lockstep_envs_refuse_mismatched_options():
    with pytest.raises(ValueError, match="options"):
        LockstepEnvs(lambda: gym.make(SWING), [0, 1], [None])
