r"""Train a Stable-Baselines3 learner on a pendubot id, with RL Zoo hyperparameter files.

  python scripts/train.py --algo ppo --env pendubot_gym/PendubotBalanceRandomized-v0 \
      --config configs/ppo.yml --seed 0 --out runs/ppo_PendubotBalanceRandomized-v0

The config is an RL Zoo YAML file (one top-level key per env id; the same file drives
python -m rl_zoo3.train -conf ...). Its entry for --env gives n_timesteps, policy, n_envs,
normalize, env_kwargs, policy_kwargs (a Python string as in the zoo), lin_<x> schedules,
noise_type / noise_std and the algorithm's own arguments. The command line overrides --n-envs and
--total-steps, merges --hyperparams over the entry and --env-kwargs over its env_kwargs.

The out folder receives: model.zip (final), best_model.zip (best periodic evaluation),
vecnormalize.pkl and best_vecnormalize.pkl (when normalising), checkpoints/, tb/ (TensorBoard),
evaluations.npz and record.json (exact command, versions, seed, hyperparameters, wall time, final
evaluation). The saved zips pickle only SB3, torch, numpy, Gymnasium and standard-library objects:
they load with the rl extra alone.

Vectorisation (--vec-env): auto uses the batched adapter pendubot_gym.envs.sb3 when it is installed,
else SB3's make_vec_env with a DummyVecEnv (subprocess envs only cost on a few cores).
"""

from __future__ import annotations

import argparse
import difflib
import functools
import importlib
import importlib.util
import json
import operator
import os
import platform
import shlex
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from pendubot_gym.cli import common as cli  # noqa: E402

ALGOS = ("ppo", "sac", "td3", "a2c", "ddpg", "tqc")
#: Keys of a zoo entry that are not arguments of the algorithm.
_ZOO_KEYS = ("n_timesteps", "n_envs", "normalize", "env_kwargs", "policy", "frame_stack", "env_wrapper",
             "vec_env_wrapper", "callback", "monitor_kwargs", "noise_type", "noise_std")


def algo_class(name: str):
    """The SB3 (or sb3_contrib) class of an algorithm name."""
    name = name.lower()
    if name == "tqc":
        from sb3_contrib import TQC

        return TQC
    import stable_baselines3 as sb3

    return getattr(sb3, name.upper())


def adapter_available() -> bool:
    """Whether the batched env's SB3 adapter (``pendubot_gym.envs.sb3``) is installed."""
    return importlib.util.find_spec("pendubot_gym.envs.sb3") is not None


def load_zoo_entry(path: str | Path | None, env_id: str) -> dict[str, Any]:
    """The entry of ``env_id`` in a zoo YAML file (``{}`` without a file)."""
    if path is None:
        return {}
    try:
        with open(path) as f:
            entries = yaml.safe_load(f) or {}
    except (OSError, yaml.YAMLError) as exc:
        raise cli.UsageError(f"--config {path}: {cli.one_line(exc)}") from exc
    if not isinstance(entries, dict):
        raise cli.UsageError(f"--config {path}: not a mapping of env ids to entries")
    if env_id not in entries:
        raise cli.UsageError(f"--config {path} has no entry for {env_id!r}; it has {', '.join(sorted(entries))}")
    entry = entries[env_id] or {}
    if not isinstance(entry, dict):
        raise cli.UsageError(f"--config {path}: the entry of {env_id!r} is not a mapping")
    return dict(entry)


def check_keys(entry: dict[str, Any], algo: str, source: str) -> None:
    """Every key of a zoo entry is a zoo setting or an argument of the algorithm, else a
    :class:`pendubot_gym.cli.common.UsageError` naming the key and ``source``."""
    import inspect

    known = set(_ZOO_KEYS) | set(inspect.signature(algo_class(algo).__init__).parameters) - {"self", "env"}
    for key in entry:
        if key not in known:
            close = difflib.get_close_matches(str(key), sorted(known), n=2)
            hint = f" (did you mean {' or '.join(close)}?)" if close else ""
            raise cli.UsageError(f"{source}: {key!r} is neither an RL Zoo setting nor an argument of "
                                 f"{algo.upper()}{hint}")


