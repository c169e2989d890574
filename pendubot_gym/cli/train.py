"""``pendubot train``'s work: the training prepared and run (:mod:`pendubot_gym.training.train`), its
figures printed; :func:`parse_options`, a ``pendubot train`` command line as the training's
options (the sweep's cells). Its arguments and their checks: :mod:`pendubot_gym.cli.args.train`."""

from __future__ import annotations

import argparse
import json
from collections.abc import Sequence
from typing import Any

from pendubot_gym.cli import common as cli
from pendubot_gym.cli.args import train as command_args
from pendubot_gym.training import zoo
from pendubot_gym.training.train import TrainOptions, prepare, train

__all__ = ["main", "parse_options", "run"]


def _options(args: argparse.Namespace, command: Sequence[str] | None) -> TrainOptions:
    return TrainOptions(
        algo=args.algo, env=args.env, env_kwargs=args.env_kwargs, config=args.config,
        eval_env_kwargs=args.eval_env_kwargs, hyperparams=args.hyperparams, seed=args.seed, n_envs=args.n_envs,
        total_steps=args.total_steps, out=None if args.out is None else str(args.out), vec_env=args.vec_env,
        eval_freq=args.eval_freq, eval_episodes=args.eval_episodes, final_eval_episodes=args.final_eval_episodes,
        checkpoint_freq=args.checkpoint_freq, threads=args.threads, progress=not args.no_progress,
        verbose=args.verbose, command=None if command is None else tuple(command))


def parse_options(argv: Sequence[str], command: Sequence[str] | None = None, prog: str = "pendubot train"
                  ) -> TrainOptions:
    """The :class:`pendubot_gym.training.train.TrainOptions` of a ``pendubot train`` command line
    (a bad option raises :class:`pendubot_gym.cli.common.UsageError`, not ``SystemExit``);
    ``command``: the words recorded as the run's command."""
    parser = command_args.build_parser(prog)

    def refuse(message: str) -> None:
        raise cli.UsageError(cli.one_line(message))

    parser.error = refuse  # type: ignore[method-assign]
    return _options(parser.parse_args(list(argv)), command)


def run(args: argparse.Namespace, argv: list[str]) -> dict[str, Any]:
    """Train on checked ``args`` (:func:`pendubot_gym.cli.args.train.parse`); a config entry the
    training refuses (a hyperparameter of no algorithm, a bad schedule):
    :class:`pendubot_gym.cli.common.UsageError` before the first step. Returns the run's record."""
    with cli.user_errors(zoo.ConfigError):
        plan = prepare(_options(args, cli.command_line("train", argv)))
        record = train(plan)
    print(json.dumps({k: record[k] for k in ("wall_time_s", "steps_per_s")}
                     | {"final_evaluation": record.get("final_evaluation")}, indent=2))
    return record


def main(argv: list[str] | None = None) -> dict[str, Any]:
    """``pendubot train ARGV``: parse and check, then run."""
    argv = list(argv or [])
    return run(command_args.parse(argv), argv)
