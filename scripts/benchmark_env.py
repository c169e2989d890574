"""Steps per second of the pendubot envs, side by side with Gymnasium's Acrobot-v1 in one process.

    python scripts/benchmark_env.py [--steps 20000] [--json out.json]

Every env is stepped through ``gym.make`` (all of Gymnasium's default wrappers) with actions drawn
in advance, resetting when an episode ends. The last rows compare the cost of one RK4 substep
inside the env with a bare compiled loop over the same kernel, which is the limit.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import pendubot_gym
from pendubot_gym import kernel


def steps_per_second(env_id: str, n_steps: int, seed: int = 0, repeats: int = 3) -> float:
    """Best of ``repeats`` timed runs of ``n_steps`` steps through ``gym.make``."""
    env = gym.make(env_id)
    env.action_space.seed(seed)
    actions = [env.action_space.sample() for _ in range(n_steps)]
    best = 0.0
    for r in range(repeats + 1):  # the first run warms up (numba, caches)
        env.reset(seed=seed + r)
        t0 = time.perf_counter()
        for a in actions:
            _, _, terminated, truncated, _ = env.step(a)
            if terminated or truncated:
                env.reset()
        rate = n_steps / (time.perf_counter() - t0)
        if r > 0:
            best = max(best, rate)
    env.close()
    return best


def bare_kernel_substep_seconds(n_control_steps: int, n_substeps: int = 10, h: float = 1e-3) -> float:
    """Seconds per RK4 substep of a bare loop calling the kernel (friction on, default model)."""
    env = gym.make("pendubot_gym/PendubotSwingUp-v0").unwrapped
    env.reset(seed=0)
    p = env.episode.p.copy()
    x = env.episode.state.copy()
    kernel.integrate(x, 0.0, 0.0, p, h, n_substeps, 1e9)
    best = np.inf
    for _ in range(3):
        x[:] = env.episode.state
        t0 = time.perf_counter()
        for k in range(n_control_steps):
            kernel.integrate(x, 0.5 if k % 2 else -0.5, 0.0, p, h, n_substeps, 1e9)
        best = min(best, (time.perf_counter() - t0) / (n_control_steps * n_substeps))
    return best


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20_000, help="env steps per timed run")
    parser.add_argument("--json", type=Path, default=None, help="also write the figures as JSON")
    args = parser.parse_args(argv)

    rows: dict[str, float] = {"Acrobot-v1": steps_per_second("Acrobot-v1", args.steps)}
    for env_id in pendubot_gym.ENV_IDS:
        rows[env_id] = steps_per_second(env_id, args.steps)
    acrobot = rows["Acrobot-v1"]
    print(f"{'env (through gym.make)':48s} {'steps/s':>10s} {'x Acrobot-v1':>13s}")
    for env_id, rate in rows.items():
        print(f"{env_id:48s} {rate:10.0f} {rate / acrobot:13.2f}")

    bare = bare_kernel_substep_seconds(args.steps)
    env_substep = 1.0 / (rows["pendubot_gym/PendubotSwingUp-v0"] * 10)
    print(f"\nRK4 substep (10 per 10 ms step, friction on): bare kernel loop {bare * 1e9:.0f} ns, "
          f"inside PendubotSwingUp-v0 {env_substep * 1e9:.0f} ns ({env_substep / bare:.2f}x the bare loop)")
    if args.json is not None:
        args.json.write_text(json.dumps({
            "steps_per_second": rows,
            "ratio_to_acrobot": {k: v / acrobot for k, v in rows.items()},
            "bare_kernel_substep_ns": bare * 1e9,
            "env_substep_ns": env_substep * 1e9,
        }, indent=2))
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
