"""RealAIGym's pendubot protocols from the command line: score their CSVs, benchmark a policy.

    pendubot realaigym score run1.csv run2.csv.gz --json scores.json
    pendubot realaigym benchmark reference --json out.json --trajectory-csv sim_swingup.csv
    pendubot realaigym benchmark models/realaigym_trajopt_tvlqr --skip-robustness

score: every criterion, success and the three scores (v2 with the simulation and with the
real-hardware normalisers, v1) of each trajectory CSV in their layout (time, pos_meas1/2,
vel_meas1/2, tau_con1/2; .csv.gz too). benchmark: the simulation leaderboard v2 and the
robustness leaderboard v2 (pendubot_gym.benchmarks.realaigym.protocol) of a policy spec (reference, a
model folder, hybrid:<folder>, a folder with controller.yaml), built for the project's dfki_c1
plant (6 N m, 2 ms). For one report with the published rows:
pendubot compare --protocol realaigym-v2.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np

from pendubot_gym.cli import common as cli

__all__ = ["build_parser", "main"]


def _jsonable(d: dict[str, Any]) -> dict[str, Any]:
    return {k: (float(v) if isinstance(v, (float, np.floating, int, np.integer)) else v) for k, v in d.items()
            if not isinstance(v, np.ndarray)}


def cmd_score(args: argparse.Namespace) -> dict[str, Any]:
    """Score trajectory CSVs in RealAIGym's layout."""
    for f in args.files:
        if not Path(f).is_file():
            raise cli.UsageError(f"no such file: {f}")
    from pendubot_gym.benchmarks.realaigym import scoring as sc  # after the checks (cli.common: start-up cost)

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
    """Run the simulation and robustness leaderboards v2 on a policy."""
    cli.use_models(args)
    cli.check_policy(args.policy, prefix=f"cannot load policy {args.policy!r}: ")
    # after the checks (cli.common: start-up cost)
    from pendubot_gym.benchmarks.realaigym import protocol as rp
    from pendubot_gym.benchmarks.realaigym import scoring as sc

    if cli.installed("torch"):
        import torch  # optional dependency (the rl extra)

        torch.set_num_threads(1)  # a learner's small network on the batch: one thread is fastest (2 cores)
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


def build_parser() -> argparse.ArgumentParser:
    ap = cli.ArgumentParser(prog="pendubot realaigym", description=__doc__)
    sub = ap.add_subparsers(dest="command", required=True, metavar="{score,benchmark}")
    s = sub.add_parser("score", help="score trajectory CSVs in RealAIGym's layout", description=cmd_score.__doc__)
    s.add_argument("files", nargs="+", help="trajectory CSV files (.csv or .csv.gz)")
    cli.add_json(s, help="also write the scores to this JSON file")
    b = sub.add_parser("benchmark", help="run the simulation and robustness leaderboards v2 on a policy")
    b.add_argument("policy", help="policy spec: reference, a model folder, hybrid:<folder>, a controller.yaml folder")
    cli.add_seed(b, help="seed of the noise draws and perturbation profiles")
    b.add_argument("--skip-robustness", action="store_true", help="run the simulation leaderboard only")
    b.add_argument("--parallel", action="store_true", help="integrate over numba's threads")
    b.add_argument("--no-progress", action="store_true", help="no progress bar")
    cli.add_json(b)
    cli.add_models(b)
    b.add_argument("--trajectory-csv", default=None,
                   help="write the simulation run in their sim_swingup.csv layout to this file (default: none)")
    return ap


def main(argv: list[str]) -> dict[str, Any]:
    args = build_parser().parse_args(argv)
    if args.json:
        cli.output_file(args.json, "--json")
    if getattr(args, "trajectory_csv", None):
        cli.output_file(args.trajectory_csv, "--trajectory-csv")
    out = cmd_score(args) if args.command == "score" else cmd_benchmark(args)
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=2) + "\n")
    return out

