"""Train a PPO residual on top of a RealAIGym controller and evaluate it by the exact protocol.

    python scripts/realaigym_residual.py --out models/realaigym_residual_ppo

PPO (Stable-Baselines3) learns a torque residual of at most --scale N m, held for --hold control
steps, added to the base controller's torque (pendubot_gym.policies.residual). It trains in
pendubot_gym.policies.residual.ResidualVecEnv: RealAIGym's simulator step on --n-envs runs at
once, each run drawn at random from the robustness benchmark's ranges (model parameters, velocity
and torque noise, torque response, delay, perturbations; continuous levels, seeded by --seed),
rewarded for staying on the base's trajectory and then upright, with the torque and the
residual's own size as costs. The result is evaluated by the simulation leaderboard v2 and the
robustness leaderboard v2 (--eval-seeds) and saved to --out: residual.zip, vecnormalize.pkl,
controller.yaml, record.json (this command, versions, wall time, the training curve) and
evaluation.json.
"""

from __future__ import annotations

import argparse
import json
import platform
import shlex
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from pendubot_gym.cli import common as cli  # noqa: E402


def build_parser() -> argparse.ArgumentParser:
    ap = cli.ArgumentParser(prog="realaigym_residual.py", description=__doc__)
    ap.add_argument("--out", required=True, help="output folder (created)")
    ap.add_argument("--base", default="models/realaigym_trajopt_tvlqr",
                    help="folder of the base controller (its controller.yaml, a trajectory_tvlqr controller)")
    ap.add_argument("--timesteps", type=cli.positive_int, default=2_000_000, help="PPO steps (of --hold control steps)")
    ap.add_argument("--n-envs", type=cli.positive_int, default=32, help="runs simulated at once")
    ap.add_argument("--hold", type=cli.positive_int, default=5, help="control steps (2 ms) per residual")
    ap.add_argument("--scale", type=cli.positive_float, default=2.0, help="largest residual torque (N m)")
    ap.add_argument("--smooth", type=cli.float_above(0.0, inclusive=True), default=0.02,
                    help="time constant (s) of the first-order filter the applied residual follows (0: none)")
    ap.add_argument("--seed", type=cli.nonnegative_int, default=0, help="seed of the runs drawn and of PPO")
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
    return ap


def main(argv: list[str] | None = None) -> dict[str, Any]:
    args = build_parser().parse_args(argv)
    if args.gamma > 1.0:
        raise cli.UsageError(f"--gamma must be <= 1, got {args.gamma:g}")
    if args.batch_size > args.n_steps * args.n_envs:
        raise cli.UsageError(f"--batch-size {args.batch_size} exceeds a rollout ({args.n_steps} x {args.n_envs})")
    cli.require("stable_baselines3", "to train")
    from agents.trajectory import TrajectoryPolicy
    from pendubot_gym.benchmarks.realaigym import protocol as rp
    from pendubot_gym.policies import controller_folder as ct
    from pendubot_gym.training import residual as rt

    base_dir = Path(args.base) if Path(args.base).exists() else ROOT / args.base
    with cli.user_errors(FileNotFoundError, ValueError, KeyError, prefix=f"--base {args.base}: "):
        base = ct.load_controller(base_dir, rp.make_policy)
        primary = getattr(base, "primary", base)
        if not isinstance(primary, TrajectoryPolicy):
            raise ValueError("not a trajectory_tvlqr controller")
    with cli.user_errors(TypeError, ValueError, prefix="--reward-weights: "):
        weights = rt.RewardWeights(**(args.reward_weights or {}))
    out = cli.output_dir(args.out)

    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env import VecNormalize

    torch.set_num_threads(args.threads)
    t0 = time.perf_counter()
    env = rt.ResidualVecEnv.make(base, primary.x, n_envs=args.n_envs, hold=args.hold, scale=args.scale,
                                 seed=args.seed, weights=weights, smooth=args.smooth)
    venv = VecNormalize(env, norm_obs=True, norm_reward=True, clip_obs=10.0, gamma=args.gamma)
    curve: list[dict[str, Any]] = []

    class Curve(BaseCallback):
        """Per rollout: episodes finished, their success rate per kind and mean return."""

        def __init__(self) -> None:
            super().__init__()
            self.done: list[tuple[str, bool, float]] = []

        def _on_step(self) -> bool:
            for info, d in zip(self.locals["infos"], self.locals["dones"], strict=True):
                if d and info["full"]:  # a row's first episode may be cut short (desynchronising the rows)
                    self.done.append((info["kind"], info["success"], info["episode"]["r"]))
            return True

        def _on_rollout_end(self) -> None:
            if not self.done:
                return
            kinds = sorted({k for k, _, _ in self.done})
            row = {"timesteps": int(self.num_timesteps), "episodes": len(self.done),
                   "success": float(np.mean([s for _, s, _ in self.done])),
                   "return": float(np.mean([r for _, _, r in self.done])),
                   "by_kind": {k: float(np.mean([s for kk, s, _ in self.done if kk == k])) for k in kinds},
                   "wall_s": time.perf_counter() - t0}
            curve.append(row)
            print(f"{row['timesteps']:>9d} steps {row['wall_s']:6.0f} s: success {row['success']:.3f} "
                  f"return {row['return']:8.2f} ({row['episodes']} episodes)", flush=True)
            self.done = []

    model = PPO("MlpPolicy", venv, n_steps=args.n_steps, batch_size=args.batch_size, n_epochs=args.epochs,
                learning_rate=args.lr, gamma=args.gamma, gae_lambda=0.95, clip_range=0.2, ent_coef=0.0,
                policy_kwargs={"net_arch": list(args.net), "log_std_init": args.log_std_init}, seed=args.seed,
                device="cpu", verbose=0)
    model.learn(args.timesteps, callback=Curve())
    train_s = time.perf_counter() - t0
    model.save(out / "residual.zip")
    venv.save(str(out / "vecnormalize.pkl"))
    cfg = {"type": "residual", "base": str(args.base), "scale": args.scale, "hold": args.hold, "smooth": args.smooth,
           "n_traj": int(primary.u.size), "residual": "residual.zip",
           "description": "PPO residual (at most scale N m, held for hold steps of 2 ms) on the base controller, "
                          "trained on the robustness benchmark's imperfections"}
    (out / "controller.yaml").write_text(yaml.safe_dump(cfg, sort_keys=False))

    evaluation = rp.evaluate_folder(out, args.eval_seeds,
                                    log=lambda seed, v: print(f"robustness v2 seed {seed}: {v:.4f}", flush=True))
    sim = evaluation["simulation_v2"]
    given = argv if argv is not None else sys.argv[1:]
    import stable_baselines3

    record = {"command": "python scripts/realaigym_residual.py " + " ".join(shlex.quote(a) for a in given),
              "algo": "ppo", "arguments": vars(args), "reward_weights": weights.__dict__, "train_wall_time_s": train_s,
              "curve": curve, "versions": {
                  "python": platform.python_version(), "numpy": np.__version__, "torch": torch.__version__,
                  "stable_baselines3": stable_baselines3.__version__, "platform": platform.platform()}}
    (out / "record.json").write_text(json.dumps(record, indent=2, default=str) + "\n")
    (out / "evaluation.json").write_text(json.dumps(evaluation, indent=2) + "\n")
    print(f"simulation v2 {sim['score_v2']:.4f}; trained in {train_s:.0f} s; saved to {out}")
    return evaluation


if __name__ == "__main__":
    sys.exit(cli.run(main, prog="realaigym_residual.py"))
