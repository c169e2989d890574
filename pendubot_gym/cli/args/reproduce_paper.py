"""Reproduce the paper's section V on our env: five figures and results.json.

  pendubot reproduce-paper --out results/paper          # full run: 114 s (first run, 2 cores)
  pendubot reproduce-paper --out /tmp/paper --quick     # smoke test, a few episodes

Claims (figures 1-4), the headline success rate of the reference policy on
PendubotSwingUpRandomized-v0 at 1 ms (100 seeded episodes), the control-period sweep, the
elbow-friction report and the measured-angles option (figure 5 summarises the sweep and the elbow
report). The experiments live in pendubot_gym.benchmarks.paper, the figures in
pendubot_gym.reporting.paper; this command runs them and prints the numbers. The figures need the
render extra (matplotlib).
"""

from __future__ import annotations

import argparse
import os

from pendubot_gym.cli import common as cli

__all__ = ["build_parser", "parse"]


def build_parser() -> argparse.ArgumentParser:
    parser = cli.ArgumentParser(prog="pendubot reproduce-paper", description=__doc__)
    cli.add_out(parser, None, required=True)
    parser.add_argument("--quick", action="store_true", help="a few episodes per experiment (smoke test)")
    parser.add_argument("--workers", type=cli.positive_int, default=min(2, os.cpu_count() or 1),
                        help="worker processes (at most 2, the CPU cores if fewer)")
    return parser


def parse(argv: list[str]) -> argparse.Namespace:
    """The arguments, checked before the experiments: matplotlib installed, ``--out`` writable."""
    args = build_parser().parse_args(argv)
    cli.available("matplotlib", "for the figures")
    cli.output_dir(args.out)
    cli.status("pendubot reproduce-paper: loading the experiments")  # the seconds before the work's first line
    return args
