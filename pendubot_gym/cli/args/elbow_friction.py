"""Friction on the passive joint: the paper's controller and the extended reference.

    pendubot elbow-friction --out results/elbow          # full run: 46 s (first run, 2 cores)
    pendubot elbow-friction --out /tmp/elbow --quick     # smoke test

Runs, on RealAIGym's pendubot C.1 (dfki_c1, 6 N m, 2 ms): the C.1 friction scenario (DFKI's
identified friction on both joints, every coefficient x log-U[0.5, 2] per episode; both readings
of the friction mapping; held-out seeds), the sweep of the elbow's Coulomb and viscous friction,
and the evidence of what linear balancing cannot do against a Coulomb elbow. Writes
results.json and four PNGs; the experiments live in pendubot_gym.benchmarks.elbow_study.
"""

from __future__ import annotations

import argparse
import math

from pendubot_gym.cli import common as cli

__all__ = ["build_parser", "parse"]


def _levels(text: str) -> tuple[float, ...]:
    """An argparse type: comma-separated non-negative finite numbers."""
    try:
        values = tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be comma-separated numbers, got {text!r}") from None
    if not values or any(not math.isfinite(v) or v < 0 for v in values):
        raise argparse.ArgumentTypeError(f"must be non-negative finite numbers, got {text!r}")
    return values


def build_parser() -> argparse.ArgumentParser:
    parser = cli.ArgumentParser(prog="pendubot elbow-friction", description=__doc__)
    cli.add_out(parser, "results/elbow")
    cli.add_episodes(parser, help="seeded episodes of the C.1 friction scenario per policy (seeds SEED..)")
    cli.add_seed(parser, help="first seed of the C.1 friction scenario")
    parser.add_argument("--held-out-seed", type=cli.nonnegative_int, default=1000,
                        help="first seed of the held-out repetition")
    parser.add_argument("--sweep-episodes", type=cli.positive_int, default=20, help="episodes per sweep level")
    parser.add_argument("--coulomb", type=_levels, default=None,
                        help="elbow Coulomb levels g4 (N m), comma-separated (default: the study's, "
                             "pendubot_gym.benchmarks.elbow_study.COULOMB_LEVELS)")
    parser.add_argument("--viscous", type=_levels, default=None,
                        help="elbow viscous levels g6 (N m s/rad), comma-separated (default: the study's, "
                             "pendubot_gym.benchmarks.elbow_study.VISCOUS_LEVELS)")
    parser.add_argument("--quick", action="store_true", help="4 episodes and 2 per sweep level (smoke test)")
    return parser


def parse(argv: list[str]) -> argparse.Namespace:
    """The arguments, checked before the study: matplotlib installed, ``--out`` writable."""
    args = build_parser().parse_args(argv)
    cli.available("matplotlib", "for the figures")
    cli.output_dir(args.out)
    return args
