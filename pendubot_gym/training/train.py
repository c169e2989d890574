"""One Stable-Baselines3 training run on a pendubot id from an RL Zoo entry, and its record
(``pendubot train``; the sweep's cells train through :func:`train`).

:func:`prepare` checks everything a run needs before any work (the zoo entry and the
hyperparameters merged over it, the env kwargs: each env is built once) and returns a
:class:`TrainPlan`; :func:`train` runs it. The out folder receives: ``model.zip`` (final),
``best_model.zip`` (best periodic evaluation), ``vecnormalize.pkl`` and ``best_vecnormalize.pkl``
(when normalising), ``checkpoints/``, ``tb/`` (TensorBoard), ``evaluations.npz`` and
``record.json`` (exact command, versions, seed, hyperparameters, wall time, final evaluation by
:func:`pendubot_gym.benchmarks.evaluation.evaluate`). The saved zips pickle only SB3, torch,
numpy, Gymnasium and standard-library objects: they load with the rl extra alone.

Vectorisation (``vec_env``): ``auto`` uses the batched adapter :mod:`pendubot_gym.envs.sb3`,
``dummy`` SB3's ``make_vec_env`` with a ``DummyVecEnv`` (subprocess envs only cost on a few cores).
"""

from __future__ import annotations

import importlib
import json
import os
import platform
import shlex
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from pendubot_gym import data
from pendubot_gym.benchmarks.evaluation import evaluate
from pendubot_gym.envs.sb3 import make_sb3_vec_env
from pendubot_gym.training.zoo import (
    ConfigError,
    algo_class,
    check_keys,
    check_values,
    load_zoo_entry,
    resolve_config,
    split_hyperparams,
)

__all__ = ["TrainOptions", "TrainPlan", "prepare", "build_model", "train", "make_env", "versions", "FINAL_EVAL_SEED"]

#: First seed of the final evaluation (away from the training's and the periodic evaluation's seeds).
FINAL_EVAL_SEED = 1_000_000
#: Seed offset of the periodic evaluation env.
EVAL_SEED_OFFSET = 10_000


@dataclass(frozen=True)
class TrainOptions:
    """What to train: the fields of ``pendubot train``'s options (see its ``--help``); ``None``
    takes the config's value (``config``: the shipped file of ``algo``; ``out``:
    ``runs/<algo>_<EnvName>_s<seed>``; ``eval_env_kwargs``: the training env's kwargs).
    ``command``: the command line that asked for this run, for the record (``None``: not recorded)."""

    algo: str
    env: str
    env_kwargs: dict[str, Any] | None = None
    config: str | None = None
    eval_env_kwargs: dict[str, Any] | None = None
    hyperparams: dict[str, Any] | None = None
    seed: int = 0
    n_envs: int | None = None
    total_steps: int | None = None
    out: str | None = None
    vec_env: str = "auto"
    eval_freq: int = 20_000
    eval_episodes: int = 10
    final_eval_episodes: int = 20
    checkpoint_freq: int = 100_000
    threads: int = 1
    progress: bool = True
    verbose: int = 0
    command: tuple[str, ...] | None = field(default=None, compare=False)


@dataclass(frozen=True)
class TrainPlan:
    """A checked run: the zoo file read (``None``: none), its entry with the overrides merged, the
    split settings and algorithm kwargs, the env kwargs of training and evaluation, the out folder
    (not created yet), the number of envs and the env steps to train."""

    options: TrainOptions
    config: Path | None
    entry: dict[str, Any]
    settings: dict[str, Any]
    algo_kwargs: dict[str, Any]
    env_kwargs: dict[str, Any]
    eval_env_kwargs: dict[str, Any]
    out: Path
    n_envs: int
    total: int

    @property
    def name(self) -> str:
        """The env id's name (``PendubotSwingUp-v0``)."""
        return self.options.env.split("/")[-1]


def _check_env(env_id: str, env_kwargs: dict[str, Any], label: str) -> None:
    """Build and reset ``env_id`` once: the env's ``ValueError`` / ``TypeError`` naming a bad
    argument becomes a :class:`ConfigError` prefixed by ``label``."""
    try:
        env = gym.make(env_id, **env_kwargs)
        try:
            env.reset(seed=0)
        finally:
            env.close()
    except (ValueError, TypeError) as exc:
        raise ConfigError(f"{label}: {' '.join(str(exc).split())}") from exc


