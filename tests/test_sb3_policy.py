"""agents/sb3_policy.py, agents/loader.py, agents/hybrid.py and the shipped models."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import pendubot_gym  # noqa: F401
from agents.loader import load_policy
from agents.policy import Policy
from agents.sb3_policy import SB3ModelPolicy, model_algo

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = sorted(p for p in (ROOT / "models").glob("*") if (p / "model.zip").exists())


def _train_module():
    spec = importlib.util.spec_from_file_location("_script_train_p", ROOT / "scripts" / "train.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def tiny_model(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("tiny") / "ppo_tiny"
    _train_module().main(["--algo", "ppo", "--env", "pendubot_gym/PendubotBalance-v0",
                          "--config", str(ROOT / "configs" / "ppo.yml"),
                          "--hyperparams", "{n_envs: 2, n_steps: 64, batch_size: 64, n_epochs: 1}",
                          "--total-steps", "256", "--out", str(out), "--eval-freq", "0", "--checkpoint-freq", "0",
                          "--final-eval-episodes", "0", "--no-progress"])
    return out


def _observations(n: int = 8, env_id: str = "pendubot_gym/PendubotSwingUp-v0") -> np.ndarray:
    env = gym.make(env_id)
    obs = []
    for seed in range(n):
        o, _ = env.reset(seed=seed)
        for _ in range(seed * 7):
            o, *_ = env.step(env.action_space.sample())
        obs.append(o)
    env.close()
    return np.stack(obs)


def test_save_load_gives_the_same_actions(tiny_model):
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    obs = _observations()
    policy = SB3ModelPolicy.load(tiny_model)
    assert model_algo(tiny_model) == "ppo" and policy.vecnormalize is not None
    # the reference pipeline: SB3's own load of the model and of the VecNormalize statistics
    venv = VecNormalize.load(str(tiny_model / "vecnormalize.pkl"),
                             DummyVecEnv([lambda: gym.make("pendubot_gym/PendubotBalance-v0")]))
    venv.training = False
    model = PPO.load(tiny_model / "model.zip", device="cpu")
    expected, _ = model.predict(venv.normalize_obs(obs.astype(np.float32)), deterministic=True)
    got, state = policy.predict(obs)
    assert state is None and got.shape == (8, 1) and got.dtype == np.float32
    np.testing.assert_allclose(got, np.clip(expected, -1, 1), rtol=0, atol=1e-6)
    single, _ = policy.predict(obs[3])
    assert single.shape == (1,)
    np.testing.assert_allclose(single, got[3], atol=1e-6)
    again, _ = SB3ModelPolicy.load(tiny_model).predict(obs)  # a second load: identical
    np.testing.assert_array_equal(again, got)


def test_loader_gives_one_interface(tiny_model):
    env = gym.make("pendubot_gym/PendubotSwingUp-v0")
    obs = _observations(4)
    for spec in ("reference", str(tiny_model), f"hybrid:{tiny_model}", str(tiny_model / "model.zip")):
        policy = load_policy(spec, env)
        assert isinstance(policy, Policy)
        policy.reset()
        action, _ = policy.predict(obs, episode_start=np.ones(4, dtype=bool))
        assert action.shape == (4, 1) and np.all(np.abs(action) <= 1.0)
        single, _ = policy.predict(obs[0], episode_start=np.ones(1, dtype=bool))
        assert single.shape == (1,)
    with pytest.raises(FileNotFoundError):
        load_policy(str(tiny_model / "nothing"), env)
    env.close()


def test_hybrid_swings_with_the_learner_and_balances_with_the_reference(tiny_model):
    from agents.hybrid import HybridPolicy

    env = gym.make("pendubot_gym/PendubotSwingUp-v0")
    learner = SB3ModelPolicy.load(tiny_model)
    hybrid = HybridPolicy.from_env(learner, env)
    reference = load_policy("reference", env)
    hanging = _observations(3)
    inside = np.array([[np.cos(np.pi / 2 + 0.05), np.sin(np.pi / 2 + 0.05), 1.0, 0.0, 0.1, -0.1]])
    obs = np.concatenate([hanging, inside])
    start = np.ones(4, dtype=bool)
    action, state = hybrid.predict(obs, episode_start=start)
    np.testing.assert_array_equal(hybrid.mode(state), [0, 0, 0, 1])
    # outside the switching region: the learner's action; inside: the reference's balancing
    np.testing.assert_allclose(action[:3], learner.predict(hanging)[0], atol=1e-6)
    ref_action, ref_state = reference.predict(obs, episode_start=start)
    np.testing.assert_allclose(action[3], ref_action[3], atol=1e-6)
    assert ref_state[3, reference.column("mode")] == 1
    assert not np.allclose(action[:3], ref_action[:3], atol=1e-3)  # not the energy law
    env.close()


@pytest.mark.parametrize("folder", SHIPPED, ids=[p.name for p in SHIPPED])
def test_shipped_models_load_and_act(folder):
    record = json.loads((folder / "record.json").read_text())
    for key in ("command", "versions", "seed", "wall_time_s", "final_evaluation", "env_id"):
        assert key in record
    assert sum(f.stat().st_size for f in folder.iterdir() if f.is_file()) < 5 * 2**20
    env = gym.make(record["env_id"])
    policy = load_policy(str(folder), env)
    obs, _ = env.reset(seed=0)
    for _ in range(50):
        action, _ = policy.predict(obs)
        assert action.shape == (1,) and np.all(np.abs(action) <= 1)
        obs, _, terminated, truncated, _ = env.step(action)
        assert not terminated
    env.close()


def test_hybrid_asks_the_learner_only_while_swinging_up(tiny_model):
    from agents.hybrid import HybridPolicy

    class Counting:
        def __init__(self, policy):
            self.policy, self.calls = policy, 0

        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            self.calls += 1
            return self.policy.predict(obs, deterministic=deterministic)

    env = gym.make("pendubot_gym/PendubotSwingUp-v0")
    learner = Counting(SB3ModelPolicy.load(tiny_model))
    hybrid = HybridPolicy.from_env(learner, env)
    inside = np.array([[np.cos(np.pi / 2 + 0.05), np.sin(np.pi / 2 + 0.05), 1.0, 0.0, 0.1, -0.1]] * 2)
    _, state = hybrid.predict(inside, episode_start=np.ones(2, dtype=bool))
    assert learner.calls == 0 and np.all(hybrid.mode(state) == 1)
    hybrid.predict(_observations(2), episode_start=np.ones(2, dtype=bool))
    assert learner.calls == 1
    env.close()
