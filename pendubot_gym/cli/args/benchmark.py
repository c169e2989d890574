"""Speed benchmarks: the envs' steps per second, and the start-up and error-answer times of the package.

    pendubot benchmark env [--steps 20000] [--vector-steps 1000] [--json out.json]
    pendubot benchmark startup [--repeats 7] [--json out.json]

env: every env id stepped through gym.make and Acrobot-v1 the same way; gym.vector.SyncVectorEnv
of the single env (the baseline for batching); the batched env (gym.make_vec, PendubotVectorEnv) at
64 / 1024 / 4096 sub-envs, each a full 1000-step episode plus the autoreset, in env-steps per
second summed over sub-envs; the bare compiled RK4 loop over the same kernel, the limit (see
pendubot_gym.benchmarks.speed). Each row is the best of --repeats timed runs; 10 ms control steps
of ten 1 ms RK4 substeps with the shoulder friction on. The ratios at the end are the project's
targets; the load average is printed because other processes on the machine's cores slow the
threaded rows first.

startup: import pendubot_gym against import gymnasium in fresh interpreters (--repeats each, in
turn, the median counts; target: at most 1.5 times), then the wall time of each command of a list
of user mistakes until its one-line answer (target: at most 2 s, exit code 2); see
pendubot_gym.benchmarks.startup.
"""

from __future__ import annotations

import argparse

from pendubot_gym.cli import common as cli

__all__ = ["build_parser", "build_env_parser", "build_startup_parser", "parse"]


def _env_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--steps", type=cli.positive_int, default=20_000,
                        help="env steps per timed run of a single env")
    parser.add_argument("--vector-steps", type=cli.positive_int, default=1000, help="batched steps per timed run")
    parser.add_argument("--sizes", type=cli.positive_int, nargs="+", default=[64, 1024, 4096],
                        help="batched env sizes")
    parser.add_argument("--sync-envs", type=cli.positive_int, default=64, help="sub-envs of the SyncVectorEnv baseline")
    parser.add_argument("--repeats", type=cli.positive_int, default=3, help="timed runs per row (the best counts)")
    cli.add_json(parser, help="also write the figures as JSON")


def _startup_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--repeats", type=cli.positive_int, default=7,
                        help="fresh interpreters per import (the median counts)")
    parser.add_argument("--imports-only", action="store_true", help="time the imports only, not the mistakes")
    cli.add_json(parser, help="also write the figures as JSON")


def build_env_parser(prog: str = "pendubot benchmark env") -> argparse.ArgumentParser:
    parser = cli.ArgumentParser(prog=prog, description=__doc__)
    _env_options(parser)
    return parser


def build_startup_parser(prog: str = "pendubot benchmark startup") -> argparse.ArgumentParser:
    parser = cli.ArgumentParser(prog=prog, description=__doc__)
    _startup_options(parser)
    return parser


def build_parser() -> argparse.ArgumentParser:
    parser = cli.ArgumentParser(prog="pendubot benchmark", description=__doc__)
    sub = parser.add_subparsers(dest="what", required=True, metavar="{env,startup}",
                                help="env: steps per second; startup: import and error-answer times")
    _env_options(sub.add_parser("env", help="steps per second of the envs", formatter_class=cli.HelpFormatter,
                                description="Steps per second of the envs (see pendubot benchmark --help)."))
    _startup_options(sub.add_parser("startup", help="import and error-answer times",
                                    formatter_class=cli.HelpFormatter,
                                    description="Start-up cost (see pendubot benchmark --help)."))
    return parser


def parse(argv: list[str]) -> argparse.Namespace:
    """The arguments, checked before the benchmark: ``--json`` writable."""
    args = build_parser().parse_args(argv)
    if args.json is not None:
        cli.output_file(args.json, "--json")
    return args
