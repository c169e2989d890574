"""``pendubot realaigym-optimize``'s work: the swing-up optimised, its tracker built and evaluated
(:mod:`pendubot_gym.training.tracker`), the controller folder written with its record. Its
arguments and their checks: :mod:`pendubot_gym.cli.args.realaigym_optimize`."""

from __future__ import annotations

import argparse
import json
import platform
from typing import Any

import numpy as np

from pendubot_gym.cli import common as cli
from pendubot_gym.cli.args import realaigym_optimize as command_args
from pendubot_gym.training import tracker

__all__ = ["main", "run"]


def run(args: argparse.Namespace, argv: list[str]) -> dict[str, Any]:
    """Optimise and ship on checked ``args`` (:func:`pendubot_gym.cli.args.realaigym_optimize.parse`);
    weights without a stabilising LQR: :class:`pendubot_gym.cli.common.UsageError` before the
    optimisation."""
    design = tracker.TrackerDesign(
        warm_duration=args.warm_duration, warm_frequency=args.warm_frequency, warm_amplitude=args.warm_amplitude,
        duration=args.duration, up_from=args.up_from, iterations=args.iterations,
        terminal_weight=args.terminal_weight, Q=tuple(args.Q), R=args.R, R_strong=args.R_strong,
        strong_above=args.strong_above, max_deviation=args.max_deviation)
    with cli.user_errors(ValueError, ArithmeticError, np.linalg.LinAlgError, prefix="--Q / --R: "):
        tracker.check_weights(design)  # refuses weights without a stabilising LQR
    out = cli.output_dir(args.out)
    built = tracker.build_tracker(design, out, args.seeds)
    evaluation = built["evaluation"]
    sim = evaluation["simulation_v2"]
    arguments = {**vars(args), "out": str(args.out)}
    record = {"command": cli.quoted(cli.command_line("realaigym-optimize", argv)),
              "arguments": arguments, "optimiser": built["optimiser"],
              "wall_time_s": built["wall_time_s"], "versions": {"python": platform.python_version(),
                                                                "numpy": np.__version__,
                                                                "platform": platform.platform()}}
    (out / "record.json").write_text(json.dumps(record, indent=2) + "\n")
    (out / "evaluation.json").write_text(json.dumps(evaluation, indent=2) + "\n")
    print(f"simulation v2 {sim['score_v2']:.4f} (swing-up {sim['swingup_time']:.3f} s), v1 {sim['score_v1']:.4f}; "
          f"optimised in {built['wall_time_s']:.0f} s; saved to {out}")
    for key, value in evaluation["robustness_v2"].items():
        print("robustness v2", key, {k: round(v, 3) for k, v in value["scores"].items()} if isinstance(value, dict)
              else round(value, 4))
    return evaluation


def main(argv: list[str]) -> dict[str, Any]:
    """``pendubot realaigym-optimize ARGV``: parse and check, then run."""
    return run(command_args.parse(argv), argv)
