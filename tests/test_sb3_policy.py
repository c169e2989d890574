"""pendubot_gym/policies/sb3.py, spec.py, hybrid.py and the shipped models."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import pendubot_gym  # noqa: F401
from agents.policy import Policy
from pendubot_gym import data
from pendubot_gym.benchmarks import evaluation as ev
from pendubot_gym.cli import train as train_cli
from pendubot_gym.policies.sb3 import (
    ModelLoadError,
    SB3ModelPolicy,
    load_sb3_model,
    model_algo,
    model_globals,
    pickled_globals,
)
from pendubot_gym.policies.spec import load_policy

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = sorted(p for p in (ROOT / "models").glob("*") if (p / "model.zip").exists())
#: Packages a saved model may pickle: what `pip install -e ".[rl]"` brings, and the standard library.
ALLOWED_PICKLED = {"stable_baselines3", "torch", "numpy", "gymnasium", "collections", "functools", "_operator",
                   "builtins", "copyreg"}
#: Not in the first command's install ([rl,render]); the subprocess below cannot import them.
BLOCKED = ("rl_zoo3", "sb3_contrib", "optuna")
_LOAD_WITHOUT = r"""
import importlib.abc, pickle, sys
from pathlib import Path
blocked = set(sys.argv[1].split(","))


