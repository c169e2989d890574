"""``pendubot benchmark training``'s work: each recipe trained on each env with each seed to the
target success rate (:mod:`pendubot_gym.training.time_to_success`), a line printed per evaluation
and per training, the report rewritten after each training
(:mod:`pendubot_gym.reporting.training_benchmark`). Its arguments and their checks:
:mod:`pendubot_gym.cli.args.benchmark`."""

from __future__ import annotations

import argparse
import os
from typing import Any

from pendubot_gym.cli import common as cli
from pendubot_gym.reporting.training_benchmark import summary_rows, write_report
from pendubot_gym.training import zoo
from pendubot_gym.training.time_to_success import Checkpoint, Recipe, SeedRun, run_recipe
from pendubot_gym.training.train import TrainOptions, prepare

__all__ = ["run"]


def _recipes(args: argparse.Namespace) -> list[Recipe]:
    """The recipes of ``args`` for each env, each checked as its training would be (the entry's
    keys and values, the env kwargs): a mistake is one line before the first training."""
    recipes = []
    for algo, config in args.recipes:
        for env in args.envs:
            recipe = Recipe(algo, config, env, threads=args.threads)
            with cli.user_errors(zoo.ConfigError, prefix=f"--recipes {algo}:{config} on {env}: "):
                prepare(TrainOptions(algo=algo, env=env, config=config, eval_env_kwargs={}, total_steps=args.max_steps))
            recipes.append(recipe)
    return recipes


def run(args: argparse.Namespace, argv: list[str]) -> dict[str, Any]:
    """The benchmark of checked ``args`` (:func:`pendubot_gym.cli.args.benchmark.parse`); returns
    the runs and the summary."""
    recipes = _recipes(args)
    words = cli.command_line("benchmark", argv)
    if words[:2] != ["pendubot", "benchmark"]:  # scripts/benchmark_training.py: the script names the subcommand
        words = [*words[:len(words) - len(argv)], *argv[1:]]
    command = cli.quoted(words)
    settings = {k: getattr(args, k) for k in ("seeds", "budget", "interval", "episodes", "eval_seed", "target",
                                              "max_steps", "keep_going", "threads")}
    settings["recipes"] = [f"{a}:{c}" for a, c in args.recipes]
    settings["envs"] = list(args.envs)
    load = {"start": os.getloadavg()[0], "end": os.getloadavg()[0]}
    runs: list[SeedRun] = []
    print(f"load average {load['start']:.2f} on {os.cpu_count()} cores; writing {args.out}/report.md", flush=True)

    def checkpoint(point: Checkpoint) -> None:
        print(f"  {point.train_s:8.1f} s  {point.steps:9d} steps  success {100 * point.success:5.1f} %  "
              f"(evaluation {point.eval_s:.1f} s, load {os.getloadavg()[0]:.2f})", flush=True)

    def done(run: SeedRun) -> None:
        runs.append(run)
        to = "never" if run.reached_s is None else f"{run.reached_s:.1f} s, {run.reached_steps} steps"
        print(f"{run.recipe} {run.env} seed {run.seed}: to {100 * args.target:g} %: {to}; "
              f"{run.steps_per_s:.0f} env-steps/s", flush=True)
        load["end"] = os.getloadavg()[0]
        write_report(args.out, runs, args.envs, settings, load, command)

    for recipe in recipes:
        print(f"{recipe.name} on {recipe.env}", flush=True)
        run_recipe(recipe, list(range(args.seeds)), args.budget, args.interval, args.episodes, args.eval_seed,
                   args.target, args.keep_going, args.max_steps, on_run=done, on_checkpoint=checkpoint)
    summary = summary_rows(runs, args.envs)
    print(f"wrote {args.out}/report.md (load average {load['start']:.2f} at start, {load['end']:.2f} at end)")
    return {"runs": [r.to_dict() for r in runs], "summary": summary}
