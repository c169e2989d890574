"""Train a PPO residual on top of a RealAIGym controller and evaluate it by the exact protocol.

    pendubot realaigym-residual --out models/realaigym_residual_ppo

PPO (Stable-Baselines3) learns a torque residual of at most --scale N m, held for --hold control
steps, added to the base controller's torque (pendubot_gym.policies.residual). It trains in
pendubot_gym.training.residual.ResidualVecEnv: RealAIGym's simulator step on --n-envs runs at
once, each run drawn at random from the robustness benchmark's ranges (model parameters, velocity
and torque noise, torque response, delay, perturbations; continuous levels, seeded by --seed),
rewarded for staying on the base's trajectory and then upright, with the torque and the
residual's own size as costs. The result is evaluated by the simulation leaderboard v2 and the
robustness leaderboard v2 (--eval-seeds) and saved to --out: residual.zip, vecnormalize.pkl,
controller.yaml, record.json (this command, versions, wall time, the training curve) and
evaluation.json. The training is pendubot_gym.training.residual_ppo.
"""

from __future__ import annotations

import argparse

from pendubot_gym.cli import common as cli
from pendubot_gym.policies.search import CONTROLLER_FILE, find_folder

__all__ = ["build_parser", "parse"]


def build_parser() -> argparse.ArgumentParser:
    ap = cli.ArgumentParser(prog="pendubot realaigym-residual", description=__doc__)
    cli.add_out(ap, None, required=True)
    ap.add_argument("--base", default="models/realaigym_trajopt_tvlqr",
                    help="folder of the base controller (its controller.yaml, a trajectory_tvlqr controller)")
    ap.add_argument("--timesteps", type=cli.positive_int, default=2_000_000, help="PPO steps (of --hold control steps)")
    ap.add_argument("--n-envs", type=cli.positive_int, default=32, help="runs simulated at once")
    ap.add_argument("--hold", type=cli.positive_int, default=5, help="control steps (2 ms) per residual")
    ap.add_argument("--scale", type=cli.positive_float, default=2.0, help="largest residual torque (N m)")
    ap.add_argument("--smooth", type=cli.float_above(0.0, inclusive=True), default=0.02,
                    help="time constant (s) of the first-order filter the applied residual follows (0: none)")
    cli.add_seed(ap, help="seed of the runs drawn and of PPO")
    ap.add_argument("--n-steps", type=cli.positive_int, default=256, help="PPO rollout length per env")
    ap.add_argument("--batch-size", type=cli.positive_int, default=2048, help="PPO minibatch size")
    ap.add_argument("--epochs", type=cli.positive_int, default=5, help="PPO epochs per rollout")
    ap.add_argument("--lr", type=cli.positive_float, default=3e-4, help="learning rate")
    ap.add_argument("--gamma", type=cli.float_above(0.0), default=0.99, help="discount per PPO step")
    ap.add_argument("--log-std-init", type=cli.finite_float, default=-1.5,
                    help="initial log standard deviation of the residual (units of --scale)")
    ap.add_argument("--net", type=cli.positive_int, nargs="+", default=[64, 64], help="hidden layer sizes")
    ap.add_argument("--reward-weights", type=cli.yaml_mapping, default=None,
                    help="RewardWeights fields to change, e.g. '{res: 0.1}' (default: the class's)")
    ap.add_argument("--eval-seeds", type=cli.nonnegative_int, nargs="*", default=[0, 1, 2, 3],
                    help="robustness benchmark seeds of the final evaluation")
    ap.add_argument("--threads", type=cli.positive_int, default=1, help="torch threads")
    cli.add_models(ap)
    return ap


def parse(argv: list[str]) -> argparse.Namespace:
    """The arguments, checked before the training: the discount, the minibatch against a rollout,
    SB3 installed, ``--models``, the base's controller folder found (``base_folder``)."""
    args = build_parser().parse_args(argv)
    if args.gamma > 1.0:
        raise cli.UsageError(f"--gamma must be <= 1, got {args.gamma:g}")
    if args.batch_size > args.n_steps * args.n_envs:
        raise cli.UsageError(f"--batch-size {args.batch_size} exceeds a rollout ({args.n_steps} x {args.n_envs})")
    cli.available("stable_baselines3", "to train")
    cli.use_models(args)
    with cli.user_errors(FileNotFoundError, prefix=f"--base {args.base}: "):
        args.base_folder = find_folder(args.base, (CONTROLLER_FILE,), "the controller folder")
    return args
