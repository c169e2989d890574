"""Steps per second of the pendubot envs, single and batched, next to Gymnasium's Acrobot-v1, in one run.

  python scripts/benchmark_env.py [--steps 20000] [--vector-steps 1000] [--json out.json]

Rows, each the best of --repeats timed runs with actions drawn in advance:

* every env id stepped through gym.make (all of Gymnasium's default wrappers), resetting when an
  episode ends, and Acrobot-v1 the same way;
* gym.vector.SyncVectorEnv of the single env (make_vec(..., vectorization_mode="sync")) as the
  baseline for batching;
* the batched env (gym.make_vec, PendubotVectorEnv) at 64 / 1024 / 4096 sub-envs, each run a full
  1000-step episode plus the autoreset, in env-steps per second summed over sub-envs;
* the bare compiled RK4 loop over the same kernel, the limit: per control step one Python call of
  kernel.integrate (the single env's case), and kernel.integrate_batch / integrate_batch_parallel
  over 4096 rows from the batched env's start states with its actions (the batched env's case; the
  env's cost per substep is compared with the one run the same way, threaded or not).

All pendubot rows use 10 ms control steps of ten 1 ms RK4 substeps with the shoulder friction on.
The ratios at the end are the project's targets; the load average is printed because other
processes on the machine's cores slow the threaded rows first.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import pendubot_gym
from pendubot_gym.cli import common as cli
from pendubot_gym.dynamics import kernel

SWING_UP = "pendubot_gym/PendubotSwingUp-v0"
SUBSTEPS = 10  # 10 ms / 1 ms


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


def vector_steps_per_second(
    env_id: str, num_envs: int, n_steps: int, mode: str = "vector_entry_point", seed: int = 0, repeats: int = 3
) -> tuple[float, object]:
    """Best of ``repeats`` runs of ``n_steps`` batched steps; env-steps per second summed over sub-envs."""
    env = gym.make_vec(env_id, num_envs=num_envs, vectorization_mode=mode)
    rng = np.random.default_rng(seed)
    # One more step than the episode: the last one is the autoreset of every sub-env.
    actions = rng.uniform(-1.0, 1.0, (n_steps + 1, num_envs, 1)).astype(np.float32)
    env.reset(seed=seed)
    for a in actions[: max(1, n_steps // 10)]:  # warm up (numba, thread pool, the parallel probe)
        env.step(a)
    best = 0.0
    for _ in range(repeats):
        env.reset(seed=seed)
        t0 = time.perf_counter()
        for a in actions:
            env.step(a)
        best = max(best, actions.shape[0] * num_envs / (time.perf_counter() - t0))
    parallel = getattr(env.unwrapped, "parallel", None)
    env.close()
    return best, parallel


def bare_kernel_substep_seconds(n_control_steps: int, h: float = 1e-3) -> float:
    """Seconds per RK4 substep of a Python loop calling ``kernel.integrate`` once per control step."""
    env = gym.make(SWING_UP).unwrapped
    env.reset(seed=0)
    p = env.episode.p.copy()
    x = env.episode.state.copy()
    kernel.integrate(x, 0.0, 0.0, p, h, SUBSTEPS, 1e9)
    best = np.inf
    for _ in range(3):
        x[:] = env.episode.state
        t0 = time.perf_counter()
        for k in range(n_control_steps):
            kernel.integrate(x, 0.5 if k % 2 else -0.5, 0.0, p, h, SUBSTEPS, 1e9)
        best = min(best, (time.perf_counter() - t0) / (n_control_steps * SUBSTEPS))
    return best


def bare_batch_substep_seconds(num_envs: int, n_control_steps: int, parallel: bool, repeats: int = 3) -> float:
    """Wall seconds per row-substep of ``integrate_batch[_parallel]`` over ``num_envs`` rows.

    The same protocol as the batched env's rows: the sub-envs' first states after
    ``reset(seed=0)``, the same random actions (times the 5 N m torque limit) and the same number
    of control steps, so the states (and the cost of ``tanh``, which depends on the speeds) are
    those the env sees; only the env's work around the kernel is missing.
    """
    env = gym.make_vec(SWING_UP, num_envs=num_envs).unwrapped
    env.reset(seed=0)
    x0, p = env.state, env.model_vectors
    hs = np.full(num_envs, 1e-3)
    ns = env.n_substeps
    uu = np.zeros(num_envs)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1.0, 1.0, (n_control_steps, num_envs, 1)).astype(np.float32)
    torques = env.config.torque_limit * actions[..., 0].astype(np.float64)
    status = np.zeros(num_envs, dtype=np.int64)
    fn = kernel.integrate_batch_parallel if parallel else kernel.integrate_batch
    x = x0.copy()
    fn(x, torques[0], uu, p, hs, ns, 1e9, status)
    best = np.inf
    for _ in range(repeats):
        x[:] = x0
        t0 = time.perf_counter()
        for ua in torques:
            fn(x, ua, uu, p, hs, ns, 1e9, status)
        best = min(best, (time.perf_counter() - t0) / (n_control_steps * num_envs * SUBSTEPS))
    return best


def build_parser() -> argparse.ArgumentParser:
    parser = cli.ArgumentParser(prog="benchmark_env.py", description=__doc__)
    parser.add_argument("--steps", type=cli.positive_int, default=20_000,
                        help="env steps per timed run of a single env")
    parser.add_argument("--vector-steps", type=cli.positive_int, default=1000, help="batched steps per timed run")
    parser.add_argument("--sizes", type=cli.positive_int, nargs="+", default=[64, 1024, 4096],
                        help="batched env sizes")
    parser.add_argument("--sync-envs", type=cli.positive_int, default=64, help="sub-envs of the SyncVectorEnv baseline")
    parser.add_argument("--repeats", type=cli.positive_int, default=3, help="timed runs per row (the best counts)")
    parser.add_argument("--json", type=Path, default=None, help="also write the figures as JSON (default: no file)")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.json is not None:
        cli.output_file(args.json, "--json")
    load_start = os.getloadavg()[0]

    rows: dict[str, float] = {"Acrobot-v1": steps_per_second("Acrobot-v1", args.steps, repeats=args.repeats)}
    for env_id in pendubot_gym.ENV_IDS:
        rows[env_id] = steps_per_second(env_id, args.steps, repeats=args.repeats)
    acrobot = rows["Acrobot-v1"]
    single = rows[SWING_UP]
    print(f"{'env (through gym.make)':48s} {'steps/s':>10s} {'x Acrobot-v1':>13s}")
    for env_id, rate in rows.items():
        print(f"{env_id:48s} {rate:10.0f} {rate / acrobot:13.2f}")

    bare = bare_kernel_substep_seconds(args.steps)
    env_substep = 1.0 / (single * SUBSTEPS)
    print(f"\nRK4 substep (10 per 10 ms step, friction on): bare kernel loop {bare * 1e9:.0f} ns, "
          f"inside PendubotSwingUp-v0 {env_substep * 1e9:.0f} ns ({env_substep / bare:.2f}x the bare loop)")

    # Batched: SyncVectorEnv of the single env, then the native batched env.
    sync_steps = max(50, args.vector_steps // 4)
    sync_rate, _ = vector_steps_per_second(SWING_UP, args.sync_envs, sync_steps, mode="sync", repeats=args.repeats)
    # (the Sync rows run a quarter episode: the single env's reset cost is in its own rows above)
    vector: dict[str, dict] = {}
    vector_label = f"SyncVectorEnv x{args.sync_envs} (single env)"
    print(f"\n{'batched ' + SWING_UP + ' (env-steps/s)':48s} {'steps/s':>10s} {'x Acrobot-v1':>13s} {'x Sync':>8s}")
    print(f"{vector_label:48s} {sync_rate:10.0f} {sync_rate / acrobot:13.2f} {1.0:8.2f}")
    vector[vector_label] = {"num_envs": args.sync_envs, "steps_per_second": sync_rate}
    for n in args.sizes:
        rate, parallel = vector_steps_per_second(SWING_UP, n, args.vector_steps, repeats=args.repeats)
        label = f"PendubotVectorEnv x{n}"
        threads = "threads" if parallel else "serial"
        print(f"{label:48s} {rate:10.0f} {rate / acrobot:13.2f} {rate / sync_rate:8.2f}  ({threads})")
        vector[label] = {"num_envs": n, "steps_per_second": rate, "parallel": bool(parallel)}

    big = max(args.sizes)
    big_row = vector[f"PendubotVectorEnv x{big}"]
    bare_serial = bare_batch_substep_seconds(big, args.vector_steps, parallel=False, repeats=1)
    bare_parallel = bare_batch_substep_seconds(big, args.vector_steps, parallel=True, repeats=args.repeats)
    bare_batch = bare_parallel if big_row["parallel"] else bare_serial
    vec_substep = 1.0 / (big_row["steps_per_second"] * SUBSTEPS)
    print(f"\nRK4 substep over {big} rows (wall time per row-substep): bare integrate_batch "
          f"{bare_serial * 1e9:.0f} ns, integrate_batch_parallel {bare_parallel * 1e9:.0f} ns; inside "
          f"PendubotVectorEnv x{big} {vec_substep * 1e9:.0f} ns "
          f"({vec_substep / bare_batch:.2f}x the bare loop run the same way)")

    ratios = {
        "single_env_vs_acrobot": single / acrobot,
        f"vector_{big}_vs_acrobot": big_row["steps_per_second"] / acrobot,
        f"vector_{big}_substep_vs_bare_loop": vec_substep / bare_batch,
        f"vector_{big}_vs_sync": big_row["steps_per_second"] / sync_rate,
    }
    load_end = os.getloadavg()[0]
    print("\ntargets: single env >= 2x Acrobot-v1 | batched x4096 >= 25x Acrobot-v1 | batched substep <= 2x bare loop")
    print(f"ratios:  single env {ratios['single_env_vs_acrobot']:.2f}x | batched x{big} "
          f"{ratios[f'vector_{big}_vs_acrobot']:.2f}x | batched substep "
          f"{ratios[f'vector_{big}_substep_vs_bare_loop']:.2f}x   (load average {load_start:.2f} at start, "
          f"{load_end:.2f} at end, {os.cpu_count()} cores)")
    if args.json is not None:
        args.json.write_text(json.dumps({
            "steps_per_second": rows,
            "ratio_to_acrobot": {k: v / acrobot for k, v in rows.items()},
            "bare_kernel_substep_ns": bare * 1e9,
            "env_substep_ns": env_substep * 1e9,
            "vector": vector,
            "bare_batch_substep_ns": {"serial": bare_serial * 1e9, "parallel": bare_parallel * 1e9, "rows": big},
            "vector_substep_ns": vec_substep * 1e9,
            "ratios": ratios,
            "load_average": {"start": load_start, "end": load_end, "cores": os.cpu_count()},
        }, indent=2))
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(cli.run(main, prog="benchmark_env.py"))
