"""Speed benchmarks: the envs' steps per second, and the start-up and error-answer times of the package.

    pendubot benchmark env [--steps 20000] [--vector-steps 1000] [--json out.json]
    pendubot benchmark startup [--repeats 7] [--json out.json]
    pendubot benchmark training [--recipes ppo:ppo ppo:ppo_fast] [--seeds 5] [--out DIR]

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

training: wall-clock time to a working policy. Each recipe (ALGO:CONFIG, an RL Zoo file's path or
a shipped file's name) trains on each env id with each seed, one training at a time; every
--interval s of training wall time (evaluations excluded, timed apart) the policy so far runs
--episodes seeded episodes of the standard env (seeds from --eval-seed) and is scored by the env's
success rule; a training stops at the first checkpoint at or above --target, after --budget s or
its steps. Written to --out: report.md (time to the target per seed: median, worst, seeds that
never got there; where each training's time went), results.json, runs.csv and one PNG per env of
success against training seconds (see pendubot_gym.training.time_to_success). Figures depend on
the machine's load: it is printed and written beside them.
"""

from __future__ import annotations

import argparse
import os

from pendubot_gym.cli import common as cli
from pendubot_gym.training import zoo

__all__ = ["build_parser", "build_env_parser", "build_startup_parser", "build_training_parser", "parse",
           "work_module", "recipe", "TRAINING_ENVS", "TRAINING_RECIPES"]

#: The env ids ``training`` runs by default.
TRAINING_ENVS = ("pendubot_gym/PendubotSwingUp-v0", "pendubot_gym/PendubotSwingUpRandomized-v0")
#: The recipes ``training`` runs by default: the shipped PPO (the baseline) and the fast one.
TRAINING_RECIPES = ("ppo:ppo", "ppo:ppo_fast")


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


def recipe(text: str) -> tuple[str, str]:
    """``ALGO:CONFIG`` as ``(algo, config)``; the config a path or a shipped file's name."""
    algo, sep, config = text.partition(":")
    if not sep or not config:
        raise argparse.ArgumentTypeError(f"{text!r} is not ALGO:CONFIG (e.g. ppo:ppo_fast)")
    if algo not in zoo.ALGOS:
        raise argparse.ArgumentTypeError(f"{text!r}: unknown algorithm {algo!r} (known: {', '.join(zoo.ALGOS)})")
    return algo, config


def _training_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--recipes", type=recipe, nargs="+", default=None,
                        metavar="ALGO:CONFIG", help="recipes: an algorithm and an RL Zoo file (a path or a shipped "
                        f"file's name) (default: {' '.join(TRAINING_RECIPES)})")
    parser.add_argument("--envs", type=cli.env_id, nargs="+", default=None,
                        help=f"env ids to train and evaluate on (default: {' '.join(TRAINING_ENVS)})")
    parser.add_argument("--seeds", type=cli.positive_int, default=5, help="training seeds per recipe and env (0..N-1)")
    parser.add_argument("--budget", type=cli.float_above(0.0), default=300.0,
                        help="training wall time (s, evaluations excluded) after which a training stops")
    parser.add_argument("--interval", type=cli.float_above(0.0), default=5.0,
                        help="training wall time (s) between evaluations")
    cli.add_episodes(parser, help="seeded episodes of each evaluation")
    parser.add_argument("--eval-seed", type=cli.nonnegative_int, default=1_000_000,
                        help="seed of the evaluation's first episode (episode i uses seed + i)")
    parser.add_argument("--target", type=cli.float_above(0.0), default=0.95,
                        help="success rate (0..1) a training must reach")
    parser.add_argument("--max-steps", type=cli.positive_int, default=None,
                        help="env steps after which a training stops (default: the entry's n_timesteps)")
    parser.add_argument("--keep-going", action="store_true",
                        help="train to the budget or the steps even after the target is reached")
    parser.add_argument("--threads", type=cli.positive_int, default=1, help="torch threads of each training")
    cli.add_out(parser, "results/benchmark_training")


def build_env_parser(prog: str = "pendubot benchmark env") -> argparse.ArgumentParser:
    parser = cli.ArgumentParser(prog=prog, description=__doc__)
    _env_options(parser)
    return parser


def build_startup_parser(prog: str = "pendubot benchmark startup") -> argparse.ArgumentParser:
    parser = cli.ArgumentParser(prog=prog, description=__doc__)
    _startup_options(parser)
    return parser


def build_training_parser(prog: str = "pendubot benchmark training") -> argparse.ArgumentParser:
    parser = cli.ArgumentParser(prog=prog, description=__doc__)
    _training_options(parser)
    return parser


def build_parser() -> argparse.ArgumentParser:
    parser = cli.ArgumentParser(prog="pendubot benchmark", description=__doc__)
    sub = parser.add_subparsers(dest="what", required=True, metavar="{env,startup,training}",
                                help="env: steps per second; startup: import and error-answer times; "
                                     "training: wall time to a working policy")
    _env_options(sub.add_parser("env", help="steps per second of the envs", formatter_class=cli.HelpFormatter,
                                description="Steps per second of the envs (see pendubot benchmark --help)."))
    _startup_options(sub.add_parser("startup", help="import and error-answer times",
                                    formatter_class=cli.HelpFormatter,
                                    description="Start-up cost (see pendubot benchmark --help)."))
    _training_options(sub.add_parser("training", help="wall time of a training to a working policy",
                                     formatter_class=cli.HelpFormatter,
                                     description="Time to success of trainings (see pendubot benchmark --help)."))
    return parser


def parse(argv: list[str]) -> argparse.Namespace:
    """The arguments, checked before the benchmark: ``--json`` writable; for ``training``: one
    OpenMP and numba thread (unless the environment sets them), SB3 and torch installed,
    ``--target`` at most 1, ``--out`` writable, each recipe's config file with an entry for each env."""
    args = build_parser().parse_args(argv)
    if args.what != "training":
        if args.json is not None:
            cli.output_file(args.json, "--json")
        return args
    # One OpenMP and numba thread unless asked otherwise, set before either loads (the work module):
    # on shared cores the batched env's and torch's parallel regions wait at every barrier for a
    # descheduled thread (a training at a load of 20: 250 env-steps/s with numba's default threads);
    # --threads still sets torch's. The env benchmark keeps the defaults: it times the threaded rows.
    for key in ("OMP_NUM_THREADS", "NUMBA_NUM_THREADS"):
        os.environ.setdefault(key, "1")
    args.recipes = args.recipes or [recipe(r) for r in TRAINING_RECIPES]
    args.envs = args.envs or list(TRAINING_ENVS)
    cli.available("stable_baselines3", "to train")
    cli.available("torch", "to train")
    if args.target > 1.0:
        raise cli.UsageError(f"--target {args.target:g}: a success rate is at most 1")
    cli.output_dir(args.out)
    with cli.user_errors(zoo.ConfigError, prefix="--recipes: "):
        for algo, config in args.recipes:
            path = zoo.resolve_config(config, algo)
            for env in args.envs:
                zoo.load_zoo_entry(path, env)
    return args


def work_module(args: argparse.Namespace) -> str:
    """The work module of checked ``args``: ``benchmark_training`` trains (SB3 and the training
    layer), ``benchmark`` times the envs or the start-up."""
    return "benchmark_training" if args.what == "training" else "benchmark"
