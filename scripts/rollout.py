"""A short rollout of a pendubot env: prints what happened and saves a picture of it.

  python scripts/rollout.py --env pendubot_gym/PendubotSwingUpRandomized-v0 --policy reference --out rollout.png

--policy is anything pendubot_gym.policies.spec.load_policy takes: reference (the paper's controller, the
default), reference:lqr, a model folder such as models/ppo_PendubotSwingUp-v0, or hybrid:<folder>.
The picture holds a strip of rendered frames above the angles and torque over time (needs the
render extra: matplotlib and pygame).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np

import pendubot_gym  # noqa: F401  (registers the ids)
from pendubot_gym.cli import common as cli
from pendubot_gym.dynamics import kernel
from pendubot_gym.dynamics.angles import wrap
from pendubot_gym.policies.spec import load_policy
from pendubot_gym.reporting.figures import pyplot
from pendubot_gym.rollout.batch import LockstepEnvs
from pendubot_gym.rollout.loop import run_batch
from pendubot_gym.rollout.metrics import time_to_stay


def build_parser() -> argparse.ArgumentParser:
    parser = cli.ArgumentParser(prog="rollout.py", description=__doc__)
    parser.add_argument("--env", type=cli.env_id, default="pendubot_gym/PendubotSwingUpRandomized-v0",
                        help="registered env id")
    parser.add_argument("--policy", default="reference",
                        help="reference, reference:lqr, a model folder or hybrid:<folder>")
    parser.add_argument("--seconds", type=cli.positive_float, default=5.0, help="length of the rollout (s)")
    parser.add_argument("--seed", type=cli.nonnegative_int, default=0, help="seed of the episode")
    parser.add_argument("--frames", type=cli.positive_int, default=8, help="frames in the picture's strip")
    parser.add_argument("--out", type=Path, default=Path("rollout.png"), help="the picture (PNG)")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
    cli.require("pygame", "to render the frames")
    cli.require("matplotlib", "for the picture")
    cli.output_file(args.out, "--out")
    plt = pyplot()

    env = gym.make(args.env, render_mode="rgb_array")
    with cli.user_errors(FileNotFoundError, ValueError, prefix=f"--policy {args.policy!r}: "):
        policy = load_policy(args.policy, env)
    dt = env.unwrapped.config.control_dt
    n_steps = max(1, int(round(args.seconds / dt)))
    keep = set(np.linspace(0, n_steps - 1, args.frames).round().astype(int).tolist())
    frames = []
    batch = LockstepEnvs(lambda: env, [args.seed], [None])
    try:
        r = run_batch(batch, policy, n_steps, ("state", "time", "torque", "returns"), [args.seed],
                      on_step=lambda k: frames.append(env.render()) if k in keep else None)
        params, friction = env.unwrapped.episode.params, env.unwrapped.episode.friction
    finally:
        batch.close()
    steps = int(r.length[0])
    times, states, torques = r.extra["time"][0, :steps], r.states[0, :steps], r.torque[0, :steps]
    total_reward, upright = float(r.returns[0]), r.upright[0, :steps]
    end = "time"
    if r.terminated[0] or r.truncated[0]:
        end = "diverged" if r.diverged[0] else ("terminated" if r.terminated[0] else "truncated")
    p = kernel.model_vector(params.theta, friction)
    height = (p[3] * np.sin(states[:, 0]) + p[4] * np.sin(states[:, 0] + states[:, 1])) / (p[3] + p[4])

    print(f"env: {args.env} (seed {args.seed}), policy {args.policy}: {len(times)} steps of {dt * 1e3:g} ms, "
          f"ended by {end}")
    print(f"return {total_reward:.2f}; highest normalised height {height.max():+.3f} (1 = upright) "
          f"at t = {times[int(height.argmax())]:.2f} s")
    stay = time_to_stay(np.array(times), np.array(upright))
    print("in the upright region (paper's switching region) for good from t = "
          f"{stay:.2f} s" if np.isfinite(stay) else "not upright at the end")
    print(f"max |dqa| {np.abs(states[:, 2]).max():.1f} rad/s, max |dqu| {np.abs(states[:, 3]).max():.1f} rad/s, "
          f"max |torque| {np.abs(torques).max():.2f} N m")

    fig = plt.figure(figsize=(2 * len(frames), 6.5))
    grid = fig.add_gridspec(2, len(frames), height_ratios=[1.0, 1.1])
    frame_times = [times[k] for k in sorted(keep) if k < len(times)]
    for i, frame in enumerate(frames):
        ax = fig.add_subplot(grid[0, i])
        ax.imshow(frame)
        ax.set_title(f"t = {frame_times[i]:.2f} s", fontsize=9)
        ax.axis("off")
    ax = fig.add_subplot(grid[1, :])
    wrapped = wrap(states[:, :2])
    ax.plot(times, wrapped[:, 0], label="qa (rad, from horizontal, wrapped)")
    ax.plot(times, wrapped[:, 1], label="qu (rad, relative, wrapped)")
    ax.plot(times, torques, label="torque (N m)", alpha=0.7)
    ax.axhline(np.pi / 2, color="grey", lw=0.8, ls="--", label="qa upright")
    ax.set_xlabel("time (s)")
    ax.legend(loc="upper left", fontsize=8, ncols=4)
    ax.set_title(f"{args.env}: {args.policy}", fontsize=10)
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=90)
    print(f"saved {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(cli.run(main, prog="rollout.py"))
