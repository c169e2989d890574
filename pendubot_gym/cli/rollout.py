"""A short rollout of a pendubot env: prints what happened and saves a picture of it.

  pendubot rollout --env pendubot_gym/PendubotSwingUpRandomized-v0 --policy reference --out rollout.png

--policy is anything pendubot_gym.policies.spec.load_policy takes: reference (the paper's controller, the
default), reference:lqr, a model folder such as models/ppo_PendubotSwingUp-v0, or hybrid:<folder>.
The picture holds a strip of rendered frames above the angles and torque over time (needs the
render extra: matplotlib and pygame).
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from pendubot_gym.cli import common as cli

__all__ = ["build_parser", "main"]


def build_parser() -> argparse.ArgumentParser:
    parser = cli.ArgumentParser(prog="pendubot rollout", description=__doc__)
    parser.add_argument("--env", type=cli.env_id, default="pendubot_gym/PendubotSwingUpRandomized-v0",
                        help="registered env id")
    parser.add_argument("--policy", default="reference",
                        help="reference, reference:lqr, a model folder or hybrid:<folder>")
    parser.add_argument("--seconds", type=cli.positive_float, default=5.0, help="length of the rollout (s)")
    cli.add_seed(parser, help="seed of the episode")
    parser.add_argument("--frames", type=cli.positive_int, default=8, help="frames in the picture's strip")
    cli.add_out(parser, "rollout.png", help="the picture (PNG)")
    cli.add_models(parser)
    return parser


def main(argv: list[str]) -> int:
    args = build_parser().parse_args(argv)
    cli.use_models(args)
    cli.check_policy(args.policy, prefix=f"--policy {args.policy!r}: ")
    os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
    cli.available("pygame", "to render the frames")
    cli.available("matplotlib", "for the picture")
    cli.output_file(args.out, "--out")
    # after the checks (cli.common: start-up cost)
    import gymnasium as gym
    import numpy as np

    from pendubot_gym.policies.spec import load_policy
    from pendubot_gym.reporting.rollout import save_rollout_figure
    from pendubot_gym.rollout.episode import trace_episode
    from pendubot_gym.rollout.metrics import time_to_stay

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
