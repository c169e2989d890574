"""``pendubot realaigym-residual``'s work: the base controller loaded, the residual trained and
evaluated (:mod:`pendubot_gym.training.residual_ppo`), the controller folder written with its
record. Its arguments and their checks: :mod:`pendubot_gym.cli.args.realaigym_residual`."""

from __future__ import annotations

import argparse
import json
import platform
from typing import Any

import numpy as np

from agents.trajectory import TrajectoryPolicy
from pendubot_gym.benchmarks.realaigym import protocol as rp
from pendubot_gym.cli import common as cli
from pendubot_gym.cli.args import realaigym_residual as command_args
from pendubot_gym.training import residual as rt
from pendubot_gym.training.residual_ppo import ResidualSettings, train_residual

__all__ = ["main", "run"]


def run(args: argparse.Namespace, argv: list[str]) -> dict[str, Any]:
    """Train and ship on checked ``args`` (:func:`pendubot_gym.cli.args.realaigym_residual.parse`);
    a base that is not a trajectory_tvlqr controller or unknown reward weights:
    :class:`pendubot_gym.cli.common.UsageError` before the training."""
    with cli.user_errors(FileNotFoundError, ValueError, KeyError, prefix=f"--base {args.base}: "):
        base = rp.make_policy(str(args.base_folder))
        primary = getattr(base, "primary", base)
        if not isinstance(primary, TrajectoryPolicy):
            raise ValueError("not a trajectory_tvlqr controller")
    with cli.user_errors(TypeError, ValueError, prefix="--reward-weights: "):
        weights = rt.RewardWeights(**(args.reward_weights or {}))
    out = cli.output_dir(args.out)
    settings = ResidualSettings(
        base=args.base, timesteps=args.timesteps, n_envs=args.n_envs, hold=args.hold, scale=args.scale,
        smooth=args.smooth, seed=args.seed, n_steps=args.n_steps, batch_size=args.batch_size, epochs=args.epochs,
        lr=args.lr, gamma=args.gamma, log_std_init=args.log_std_init, net=tuple(args.net), weights=weights,
        eval_seeds=tuple(args.eval_seeds), threads=args.threads)
    result = train_residual(settings, base, primary, out, log=lambda m: print(m, flush=True))
    evaluation = result["evaluation"]
    import stable_baselines3  # optional dependency (the rl extra), for its version
    import torch  # optional dependency (the rl extra), for its version

    given = {k: v for k, v in vars(args).items() if k != "base_folder"}  # as given, not the folder found
    arguments = {**given, "out": str(args.out), "models": None if args.models is None else str(args.models)}
    record = {"command": cli.quoted(cli.command_line("realaigym-residual", argv)),
              "algo": "ppo", "arguments": arguments, "reward_weights": weights.__dict__,
              "train_wall_time_s": result["train_wall_time_s"], "curve": result["curve"], "versions": {
                  "python": platform.python_version(), "numpy": np.__version__, "torch": torch.__version__,
                  "stable_baselines3": stable_baselines3.__version__, "platform": platform.platform()}}
    (out / "record.json").write_text(json.dumps(record, indent=2, default=str) + "\n")
    (out / "evaluation.json").write_text(json.dumps(evaluation, indent=2) + "\n")
    print(f"simulation v2 {evaluation['simulation_v2']['score_v2']:.4f}; trained in "
          f"{result['train_wall_time_s']:.0f} s; saved to {out}")
    return evaluation


def main(argv: list[str]) -> dict[str, Any]:
    """``pendubot realaigym-residual ARGV``: parse and check, then run."""
    return run(command_args.parse(argv), argv)