def prepare(options: TrainOptions) -> TrainPlan:
    """Every check before training, each a one-line :class:`ConfigError`: the config and
    hyperparameters, the env kwargs (each env is built once), ``n_envs`` and the steps. The
    packages (SB3, torch) are the caller's to check: this imports SB3."""
    config = resolve_config(options.config, options.algo)
    file_entry = load_zoo_entry(config, options.env) if config else {}
    entry = {**file_entry, **(options.hyperparams or {})}
    # the env first: it needs no SB3 (the keys' check imports it)
    env_kwargs = {**dict(entry.get("env_kwargs") or {}), **(options.env_kwargs or {})}
    eval_env_kwargs = env_kwargs if options.eval_env_kwargs is None else options.eval_env_kwargs
    _check_env(options.env, env_kwargs, "--env-kwargs" if options.env_kwargs else "env kwargs")
    if eval_env_kwargs is not env_kwargs:
        _check_env(options.env, eval_env_kwargs, "--eval-env-kwargs")
    check_keys(file_entry, options.algo, f"--config {config} ({options.env})")
    check_keys(options.hyperparams or {}, options.algo, "--hyperparams")
    check_values(file_entry, f"--config {config} ({options.env})", options.algo)
    check_values(options.hyperparams or {}, "--hyperparams", options.algo)
    try:
        settings, algo_kwargs = split_hyperparams(entry)
    except (ValueError, TypeError, SyntaxError, NameError) as exc:
        raise ConfigError(f"hyperparameters: {' '.join(str(exc).split())}") from exc
    n_envs = options.n_envs if options.n_envs is not None else settings["n_envs"]
    total = options.total_steps if options.total_steps is not None else settings["n_timesteps"]
    if n_envs < 1 or total < 1:
        raise ConfigError(f"the config gives n_envs {n_envs} and n_timesteps {total}; both must be >= 1 "
                          "(or give --n-envs / --total-steps)")
    name = options.env.split("/")[-1]
    out = Path(options.out or f"runs/{options.algo}_{name}_s{options.seed}")
    return TrainPlan(options, config, entry, settings, algo_kwargs, env_kwargs, eval_env_kwargs, out, n_envs, total)


def make_env(env_id: str, n_envs: int, seed: int, env_kwargs: dict[str, Any], vec_env: str = "auto"
             ) -> tuple[Any, str]:
    """An SB3 ``VecEnv`` of ``n_envs`` copies of ``env_id`` seeded ``seed, seed+1, ...`` and the
    kind it is (``adapter``: the batched env through :mod:`pendubot_gym.envs.sb3`; ``dummy``)."""
    if vec_env in ("auto", "adapter"):
        return make_sb3_vec_env(env_id, n_envs=n_envs, seed=seed, **env_kwargs), "adapter"
    # optional dependency (the rl extra)
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv

    venv = make_vec_env(env_id, n_envs=n_envs, seed=seed, env_kwargs=env_kwargs, vec_env_cls=DummyVecEnv)
    return venv, "dummy"


def versions() -> dict[str, str]:
    """Python, the platform and the version of each package a run depends on."""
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


def _config_name(config: Path | None) -> str | None:
    """The config as the record names it: a shipped file relative to the installed packages'
    folder (``pendubot_gym/data/zoo/ppo.yml``), any other relative to the working folder."""
    if config is None:
        return None
    root = Path(data.__file__).resolve().parents[2]
    resolved = Path(config).resolve()
    if resolved.is_relative_to(Path(data.__file__).resolve().parent):
        return resolved.relative_to(root).as_posix()
    return os.path.relpath(config)


def _eval_callback(eval_env: Any, **kwargs: Any) -> Any:
    """SB3's ``EvalCallback`` that also saves the training ``VecNormalize`` statistics with each
    new best model (``best_vecnormalize.pkl``)."""
    # optional dependency (the rl extra)
    from stable_baselines3.common.callbacks import EvalCallback
    from stable_baselines3.common.vec_env import VecNormalize

    class EvalWithStats(EvalCallback):
        def _on_step(self) -> bool:
            best_before = self.best_mean_reward
            cont = super()._on_step()
            if self.best_mean_reward != best_before and self.best_model_save_path is not None:
                train_env = self.model.get_vec_normalize_env()
                if isinstance(train_env, VecNormalize):
                    train_env.save(os.path.join(self.best_model_save_path, "best_vecnormalize.pkl"))
            return cont

    return EvalWithStats(eval_env, **kwargs)


def _command(command: Sequence[str] | None, vec_kind: str) -> str | None:
    """The command as run, with the vectorisation it resolved to (auto depends on what is installed)."""
    if command is None:
        return None
    argv = list(command)
    if not any(a.startswith("--vec-env") for a in argv):
        argv += ["--vec-env", vec_kind]
    return " ".join(shlex.quote(a) for a in argv)


