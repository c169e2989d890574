"""``pendubot evaluate``'s work: the policy loaded on the env, its episodes run in lockstep
(:func:`pendubot_gym.benchmarks.evaluation.evaluate`), the report printed and written. Its
arguments and their checks: :mod:`pendubot_gym.cli.args.evaluate`."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import gymnasium as gym

from pendubot_gym.benchmarks.evaluation import evaluate
from pendubot_gym.cli import common as cli
from pendubot_gym.cli.args import evaluate as command_args
from pendubot_gym.policies.spec import load_policy

__all__ = ["main", "run"]


def run(args: argparse.Namespace, argv: list[str]) -> dict[str, Any]:
    """Evaluate on checked ``args`` (:func:`pendubot_gym.cli.args.evaluate.parse`); ``argv``: the
    words given, for the report's command. The policy loads once before the episodes (a bad model
    file or ``--hold`` longer than an episode: :class:`pendubot_gym.cli.common.UsageError`)."""
    env = gym.make(args.env, **args.env_kwargs)
    steps = env.spec.max_episode_steps
    dt = float(env.unwrapped.config.control_dt)
    try:
        with cli.user_errors(FileNotFoundError, ValueError, prefix=f"policy {args.policy!r}: "):
            policy = load_policy(args.policy, env)
    finally:
        env.close()
    if steps is not None and args.hold > steps * dt:
        raise cli.UsageError(f"--hold {args.hold:g} s is longer than the {steps * dt:g} s episodes of {args.env}")
    cli.one_torch_thread()
    report = evaluate(policy, args.env, args.episodes, args.seed, args.env_kwargs, args.hold, args.video,
                      args.video_episodes, name=args.policy)
    report["command"] = " ".join(cli.command_line("evaluate", argv))
    text = json.dumps(report, indent=2)
    print(text)
    if args.json:
        Path(args.json).write_text(text + "\n")
    return report


def main(argv: list[str]) -> dict[str, Any]:
    """``pendubot evaluate ARGV``: parse and check, then run."""
    return run(command_args.parse(argv), argv)
