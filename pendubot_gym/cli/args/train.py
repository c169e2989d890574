r"""Train a Stable-Baselines3 learner on a pendubot id, with RL Zoo hyperparameter files.

  pendubot train --algo ppo --env pendubot_gym/PendubotBalanceRandomized-v0 --seed 0 \
      --out runs/ppo_PendubotBalanceRandomized-v0

The config is an RL Zoo YAML file (one top-level key per env id; the same file drives
python -m rl_zoo3.train -conf ...): a path, or the name of a shipped one (ppo, sac, td3; the
default is the shipped file of --algo). Its entry for --env gives n_timesteps, policy, n_envs,
normalize, env_kwargs, policy_kwargs (a Python string as in the zoo), lin_<x> schedules,
noise_type / noise_std and the algorithm's own arguments. The command line overrides --n-envs and
--total-steps, merges --hyperparams over the entry and --env-kwargs over its env_kwargs.

The out folder receives: model.zip (final), best_model.zip (best periodic evaluation),
vecnormalize.pkl and best_vecnormalize.pkl (when normalising), checkpoints/, tb/ (TensorBoard),
evaluations.npz and record.json (exact command, versions, seed, hyperparameters, wall time, final
evaluation). The saved zips pickle only SB3, torch, numpy, Gymnasium and standard-library objects:
they load with the rl extra alone.

Vectorisation (--vec-env): auto and adapter use the batched adapter pendubot_gym.envs.sb3, dummy
SB3's make_vec_env with a DummyVecEnv (subprocess envs only cost on a few cores).
"""

from __future__ import annotations

import argparse

from pendubot_gym.cli import common as cli
from pendubot_gym.training import zoo

__all__ = ["build_parser", "parse"]


def build_parser(prog: str = "pendubot train") -> argparse.ArgumentParser:
    p = cli.ArgumentParser(prog=prog, description=__doc__)
    p.add_argument("--algo", required=True, choices=zoo.ALGOS, help="the SB3 algorithm (tqc: sb3_contrib)")
    p.add_argument("--env", required=True, type=cli.env_id, help="registered id, e.g. pendubot_gym/PendubotBalance-v0")
    p.add_argument("--env-kwargs", type=cli.yaml_mapping, default=None,
                   help="YAML/JSON mapping merged over the config's env_kwargs (default: none)")
    p.add_argument("--config", default=None,
                   help="RL Zoo YAML file, or a shipped one's name: ppo, sac, td3 "
                        "(default: the shipped file of --algo)")
    p.add_argument("--eval-env-kwargs", type=cli.yaml_mapping, default=None,
                   help="YAML/JSON mapping for the evaluation env (default: the training env's kwargs; "
                        "'{}' evaluates a model trained from random starts on the plain task)")
    p.add_argument("--hyperparams", type=cli.yaml_mapping, default=None,
                   help="YAML/JSON mapping merged over the config entry, e.g. '{gamma: 0.995, n_envs: 16}' "
                        "(default: none)")
    cli.add_seed(p, help="seed of the model and the envs")
    p.add_argument("--n-envs", type=cli.positive_int, default=None, help="parallel envs (default: the config's n_envs)")
    p.add_argument("--total-steps", type=cli.positive_int, default=None,
                   help="env steps to train (default: the config's n_timesteps)")
    cli.add_out(p, None, help="output folder (default: runs/<algo>_<EnvName>_s<seed>)")
    p.add_argument("--vec-env", choices=("auto", "adapter", "dummy"), default="auto",
                   help="auto, adapter: the batched pendubot_gym.envs.sb3 adapter; dummy: SB3's DummyVecEnv")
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


def parse(argv: list[str]) -> argparse.Namespace:
    """The arguments, checked before the training modules load (milliseconds, then the env built
    once): SB3 and torch installed, the out folder, the config file and its entry for ``--env``,
    the hyperparameters' types and ranges, the env kwargs."""
    args = build_parser().parse_args(argv)
    cli.available("stable_baselines3", "to train")
    cli.available("torch", "to train")
    if args.algo == "tqc":
        cli.available("sb3_contrib", "for tqc")
    name = args.env.split("/")[-1]
    cli.output_dir(args.out or f"runs/{args.algo}_{name}_s{args.seed}")
    with cli.user_errors(zoo.ConfigError):
        config = zoo.resolve_config(args.config, args.algo)
        entry = zoo.load_zoo_entry(config, args.env) if config else {}
        zoo.check_values(entry, f"--config {config} ({args.env})", args.algo)
        zoo.check_values(args.hyperparams or {}, "--hyperparams", args.algo)
    entry = {**entry, **(args.hyperparams or {})}
    env_kwargs = {**dict(entry.get("env_kwargs") or {}), **(args.env_kwargs or {})}
    cli.check_env(args.env, env_kwargs, "--env-kwargs" if args.env_kwargs else "env kwargs")
    return args