def linear_schedule(initial: float) -> Callable[[float], float]:
    """The RL Zoo's ``lin_<initial>``: ``progress_remaining * initial`` (1 -> 0 over the run), the
    same float for every progress value as ``rl_zoo3.utils.linear_schedule`` (tested). Built from
    the standard library (``functools.partial`` of ``operator.mul``) so that the saved model pickles
    no reference to rl_zoo3 or to this script and loads with SB3 alone; SB3's own
    ``LinearSchedule(initial, 0, 1)`` rounds differently (``initial + (1 - p) (0 - initial)``) and
    would change the training of the shipped models."""
    return functools.partial(operator.mul, float(initial))


def _schedule(value: Any) -> Any:
    if isinstance(value, str) and value.startswith("lin_"):
        return linear_schedule(float(value.split("_", 1)[1]))
    return value


def split_hyperparams(entry: dict[str, Any], n_actions: int = 1) -> tuple[dict[str, Any], dict[str, Any]]:
    """Zoo entry -> (settings for this script, keyword arguments of the algorithm)."""
    entry = dict(entry)
    for key in ("frame_stack", "env_wrapper", "vec_env_wrapper", "callback"):
        if entry.get(key):
            raise ValueError(f"zoo key {key!r} is not supported by scripts/train.py (use rl_zoo3.train)")
    settings: dict[str, Any] = {
        "n_timesteps": int(float(entry.get("n_timesteps", 100_000))),
        "n_envs": int(entry.get("n_envs", 1)),
        "policy": entry.get("policy", "MlpPolicy"),
        "env_kwargs": dict(entry.get("env_kwargs") or {}),
        "normalize": False,
        "normalize_kwargs": {},
    }
    norm = entry.get("normalize", False)
    if isinstance(norm, str):
        norm = eval(norm)  # noqa: S307  (the zoo's format: "dict(norm_obs=True, norm_reward=False)")
    if isinstance(norm, dict):
        settings["normalize"], settings["normalize_kwargs"] = True, dict(norm)
    else:
        settings["normalize"] = bool(norm)
    kwargs = {k: v for k, v in entry.items() if k not in _ZOO_KEYS}
    if "gamma" in kwargs and settings["normalize"]:
        settings["normalize_kwargs"]["gamma"] = kwargs["gamma"]
    if isinstance(kwargs.get("policy_kwargs"), str):
        import torch.nn as nn  # noqa: F401  (the zoo's strings name e.g. nn.Tanh)

        kwargs["policy_kwargs"] = eval(kwargs["policy_kwargs"])
    for key in ("learning_rate", "clip_range", "clip_range_vf"):
        if key in kwargs:
            kwargs[key] = _schedule(kwargs[key])
    if isinstance(kwargs.get("train_freq"), list):
        kwargs["train_freq"] = tuple(kwargs["train_freq"])
    if entry.get("noise_type"):
        from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise

        std = float(entry["noise_std"]) * np.ones(n_actions)
        cls = NormalActionNoise if "normal" in entry["noise_type"] else OrnsteinUhlenbeckActionNoise
        kwargs["action_noise"] = cls(mean=np.zeros(n_actions), sigma=std)
    return settings, kwargs


