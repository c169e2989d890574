"""pendubot train (scripts/train.py): smoke trainings per algorithm, the zoo-format configs, the record, rl_zoo3."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from test_sb3_policy import ALLOWED_PICKLED, load_without, pickled_packages

from pendubot_gym import data
from pendubot_gym.cli import common as cli
from pendubot_gym.cli import train as train_cli
from pendubot_gym.cli.args import train as train_args
from pendubot_gym.training import zoo
from pendubot_gym.training.train import make_env

ROOT = Path(__file__).resolve().parents[1]
IDS = ("pendubot_gym/PendubotSwingUp-v0", "pendubot_gym/PendubotBalance-v0",
       "pendubot_gym/PendubotSwingUpRandomized-v0", "pendubot_gym/PendubotBalanceRandomized-v0")
#: Per algorithm, overrides that make a few hundred steps a complete run (updates included).
SMOKE = {
    "ppo": "{n_envs: 2, n_steps: 64, batch_size: 64, n_epochs: 1, learning_rate: lin_3e-4, clip_range: lin_0.2}",
    "sac": "{n_envs: 2, learning_starts: 50, batch_size: 32, gradient_steps: 1}",
    "td3": "{n_envs: 2, learning_starts: 50, batch_size: 32, gradient_steps: 1}",
}


def smoke_train(tmp_path: Path, algo: str, vec_env: str = "dummy", steps: int = 256) -> Path:
    """A short training as ``python scripts/train.py`` runs it (the invocation its record names)."""
    out = tmp_path / f"{algo}_{vec_env}"
    argv = ["--algo", algo, "--env", "pendubot_gym/PendubotBalance-v0", "--config", str(data.zoo_config(algo)),
            "--hyperparams", SMOKE[algo], "--total-steps", str(steps), "--seed", "3", "--out", str(out),
            "--vec-env", vec_env, "--eval-freq", "128", "--eval-episodes", "1", "--checkpoint-freq", "128",
            "--final-eval-episodes", "2", "--no-progress", "--debug"]
    assert cli.run(train_cli.main, argv, prog="train.py", invocation=("python", "scripts/train.py")) == 0
    return out


@pytest.mark.slow
@pytest.mark.parametrize("algo", ["ppo", "sac", "td3"])
def test_smoke_training_writes_everything(tmp_path, algo):
    out = smoke_train(tmp_path, algo)
    assert (out / "model.zip").exists() and (out / "best_model.zip").exists()
    assert any((out / "checkpoints").glob("model_*_steps.zip"))
    assert any((out / "tb").rglob("events.out.tfevents.*"))
    assert (out / "evaluations.npz").exists()
    normalized = algo == "ppo"  # configs/ppo.yml normalises, sac/td3 do not
    assert (out / "vecnormalize.pkl").exists() == normalized
    record = json.loads((out / "record.json").read_text())
    assert record["command"].startswith("python scripts/train.py --algo " + algo)
    assert "--vec-env dummy" in record["command"] and record["vec_env"] == "dummy"
    assert record["seed"] == 3 and record["algo"] == algo and record["total_timesteps"] == 256
    assert record["versions"]["stable_baselines3"] != "not installed"
    assert record["wall_time_s"] > 0
    final = record["final_evaluation"]
    assert final["episodes"] == 2 and 0.0 <= final["success_rate"] <= 1.0
    # every saved zip and pickle (final, best, checkpoints, statistics) refers to SB3/torch/stdlib only
    packages = pickled_packages(out)
    assert "stable_baselines3" in packages and packages <= ALLOWED_PICKLED, packages - ALLOWED_PICKLED


@pytest.mark.slow
def test_saved_models_load_where_rl_zoo3_cannot_be_imported(tmp_path):
    out = smoke_train(tmp_path, "ppo")  # lin_ schedules for the learning rate and the clip range
    from stable_baselines3 import PPO

    model = PPO.load(out / "model.zip", device="cpu")
    assert model.learning_rate(0.5) == 1.5e-4 and model.clip_range(0.25) == 0.05
    paths = [out / "model.zip", out / "best_model.zip", *sorted((out / "checkpoints").glob("*")), out]
    result = load_without(paths)
    assert result.returncode == 0, result.stderr[-3000:]
    assert f"loaded {len(paths)}" in result.stdout


def test_linear_schedule_gives_the_rl_zoo_floats():
    from rl_zoo3.utils import linear_schedule

    rng = np.random.default_rng(0)
    # the progress values of the shipped balance training (16 x 512 steps a rollout, 1.5M) and random ones
    progress = [1.0 - k * 8192 / 1.5e6 for k in range(185)] + list(rng.uniform(-0.1, 1.0, 10_000))
    for initial in (3e-4, 0.2, 7.3e-5):
        ours, theirs = zoo.linear_schedule(initial), linear_schedule(initial)
        assert all(ours(p) == theirs(p) for p in progress)


@pytest.mark.slow
@pytest.mark.parametrize("algo", ["ppo", "sac", "td3"])
def test_smoke_training_on_the_batched_adapter(tmp_path, algo):
    out = smoke_train(tmp_path, algo, vec_env="adapter")
    record = json.loads((out / "record.json").read_text())
    assert record["vec_env"] == "adapter" and "--vec-env adapter" in record["command"]
    assert (out / "model.zip").exists() and (out / "best_model.zip").exists()


@pytest.mark.parametrize("algo", ["ppo", "sac", "td3"])
def test_configs_are_zoo_format_with_every_id(algo):
    entries = yaml.safe_load(data.zoo_config(algo).read_text())
    assert set(IDS) <= set(entries)
    for env_id in IDS:
        settings, kwargs = zoo.split_hyperparams(entries[env_id])
        assert settings["n_timesteps"] > 0 and settings["policy"] == "MlpPolicy"
        assert "net_arch" in kwargs["policy_kwargs"]
        cls = zoo.algo_class(algo)
        # every remaining key is an argument of the algorithm
        import inspect

        params = inspect.signature(cls.__init__).parameters
        assert set(kwargs) <= set(params), set(kwargs) - set(params)


def test_env_kwargs_merge_and_reach_the_env(tmp_path):
    settings, _ = zoo.split_hyperparams({"env_kwargs": {"reward_weights": {"upright": 2.0}}})
    assert settings["env_kwargs"] == {"reward_weights": {"upright": 2.0}}
    args = train_args.build_parser().parse_args(["--algo", "ppo", "--env", "pendubot_gym/PendubotBalance-v0",
                                            "--env-kwargs", '{"reward_weights": {"upright": 3}}'])
    assert args.env_kwargs == {"reward_weights": {"upright": 3}}
    venv, kind = make_env("pendubot_gym/PendubotBalance-v0", 2, 0, {"reward_weights": {"upright": 7.0}}, "dummy")
    assert kind == "dummy" and venv.num_envs == 2
    assert venv.envs[0].unwrapped.config.reward_weights[3] == 7.0
    venv.close()


def test_missing_entry_is_an_error(tmp_path):
    from pendubot_gym.cli.common import UsageError

    cfg = tmp_path / "c.yml"
    cfg.write_text("other/Env-v0: {n_timesteps: 10}\n")
    missing = "has no entry for 'pendubot_gym/PendubotBalance-v0'; it has other/Env-v0"
    with pytest.raises(zoo.ConfigError, match=missing):
        zoo.load_zoo_entry(cfg, "pendubot_gym/PendubotBalance-v0")
    cfg.write_text("pendubot_gym/PendubotBalance-v0: {n_timesteps: 10, n_envs: 0}\n")
    with pytest.raises(UsageError, match="n_envs 0"):
        train_cli.main(["--algo", "ppo", "--env", "pendubot_gym/PendubotBalance-v0", "--config", str(cfg),
                    "--out", str(tmp_path / "run")])


@pytest.mark.slow
def test_rl_zoo_trains_from_our_config(tmp_path):
    cmd = [sys.executable, "-m", "rl_zoo3.train", "--algo", "ppo", "--env", "pendubot_gym/PendubotBalance-v0",
           "--gym-packages", "pendubot_gym", "-conf", str(data.zoo_config("ppo")), "-n", "300",
           "-f", str(tmp_path / "zoo"), "--eval-freq", "-1", "--n-eval-envs", "1"]
    result = subprocess.run(cmd, capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert result.returncode == 0, result.stderr[-2000:]
    assert list((tmp_path / "zoo" / "ppo").glob("*/pendubot_gym-PendubotBalance-v0.zip"))
