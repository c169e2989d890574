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
from pathlib import Path

from pendubot_gym.cli import common as cli

__all__ = ["build_parser", "parse", "work_module"]


def build_parser() -> argparse.ArgumentParser:
    ap = cli.ArgumentParser(prog="pendubot realaigym", description=__doc__)
    sub = ap.add_subparsers(dest="command", required=True, metavar="{score,benchmark}")
    s = sub.add_parser("score", help="score trajectory CSVs in RealAIGym's layout",
                       description="Score trajectory CSVs in RealAIGym's layout.")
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


def parse(argv: list[str]) -> argparse.Namespace:
    """The arguments, checked before any scoring or simulation: the outputs writable; score: every
    file exists; benchmark: the policy's folder found."""
    args = build_parser().parse_args(argv)
    if args.json:
        cli.output_file(args.json, "--json")
    if getattr(args, "trajectory_csv", None):
        cli.output_file(args.trajectory_csv, "--trajectory-csv")
    if args.command == "score":
        for f in args.files:
            if not Path(f).is_file():
                raise cli.UsageError(f"no such file: {f}")
    else:
        cli.use_models(args)
        cli.check_policy(args.policy, prefix=f"cannot load policy {args.policy!r}: ")
    return args


def work_module(args: argparse.Namespace) -> str:
    """The work module of checked ``args``: ``realaigym_score`` scores files (the scoring alone),
    ``realaigym`` runs the leaderboards on a policy."""
    return "realaigym_score" if args.command == "score" else "realaigym"