def make_env(env_id: str, n_envs: int, seed: int, env_kwargs: dict[str, Any], vec_env: str = "auto"):
    """An SB3 ``VecEnv`` of ``n_envs`` copies of ``env_id`` seeded ``seed, seed+1, ...``."""
    use_adapter = vec_env == "adapter" or (vec_env == "auto" and adapter_available())
    if use_adapter:
        sb3_adapter = importlib.import_module("pendubot_gym.envs.sb3")
        return sb3_adapter.make_sb3_vec_env(env_id, n_envs=n_envs, seed=seed, **env_kwargs), "adapter"
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv

    import pendubot_gym  # noqa: F401  (registers the ids)

    venv = make_vec_env(env_id, n_envs=n_envs, seed=seed, env_kwargs=env_kwargs, vec_env_cls=DummyVecEnv)
    return venv, "dummy"


def versions() -> dict[str, str]:
    out = {"python": platform.python_version(), "platform": platform.platform()}
    for name in ("pendubot_gym", "gymnasium", "numpy", "numba", "stable_baselines3", "sb3_contrib", "torch",
                 "rl_zoo3"):
        try:
            out[name] = importlib.import_module(name).__version__
        except Exception:  # noqa: BLE001  (an optional package)
            out[name] = "not installed"
    return out


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, bool | int | float | str) or value is None:
        return value
    if isinstance(value, np.generic):
        return value.item()
    return repr(value)


def build_parser() -> argparse.ArgumentParser:
    p = cli.ArgumentParser(prog="train.py", description=__doc__)
    p.add_argument("--algo", required=True, choices=ALGOS, help="the SB3 algorithm (tqc: sb3_contrib)")
    p.add_argument("--env", required=True, type=cli.env_id, help="registered id, e.g. pendubot_gym/PendubotBalance-v0")
    p.add_argument("--env-kwargs", type=cli.yaml_mapping, default=None,
                   help="YAML/JSON mapping merged over the config's env_kwargs (default: none)")
    p.add_argument("--config", default=None, help="RL Zoo YAML file (default: configs/<algo>.yml when it exists)")
    p.add_argument("--eval-env-kwargs", type=cli.yaml_mapping, default=None,
                   help="YAML/JSON mapping for the evaluation env (default: the training env's kwargs; "
                        "'{}' evaluates a model trained from random starts on the plain task)")
    p.add_argument("--hyperparams", type=cli.yaml_mapping, default=None,
                   help="YAML/JSON mapping merged over the config entry, e.g. '{gamma: 0.995, n_envs: 16}' "
                        "(default: none)")
    p.add_argument("--seed", type=cli.nonnegative_int, default=0, help="seed of the model and the envs")
    p.add_argument("--n-envs", type=cli.positive_int, default=None, help="parallel envs (default: the config's n_envs)")
    p.add_argument("--total-steps", type=cli.positive_int, default=None,
                   help="env steps to train (default: the config's n_timesteps)")
    p.add_argument("--out", default=None, help="output folder (default: runs/<algo>_<EnvName>_s<seed>)")
    p.add_argument("--vec-env", choices=("auto", "adapter", "dummy"), default="auto",
                   help="auto: the batched pendubot_gym.envs.sb3 adapter when installed, else DummyVecEnv")
    p.add_argument("--eval-freq", type=cli.nonnegative_int, default=20_000,
                   help="env steps between evaluations (0: none)")
    p.add_argument("--eval-episodes", type=cli.positive_int, default=10, help="episodes per periodic evaluation")
    p.add_argument("--final-eval-episodes", type=cli.nonnegative_int, default=20,
                   help="episodes of the final evaluation (0: none)")
    p.add_argument("--checkpoint-freq", type=cli.nonnegative_int, default=100_000,
                   help="env steps between checkpoints (0: none)")
    p.add_argument("--threads", type=cli.positive_int, default=1,
                   help="torch threads (1 leaves the other cores to the envs)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--verbose", type=int, choices=(0, 1, 2), default=0, help="SB3's verbosity")
    return p


