"""``pendubot rollout``'s work: one traced episode of the policy, what happened printed, the
picture saved. Its arguments and their checks: :mod:`pendubot_gym.cli.args.rollout`."""

from __future__ import annotations

import argparse
from pathlib import Path

import gymnasium as gym
import numpy as np

from pendubot_gym.cli import common as cli
from pendubot_gym.cli.args import rollout as command_args
from pendubot_gym.policies.spec import load_policy
from pendubot_gym.reporting.rollout import save_rollout_figure
from pendubot_gym.rollout.episode import trace_episode
from pendubot_gym.rollout.metrics import time_to_stay

__all__ = ["main", "run"]


def run(args: argparse.Namespace, argv: list[str]) -> int:
    """The rollout of checked ``args`` (:func:`pendubot_gym.cli.args.rollout.parse`); a model file
    that does not load: :class:`pendubot_gym.cli.common.UsageError`."""
    env = gym.make(args.env, render_mode="rgb_array")
    try:
        with cli.user_errors(FileNotFoundError, ValueError, prefix=f"--policy {args.policy!r}: "):
            policy = load_policy(args.policy, env)
        trace = trace_episode(env, policy, args.seed, args.seconds, args.frames)
    finally:
        env.close()
    times, states, height = trace.times, trace.states, trace.height
    print(f"env: {args.env} (seed {args.seed}), policy {args.policy}: {len(times)} steps of {trace.dt * 1e3:g} ms, "
          f"ended by {trace.end}")
    print(f"return {trace.total_reward:.2f}; highest normalised height {height.max():+.3f} (1 = upright) "
          f"at t = {times[int(height.argmax())]:.2f} s")
    stay = time_to_stay(times, trace.upright)
    print("in the upright region (paper's switching region) for good from t = "
          f"{stay:.2f} s" if np.isfinite(stay) else "not upright at the end")
    print(f"max |dqa| {np.abs(states[:, 2]).max():.1f} rad/s, max |dqu| {np.abs(states[:, 3]).max():.1f} rad/s, "
          f"max |torque| {np.abs(trace.torques).max():.2f} N m")
    out = save_rollout_figure(trace, f"{args.env}: {args.policy}", Path(args.out))
    print(f"saved {out}")
    return 0


def main(argv: list[str]) -> int:
    """``pendubot rollout ARGV``: parse and check, then run."""
    return run(command_args.parse(argv), argv)
