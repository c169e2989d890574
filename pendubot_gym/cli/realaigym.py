"""``pendubot realaigym``'s work: RealAIGym's leaderboards v2 run on a policy
(:mod:`pendubot_gym.benchmarks.realaigym.protocol`), printed and written as JSON; the scores of
trajectory CSVs are :mod:`pendubot_gym.cli.realaigym_score`'s (the arguments module sends
``score`` there, so that it loads no protocol). Its arguments and
their checks: :mod:`pendubot_gym.cli.args.realaigym`."""

from __future__ import annotations

import argparse
from typing import Any

from pendubot_gym.benchmarks.realaigym import protocol as rp
from pendubot_gym.benchmarks.realaigym import scoring as sc
from pendubot_gym.cli import common as cli
from pendubot_gym.cli import realaigym_score as score
from pendubot_gym.cli.args import realaigym as command_args

__all__ = ["cmd_benchmark", "main", "run"]


def cmd_benchmark(args: argparse.Namespace) -> dict[str, Any]:
    """Run the simulation and robustness leaderboards v2 on a policy (one that does not build: a
    :class:`pendubot_gym.cli.common.UsageError`)."""
    cli.one_torch_thread()  # a learner's small network on the batch
    with cli.user_errors(FileNotFoundError, ValueError, prefix=f"cannot load policy {args.policy!r}: "):
        policy = rp.make_policy(args.policy)
    out: dict[str, Any] = {"policy": args.policy, "protocol": "realaigym-v2"}
    sim = rp.simulation_benchmark(policy)
    out["simulation_v2"] = score.jsonable(sim)
    print(f"simulation leaderboard v2 ({args.policy}):")
    for key in ("success",) + sc.CRITERIA + ("score_v2", "score_v1"):
        print(f"  {key:24s} {sim[key]:.6g}")
    if args.trajectory_csv:
        sc.write_trajectory_csv(args.trajectory_csv, sim["t"], sim["x"], sim["u"])
    if not args.skip_robustness:
        rob = rp.robustness_benchmark(policy, seed=args.seed, parallel=args.parallel, progress=not args.no_progress)
        out["robustness_v2"] = rob.summary()
        scores = rob.scores()
        print(f"robustness leaderboard v2 ({len(rob.runs)} runs in {rob.wall_time:.1f} s"
              f"{'' if rob.include_rotor_inertia else '; model category without Ir: 189 of 210 runs'}):")
        for key, value in scores.items():
            print(f"  {key:24s} {value:.3f}")
    return out


def run(args: argparse.Namespace, argv: list[str]) -> dict[str, Any]:
    """Score or benchmark on checked ``args`` (:func:`pendubot_gym.cli.args.realaigym.parse`)."""
    if args.command == "score":
        return score.run(args, argv)
    out = cmd_benchmark(args)
    if args.json:
        score.write_json(args.json, out)
    return out


def main(argv: list[str]) -> dict[str, Any]:
    """``pendubot realaigym ARGV``: parse and check, then run."""
    return run(command_args.parse(argv), argv)