def _prepare(args: argparse.Namespace) -> dict[str, Any]:
    """Every check before training, each a one-line :class:`pendubot_gym.cli.common.UsageError`: the
    packages, the config and hyperparameters, the env kwargs (the env is built once), the out
    folder. Returns the resolved settings."""
    cli.require("stable_baselines3", "to train")
    cli.require("torch", "to train")
    if args.algo == "tqc":
        cli.require("sb3_contrib", "for tqc")
    root = Path(__file__).resolve().parents[1]
    config = args.config
    if config is None and (root / "configs" / f"{args.algo}.yml").exists():
        config = str(root / "configs" / f"{args.algo}.yml")
    entry = load_zoo_entry(config, args.env) if config else {}
    check_keys(entry, args.algo, f"--config {config} ({args.env})")
    check_keys(args.hyperparams or {}, args.algo, "--hyperparams")
    entry.update(args.hyperparams or {})
    with cli.user_errors(ValueError, TypeError, SyntaxError, NameError, prefix="hyperparameters: "):
        settings, algo_kwargs = split_hyperparams(entry)
    env_kwargs = {**settings["env_kwargs"], **(args.env_kwargs or {})}
    eval_env_kwargs = env_kwargs if args.eval_env_kwargs is None else args.eval_env_kwargs
    cli.check_env(args.env, env_kwargs, "--env-kwargs" if args.env_kwargs else "env kwargs")
    if eval_env_kwargs is not env_kwargs:
        cli.check_env(args.env, eval_env_kwargs, "--eval-env-kwargs")
    n_envs = args.n_envs if args.n_envs is not None else settings["n_envs"]
    total = args.total_steps if args.total_steps is not None else settings["n_timesteps"]
    if n_envs < 1 or total < 1:
        raise cli.UsageError(f"the config gives n_envs {n_envs} and n_timesteps {total}; both must be >= 1 "
                             "(or give --n-envs / --total-steps)")
    name = args.env.split("/")[-1]
    out = cli.output_dir(args.out or f"runs/{args.algo}_{name}_s{args.seed}")
    return {"root": root, "config": config, "entry": entry, "settings": settings, "algo_kwargs": algo_kwargs,
            "env_kwargs": env_kwargs, "eval_env_kwargs": eval_env_kwargs, "name": name, "out": out,
            "n_envs": n_envs, "total": total}