def build_model(plan: TrainPlan, wrap_env: Callable[[Any], Any] | None = None, tensorboard: str | None = None
                ) -> tuple[Any, Any, Any, str]:
    """The algorithm of ``plan`` on its training env: ``(model, train_env, eval_env, vec_kind)``.

    ``train_env`` is the ``VecEnv`` the model steps (under ``VecNormalize`` when the config
    normalises); ``wrap_env`` wraps the raw vectorised env first (below the normalisation: a
    timer sees the env's own steps only). ``eval_env`` is a separate one-env ``VecEnv`` of the
    evaluation kwargs on other seeds, with frozen normalisation statistics (SB3's
    ``EvalCallback`` syncs them). ``tensorboard``: a log folder, ``None`` for none. Sets torch's
    threads to ``plan.options.threads``."""
    opts = plan.options
    # optional dependencies (the rl extra)
    import torch
    from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor, VecNormalize

    torch.set_num_threads(opts.threads)
    settings, n_envs = plan.settings, plan.n_envs
    venv, vec_kind = make_env(opts.env, n_envs, opts.seed, plan.env_kwargs, opts.vec_env)
    if wrap_env is not None:
        venv = wrap_env(venv)
    # A separate evaluation env: other seeds, same normalisation settings, statistics frozen.
    if vec_kind == "adapter":
        # make_sb3_vec_env wraps in VecMonitor; mirror it so EvalCallback can sync VecNormalize.
        eval_env = VecMonitor(DummyVecEnv([lambda: gym.make(opts.env, **plan.eval_env_kwargs)]))
        eval_env.seed(opts.seed + EVAL_SEED_OFFSET)
    else:
        eval_env, _ = make_env(opts.env, 1, opts.seed + EVAL_SEED_OFFSET, plan.eval_env_kwargs, "dummy")
    if settings["normalize"]:
        venv = VecNormalize(venv, **settings["normalize_kwargs"])
        eval_kwargs = {**settings["normalize_kwargs"], "norm_reward": False}
        eval_env = VecNormalize(eval_env, training=False, **eval_kwargs)

    cls = algo_class(opts.algo)
    try:
        model = cls(settings["policy"], venv, seed=opts.seed, verbose=opts.verbose, device="cpu",
                    tensorboard_log=tensorboard, **plan.algo_kwargs)
    except (ValueError, TypeError, AssertionError) as exc:
        raise ConfigError(f"{opts.algo.upper()} hyperparameters: {' '.join(str(exc).split())}") from exc
    return model, venv, eval_env, vec_kind


def train(plan: TrainPlan | TrainOptions) -> dict[str, Any]:
    """Run a training (a :class:`TrainOptions` is prepared first) and write its files; the record
    (``record.json``'s content)."""
    plan = prepare(plan) if isinstance(plan, TrainOptions) else plan
    opts = plan.options
    # optional dependency (the rl extra)
    from stable_baselines3.common.callbacks import CheckpointCallback

    out = plan.out
    out.mkdir(parents=True, exist_ok=True)
    settings, n_envs, total = plan.settings, plan.n_envs, plan.total
    model, venv, eval_env, vec_kind = build_model(plan, tensorboard=str(out / "tb"))

    callbacks = []
    if opts.checkpoint_freq > 0:
        callbacks.append(CheckpointCallback(max(opts.checkpoint_freq // n_envs, 1), str(out / "checkpoints"),
                                            name_prefix="model", save_vecnormalize=settings["normalize"]))
    if opts.eval_freq > 0:
        callbacks.append(_eval_callback(eval_env, best_model_save_path=str(out), log_path=str(out),
                                        eval_freq=max(opts.eval_freq // n_envs, 1),
                                        n_eval_episodes=opts.eval_episodes, deterministic=True,
                                        verbose=opts.verbose))

    t0 = time.time()
    model.learn(total_timesteps=total, callback=callbacks, progress_bar=opts.progress,
                tb_log_name=f"{opts.algo}_{plan.name}")
    wall = time.time() - t0
    model.save(out / "model.zip")
    if settings["normalize"]:
        venv.save(str(out / "vecnormalize.pkl"))
    venv.close()
    eval_env.close()

    record: dict[str, Any] = {
        "command": _command(opts.command, vec_kind),
        "algo": opts.algo,
        "env_id": opts.env,
        "env_kwargs": plan.env_kwargs,
        "eval_env_kwargs": plan.eval_env_kwargs,
        "seed": opts.seed,
        "n_envs": n_envs,
        "total_timesteps": total,
        "vec_env": vec_kind,
        "config_file": _config_name(plan.config),
        "config_entry": plan.entry,
        "normalize": settings["normalize"],
        "normalize_kwargs": settings["normalize_kwargs"],
        "versions": versions(),
        "torch_threads": opts.threads,
        "wall_time_s": round(wall, 1),
        "steps_per_s": round(total / wall, 1),
    }
    if opts.final_eval_episodes > 0:
        record["final_evaluation"] = evaluate(str(out), opts.env, episodes=opts.final_eval_episodes,
                                              seed=FINAL_EVAL_SEED, env_kwargs=plan.eval_env_kwargs)
    record = _jsonable(record)
    (out / "record.json").write_text(json.dumps(record, indent=2) + "\n")
    return record