class Blocker(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in blocked:
            raise ModuleNotFoundError(f"No module named {name!r} (blocked)", name=name)
        return None


sys.meta_path.insert(0, Blocker())
import stable_baselines3
from pendubot_gym.policies.sb3 import SB3ModelPolicy, model_algo
for arg in sys.argv[2:]:
    path = Path(arg)
    if path.suffix == ".zip":  # SB3's own load of the zip's algorithm (PPO, SAC, TD3), no custom_objects
        getattr(stable_baselines3, model_algo(path).upper()).load(path, device="cpu")
    elif path.suffix == ".pkl":
        with open(path, "rb") as f:
            pickle.load(f)
    else:
        SB3ModelPolicy.load(path).predict([1.0, 0.0, 1.0, 0.0, 0.0, 0.0])
assert not blocked & {m.split(".")[0] for m in sys.modules}
print("loaded", len(sys.argv) - 2)
"""


def load_without(paths, blocked=BLOCKED) -> subprocess.CompletedProcess:
    """Load model zips (SB3's plain ``PPO.load``), pickles and model folders (``SB3ModelPolicy``) in a
    fresh interpreter in which ``blocked`` packages cannot be imported."""
    return subprocess.run([sys.executable, "-c", _LOAD_WITHOUT, ",".join(blocked), *map(str, paths)],
                          capture_output=True, text=True, timeout=300, cwd=ROOT)


def pickled_packages(folder: Path) -> set[str]:
    """Top-level packages that the zips' ``data`` pickles and the ``.pkl`` files under ``folder`` refer to."""
    names: set[str] = set()
    for zip_path in folder.rglob("*.zip"):
        names |= set().union(*model_globals(zip_path).values())
    for pkl in folder.rglob("*.pkl"):
        names |= pickled_globals(pkl.read_bytes())
    return {n.split(".")[0] for n in names}


@pytest.fixture(scope="module")
def tiny_model(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("tiny") / "ppo_tiny"
    train_cli.main(["--algo", "ppo", "--env", "pendubot_gym/PendubotBalance-v0",
                          "--config", str(data.zoo_config("ppo")),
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
    from pendubot_gym.policies.hybrid import HybridPolicy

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
    from pendubot_gym.policies.hybrid import HybridPolicy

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


@pytest.mark.parametrize("folder", SHIPPED, ids=[p.name for p in SHIPPED])
def test_shipped_models_pickle_only_sb3_torch_and_the_standard_library(folder):
    packages = pickled_packages(folder)
    assert "stable_baselines3" in packages  # the scan sees the pickles at all
    assert packages <= ALLOWED_PICKLED, packages - ALLOWED_PICKLED


def test_shipped_models_load_without_rl_zoo3():
    paths = [*(f / "model.zip" for f in SHIPPED), *(f / "vecnormalize.pkl" for f in SHIPPED), *SHIPPED]
    result = load_without(paths)
    assert result.returncode == 0, result.stderr[-3000:]
    assert f"loaded {len(paths)}" in result.stdout


def test_pickled_globals_reads_without_importing():
    import pickle

    from stable_baselines3.common.utils import ConstantSchedule, FloatSchedule

    data = pickle.dumps([FloatSchedule(ConstantSchedule(0.5)), np.float32(1.0)], protocol=4)
    assert {"stable_baselines3.common.utils.FloatSchedule", "stable_baselines3.common.utils.ConstantSchedule",
            "numpy.dtype"} <= pickled_globals(data)
    # protocol 2 (GLOBAL opcodes, PUT/GET memo) and a module that does not exist: named, not imported
    data = b"\x80\x02cno_such_pkg.sub\nThing\nq\x00)\x81q\x01."
    assert pickled_globals(data) == {"no_such_pkg.sub.Thing"}


def _zoo_pickled_copy(tiny_model: Path, dest: Path) -> Path:
    """``tiny_model`` re-saved with the RL Zoo's linear schedule as its learning rate (what
    ``python -m rl_zoo3.train`` saves for ``lin_3e-4``)."""
    import shutil

    from rl_zoo3.utils import linear_schedule
    from stable_baselines3 import PPO

    shutil.copytree(tiny_model, dest)
    model = PPO.load(dest / "model.zip", device="cpu", custom_objects={"learning_rate": linear_schedule(3e-4)})
    model.save(dest / "model.zip")
    assert "rl_zoo3" in pickled_packages(dest)
    return dest


def test_a_zoo_pickled_model_acts_without_rl_zoo3(tiny_model, tmp_path):
    zoo = _zoo_pickled_copy(tiny_model, tmp_path / "zoo_model")
    plain = load_without([zoo / "model.zip"])  # SB3's own load needs rl_zoo3: the blocker works
    assert plain.returncode != 0 and "rl_zoo3" in plain.stderr
    ours = load_without([zoo])  # the project's loader replaces the training-only schedule
    assert ours.returncode == 0, ours.stderr[-3000:]
    assert "replaced by a constant schedule" in ours.stderr


def test_unreadable_model_files_name_the_file(tiny_model, tmp_path):
    import shutil

    bad = tmp_path / "bad"
    shutil.copytree(tiny_model, bad)
    with pytest.raises(FileNotFoundError, match="no SB3 model"):
        load_sb3_model(bad, "best_model.zip")
    data = (bad / "model.zip").read_bytes()
    (bad / "model.zip").write_bytes(data[: len(data) // 3])
    with pytest.raises(ModelLoadError, match=r"model\.zip"):
        load_sb3_model(bad)
    (bad / "model.zip").write_bytes(data)
    stats = (bad / "vecnormalize.pkl").read_bytes()
    (bad / "vecnormalize.pkl").write_bytes(stats[: len(stats) // 2])
    with pytest.raises(ModelLoadError, match=r"vecnormalize\.pkl"):
        load_sb3_model(bad)
    (bad / "vecnormalize.pkl").write_bytes(stats)
    (bad / "record.json").write_text("{not json")
    with pytest.raises(ModelLoadError, match=r"record\.json"):
        load_sb3_model(bad)
    (bad / "record.json").write_text('{"algo": "dqn2"}')
    with pytest.raises(ModelLoadError, match="unknown algorithm 'dqn2'"):
        load_sb3_model(bad)
    (bad / "record.json").unlink()
    model, vecnorm = load_sb3_model(bad)  # the algorithm from the zip's data instead
    assert type(model).__name__ == "PPO" and vecnorm is not None


#: The swing-up learners: every algorithm with a config in configs/ ships one.
SWING_UP_ALGOS = ("ppo", "sac", "td3")
SWING_UP_ID = "pendubot_gym/PendubotSwingUp-v0"


@pytest.mark.parametrize("algo", SWING_UP_ALGOS)
def test_every_configured_algorithm_ships_a_swing_up_model_of_at_least_80_percent(algo):
    assert data.zoo_config(algo) is not None and data.zoo_config(algo).exists()
    folder = ROOT / "models" / f"{algo}_PendubotSwingUp-v0"
    record = json.loads((folder / "record.json").read_text())
    evaluation = json.loads((folder / "evaluation.json").read_text())
    assert record["algo"] == algo and record["env_id"] == SWING_UP_ID
    assert record["command"].startswith(f"python scripts/train.py --algo {algo} --env {SWING_UP_ID} ")
    assert model_algo(folder) == algo
    assert evaluation["env_id"] == SWING_UP_ID and evaluation["env_kwargs"] == {}
    assert evaluation["episodes"] == 100 and evaluation["seeds"] == [0, 99]
    assert evaluation["successes"] == round(100 * evaluation["success_rate"]) >= 80
    assert evaluation["command"].startswith(f"python scripts/evaluate.py models/{algo}_PendubotSwingUp-v0 ")


@pytest.mark.slow
@pytest.mark.parametrize("algo", SWING_UP_ALGOS)
def test_shipped_swing_up_models_reproduce_their_evaluation_on_the_first_seeds(algo):
    """Seeds 0-5 of evaluation.json, re-run: the same seeds succeed and fail (its ``failed_seeds``
    lists the first 20 failures, so they are complete up to the 20th)."""
    folder = ROOT / "models" / f"{algo}_PendubotSwingUp-v0"
    recorded = json.loads((folder / "evaluation.json").read_text())
    failed = recorded["failed_seeds"]
    known_up_to = failed[-1] if len(failed) == 20 else recorded["seeds"][1]
    seeds = [s for s in range(6) if s <= known_up_to]
    report = ev.evaluate(str(folder), SWING_UP_ID, episodes=len(seeds), seed=0)
    assert report["failed_seeds"] == [s for s in failed if s in seeds]
    assert report["successes"] == len(seeds) - len(report["failed_seeds"])


#: The learner trained on RealAIGym's C.1 plant (the comparison's dfki_c1 plant, configs/sac_dfki_c1.yml).
C1_FOLDER = ROOT / "models" / "sac_dfki_c1_PendubotSwingUp-v0"


def test_the_dfki_c1_model_records_its_plant_and_at_least_80_percent():
    from pendubot_gym.benchmarks.comparison import PLANTS
    from pendubot_gym.cli.args.compare import C1_MODELS, default_policies

    plant = PLANTS["dfki_c1"]
    record = json.loads((C1_FOLDER / "record.json").read_text())
    evaluation = json.loads((C1_FOLDER / "evaluation.json").read_text())
    assert record["algo"] == "sac" == model_algo(C1_FOLDER) and record["config_file"] == "configs/sac_dfki_c1.yml"
    assert record["command"].startswith(f"python scripts/train.py --algo sac --env {SWING_UP_ID} ")
    # evaluated on the plant exactly (its kwargs, 10 s, final-state rule)
    kwargs = evaluation["env_kwargs"]
    assert evaluation["env_id"] == plant.env_id == SWING_UP_ID
    assert {k: kwargs[k] for k in plant.env_kwargs} == json.loads(json.dumps(plant.env_kwargs))
    assert kwargs["max_episode_steps"] == round(plant.duration / plant.env_kwargs["control_dt"])
    assert evaluation["hold_s"] == plant.hold and evaluation["episodes"] == 100
    assert evaluation["successes"] == round(100 * evaluation["success_rate"]) >= 80
    assert C1_FOLDER.name in C1_MODELS
    assert f"models/{C1_FOLDER.name}" in default_policies("dfki_c1")
    assert not any(C1_FOLDER.name in spec for spec in default_policies("eom2015"))


@pytest.mark.slow
def test_the_dfki_c1_model_reproduces_its_evaluation_on_the_first_seeds():
    recorded = json.loads((C1_FOLDER / "evaluation.json").read_text())
    failed = recorded["failed_seeds"]
    seeds = [s for s in range(3) if len(failed) < 20 or s <= failed[-1]]
    report = ev.evaluate(str(C1_FOLDER), SWING_UP_ID, episodes=len(seeds), seed=0,
                                         env_kwargs=recorded["env_kwargs"], hold=recorded["hold_s"])
    assert report["failed_seeds"] == [s for s in failed if s in seeds]
    assert report["successes"] == len(seeds) - len(report["failed_seeds"])
    assert report["mean_return"] == pytest.approx(recorded["mean_return"], rel=1e-6)