def main(argv: list[str] | None = None) -> dict[str, Any]:
    argv = sys.argv[1:] if argv is None else list(argv)
    args = build_parser().parse_args(argv)
    prep = _prepare(args)
    import torch

    torch.set_num_threads(args.threads)
    import gymnasium as gym
    from stable_baselines3.common.callbacks import CheckpointCallback
    from stable_baselines3.common.vec_env import VecNormalize

    root, config, entry, settings = prep["root"], prep["config"], prep["entry"], prep["settings"]
    env_kwargs, eval_env_kwargs, name, out = prep["env_kwargs"], prep["eval_env_kwargs"], prep["name"], prep["out"]
    n_envs, total = prep["n_envs"], prep["total"]
    venv, vec_kind = make_env(args.env, n_envs, args.seed, env_kwargs, args.vec_env)
    # A separate evaluation env: other seeds, same normalisation settings, statistics frozen.
    if vec_kind == "adapter":
        # make_sb3_vec_env wraps in VecMonitor; mirror it so EvalCallback can sync VecNormalize.
        from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor

        eval_env = VecMonitor(DummyVecEnv([lambda: gym.make(args.env, **eval_env_kwargs)]))
        eval_env.seed(args.seed + 10_000)
    else:
        eval_env, _ = make_env(args.env, 1, args.seed + 10_000, eval_env_kwargs, "dummy")
    if settings["normalize"]:
        venv = VecNormalize(venv, **settings["normalize_kwargs"])
        eval_kwargs = {**settings["normalize_kwargs"], "norm_reward": False}
        eval_env = VecNormalize(eval_env, training=False, **eval_kwargs)

    cls = algo_class(args.algo)
    with cli.user_errors(ValueError, TypeError, AssertionError, prefix=f"{args.algo.upper()} hyperparameters: "):
        model = cls(settings["policy"], venv, seed=args.seed, verbose=args.verbose, device="cpu",
                    tensorboard_log=str(out / "tb"), **prep["algo_kwargs"])

    callbacks = []
    if args.checkpoint_freq > 0:
        callbacks.append(CheckpointCallback(max(args.checkpoint_freq // n_envs, 1), str(out / "checkpoints"),
                                            name_prefix="model", save_vecnormalize=settings["normalize"]))
    if args.eval_freq > 0:
        callbacks.append(_EvalWithStats(eval_env, best_model_save_path=str(out), log_path=str(out),
                                        eval_freq=max(args.eval_freq // n_envs, 1),
                                        n_eval_episodes=args.eval_episodes, deterministic=True, verbose=args.verbose))

    # The command as run, with the vectorisation it resolved to (auto depends on what is installed).
    resolved = argv if any(a.startswith("--vec-env") for a in argv) else [*argv, "--vec-env", vec_kind]
    command = " ".join(shlex.quote(a) for a in ["python", "scripts/train.py", *resolved])
    t0 = time.time()
    model.learn(total_timesteps=total, callback=callbacks, progress_bar=not args.no_progress,
                tb_log_name=f"{args.algo}_{name}")
    wall = time.time() - t0
    model.save(out / "model.zip")
    if settings["normalize"]:
        venv.save(str(out / "vecnormalize.pkl"))
    venv.close()
    eval_env.close()

    record: dict[str, Any] = {
        "command": command,
        "algo": args.algo,
        "env_id": args.env,
        "env_kwargs": env_kwargs,
        "eval_env_kwargs": eval_env_kwargs,
        "seed": args.seed,
        "n_envs": n_envs,
        "total_timesteps": total,
        "vec_env": vec_kind,
        "config_file": os.path.relpath(config, root) if config else None,
        "config_entry": entry,
        "normalize": settings["normalize"],
        "normalize_kwargs": settings["normalize_kwargs"],
        "versions": versions(),
        "torch_threads": args.threads,
        "wall_time_s": round(wall, 1),
        "steps_per_s": round(total / wall, 1),
    }
    if args.final_eval_episodes > 0:
        record["final_evaluation"] = _final_evaluation(out, args.env, eval_env_kwargs, args.final_eval_episodes)
    (out / "record.json").write_text(json.dumps(_jsonable(record), indent=2) + "\n")
    print(json.dumps(_jsonable({k: record[k] for k in ("wall_time_s", "steps_per_s")}
                               | {"final_evaluation": record.get("final_evaluation")}), indent=2))
    return record


def _final_evaluation(out: Path, env_id: str, env_kwargs: dict[str, Any], episodes: int) -> dict[str, Any]:
    """Success rate, return and swing-up time of the final model by scripts/evaluate.py's code."""
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    evaluate = importlib.import_module("evaluate")
    return evaluate.evaluate(str(out), env_id, episodes=episodes, seed=1_000_000, env_kwargs=env_kwargs)


try:
    from stable_baselines3.common.callbacks import EvalCallback as _EvalCallback
except ImportError:  # pragma: no cover
    _EvalCallback = object  # type: ignore[assignment,misc]


class _EvalWithStats(_EvalCallback):  # type: ignore[misc,valid-type]
    """``EvalCallback`` that syncs the training ``VecNormalize`` statistics and saves them with the best model."""

    def _on_step(self) -> bool:
        best_before = self.best_mean_reward
        cont = super()._on_step()
        if self.best_mean_reward != best_before and self.best_model_save_path is not None:
            from stable_baselines3.common.vec_env import VecNormalize

            train_env = self.model.get_vec_normalize_env()
            if isinstance(train_env, VecNormalize):
                train_env.save(os.path.join(self.best_model_save_path, "best_vecnormalize.pkl"))
        return cont


if __name__ == "__main__":
    sys.exit(cli.run(main, prog="train.py"))
