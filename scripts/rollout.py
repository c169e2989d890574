"""A short rollout of a pendubot env: prints what happened and saves a picture of it.

    python scripts/rollout.py --env pendubot_gym/PendubotSwingUp-v0 --seconds 5 --out rollout.png

The policy is a simple energy pump (torque along the shoulder's velocity while the energy is
below the top's), enough to show the env moving; the paper's controller arrives with the
reference-policy issue. The picture holds a strip of rendered frames above the angles and
torque over time.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np

import pendubot_gym  # noqa: F401  (registers the ids)
from pendubot_gym import kernel


def energy_pump(info: dict, gain: float = 2.0) -> np.ndarray:
    """``a = clip(gain * dqa * (E_top - E))``: pumps energy in until the top's is reached."""
    x = info["state"]
    p = kernel.model_vector(info["params"].theta, info["friction"])
    e = kernel.energy_batch(x[None], p)[0]
    e_top = p[3] + p[4]
    return np.clip([gain * x[2] * (e_top - e)], -1.0, 1.0).astype(np.float32)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="pendubot_gym/PendubotSwingUp-v0")
    parser.add_argument("--seconds", type=float, default=5.0)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--frames", type=int, default=8, help="frames in the picture's strip")
    parser.add_argument("--out", type=Path, default=Path("rollout.png"))
    args = parser.parse_args(argv)

    os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    env = gym.make(args.env, render_mode="rgb_array")
    obs, info = env.reset(seed=args.seed)
    dt = env.unwrapped.config.control_dt
    n_steps = int(round(args.seconds / dt))
    keep = set(np.linspace(0, n_steps - 1, args.frames).round().astype(int).tolist())
    frames, times, states, torques = [], [], [], []
    total_reward, upright_steps, end = 0.0, 0, "time"
    for k in range(n_steps):
        action = energy_pump(info)
        obs, reward, terminated, truncated, info = env.step(action)
        total_reward += reward
        upright_steps += info["upright"]
        times.append(info["time"])
        states.append(info["state"])
        torques.append(info["torque"])
        if k in keep:
            frames.append(env.render())
        if terminated or truncated:
            end = "diverged" if info["diverged"] else ("terminated" if terminated else "truncated")
            break
    env.close()
    states = np.array(states)
    p = kernel.model_vector(info["params"].theta, info["friction"])
    height = (p[3] * np.sin(states[:, 0]) + p[4] * np.sin(states[:, 0] + states[:, 1])) / (p[3] + p[4])

    print(f"env: {args.env} (seed {args.seed}), {len(times)} steps of {dt * 1e3:g} ms, ended by {end}")
    print(f"return {total_reward:.2f}; highest normalised height {height.max():+.3f} (1 = upright) "
          f"at t = {times[int(height.argmax())]:.2f} s; steps in the upright region: {upright_steps}")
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
    wrapped = (states[:, :2] + np.pi) % (2 * np.pi) - np.pi
    ax.plot(times, wrapped[:, 0], label="qa (rad, from horizontal, wrapped)")
    ax.plot(times, wrapped[:, 1], label="qu (rad, relative, wrapped)")
    ax.plot(times, torques, label="torque (N m)", alpha=0.7)
    ax.axhline(np.pi / 2, color="grey", lw=0.8, ls="--", label="qa upright")
    ax.set_xlabel("time (s)")
    ax.legend(loc="upper left", fontsize=8, ncols=4)
    ax.set_title(f"{args.env}: energy-pump rollout", fontsize=10)
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=90)
    print(f"saved {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
