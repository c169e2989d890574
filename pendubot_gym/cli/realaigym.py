"""``pendubot realaigym``'s work: RealAIGym's scores of trajectory CSVs
(:mod:`pendubot_gym.benchmarks.realaigym.scoring`) or its leaderboards v2 run on a policy
(:mod:`pendubot_gym.benchmarks.realaigym.protocol`), printed and written as JSON. Its arguments and
their checks: :mod:`pendubot_gym.cli.args.realaigym`."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from pendubot_gym.benchmarks.realaigym import protocol as rp
from pendubot_gym.benchmarks.realaigym import scoring as sc
from pendubot_gym.cli import common as cli
from pendubot_gym.cli.args import realaigym as command_args

__all__ = ["cmd_benchmark", "cmd_score", "main", "run"]


def _jsonable(d: dict[str, Any]) -> dict[str, Any]:
    return {k: (float(v) if isinstance(v, (float, np.floating, int, np.integer)) else v) for k, v in d.items()
            if not isinstance(v, np.ndarray)}


def cmd_score(args: argparse.Namespace) -> dict[str, Any]:
    """Score trajectory CSVs in RealAIGym's layout (a file that is not one: a
    :class:`pendubot_gym.cli.common.UsageError` naming it)."""
    scored = ("success",) + sc.CRITERIA + ("score_v2_simulation", "score_v2_real_hardware", "score_v1")
    out = {}
    for f in args.files:
        with cli.user_errors(ValueError, prefix=f"{f}: "):
            res = sc.score_csv(f)
        out[str(f)] = _jsonable(res)
        print(f"{f}")
        for key in scored:
            print(f"  {key:24s} {res[key]:.6g}")
    return out


def cmd_benchmark(args: argparse.Namespace) -> dict[str, Any]:
    """Run the simulation and robustness leaderboards v2 on a policy (one that does not build: a
    :class:`pendubot_gym.cli.common.UsageError`)."""
    cli.one_torch_thread()  # a learner's small network on the batch
    with cli.user_errors(FileNotFoundError, ValueError, prefix=f"cannot load policy {args.policy!r}: "):
        policy = rp.make_policy(args.policy)
    out: dict[str, Any] = {"policy": args.policy, "protocol": "realaigym-v2"}
    sim = rp.simulation_benchmark(policy)
    out["simulation_v2"] = _jsonable(sim)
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
    out = cmd_score(args) if args.command == "score" else cmd_benchmark(args)
    if args.json:
        try:  # strict JSON: NaN and Infinity are no JSON numbers, and readers reject them
            text = json.dumps(out, indent=2, allow_nan=False)
        except ValueError:
            bad = [k for k, v in _flat(out) if isinstance(v, float) and not math.isfinite(v)]
            raise cli.UsageError(f"--json {args.json}: not written, the results hold non-finite numbers "
                                 f"({', '.join(bad[:5])})") from None
        Path(args.json).write_text(text + "\n")
    return out


def _flat(d: Any, prefix: str = "") -> list[tuple[str, Any]]:
    """``(dotted key, value)`` of every leaf of nested dicts and lists."""
    items = d.items() if isinstance(d, dict) else enumerate(d) if isinstance(d, (list, tuple)) else None
    if items is None:
        return [(prefix, d)]
    return [kv for k, v in items for kv in _flat(v, f"{prefix}.{k}" if prefix else str(k))]


def main(argv: list[str]) -> dict[str, Any]:
    """``pendubot realaigym ARGV``: parse and check, then run."""
    return run(command_args.parse(argv), argv)
