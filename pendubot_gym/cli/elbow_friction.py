"""Friction on the passive joint: the paper's controller and the extended reference.

    pendubot elbow-friction --out results/elbow          # full run, about 45 s on 2 cores
    pendubot elbow-friction --out /tmp/elbow --quick     # smoke test

Runs, on RealAIGym's pendubot C.1 (dfki_c1, 6 N m, 2 ms): the C.1 friction scenario (DFKI's
identified friction on both joints, every coefficient x log-U[0.5, 2] per episode; both readings
of the friction mapping; held-out seeds), the sweep of the elbow's Coulomb and viscous friction,
and the evidence of what linear balancing cannot do against a Coulomb elbow. Writes
results.json and four PNGs; the experiments live in pendubot_gym.benchmarks.elbow_study.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import time

from pendubot_gym.benchmarks.elbow_results import StudyMeta
from pendubot_gym.cli import common as cli

__all__ = ["build_parser", "main"]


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


def main(argv: list[str]) -> int:
    args = build_parser().parse_args(argv)
    cli.available("matplotlib", "for the figures")
    cli.output_dir(args.out)
    # after the checks (cli.common: start-up cost)
    from pendubot_gym.benchmarks import elbow_study as fs
    from pendubot_gym.reporting.elbow import make_figures

    if cli.installed("torch"):
        import torch  # optional dependency (the rl extra)

        torch.set_num_threads(1)  # the learner of the extended hybrid: torch's threads fight the env's

    if args.quick:
        args.episodes, args.sweep_episodes = 4, 2
        args.coulomb, args.viscous = (0.0, 0.01, 0.1, 0.2), (1e-3,)
    coulomb = fs.COULOMB_LEVELS if args.coulomb is None else args.coulomb
    viscous = fs.VISCOUS_LEVELS if args.viscous is None else args.viscous

    t0 = time.perf_counter()
    report, traces = fs.run_study(episodes=args.episodes, seed=args.seed, held_out_seed=args.held_out_seed,
                                  sweep_episodes=args.sweep_episodes, coulomb=coulomb, viscous=viscous,
                                  balance_episodes=2 if args.quick else 10,
                                  progress=lambda msg: print(f"[{time.perf_counter() - t0:5.0f} s] {msg}",
                                                             flush=True))
    figures = make_figures(report, traces, args.out, args.sweep_episodes)
    report = dataclasses.replace(report, meta=StudyMeta(
        command=" ".join(cli.command_line("elbow-friction", argv)), episodes=args.episodes, seed=args.seed,
        held_out_seed=args.held_out_seed, sweep_episodes=args.sweep_episodes, quick=args.quick, figures=figures,
        wall_seconds=round(time.perf_counter() - t0, 1)))
    with open(args.out / "results.json", "w") as fh:
        json.dump(report.to_json(), fh, indent=2, default=cli.json_default)

    scenario = report.done_when
    for match, block in (("mapped", scenario.mapped), ("unit-level", scenario.unit_level),
                         ("mapped_held_out", {"extended": scenario.mapped_held_out.extended})):
        for name, s in block.items():
            lc = s.limit_cycle_max_rad
            print(f"scenario [{match:15s}] {name:8s}: {s.successes}/{s.n} swing up and balance "
                  f"({100 * s.success_rate:.0f} %), {s.good} with no limit cycle above 5 mrad; "
                  f"largest limit cycle {'-' if lc is None else f'{1e3 * lc:.3g} mrad'}")
    for label, block in report.compensated_rig.items():
        for name, s in block.items():
            print(f"compensated rig [{label:16s}] {name:8s}: {100 * s.success_rate:.0f} % swing up and balance, "
                  f"{100 * s.good_rate:.0f} % with no limit cycle above 5 mrad")
    for name, res in report.sweep.items():
        for kind, row in res.items():
            cells = "  ".join(f"{lv:g}: {100 * g:.0f}" for lv, g in zip(row.levels, row.good, strict=True))
            print(f"sweep {name:8s} {kind:8s} (% good) {cells}")
    ev = report.evidence
    print(f"evidence: no static linear balance holds a free and a locked elbow: "
          f"{all(v.conflict for v in ev.static_feedback_obstruction.values())}; "
          f"LQR damping margin {ev.lqr_damping_margin_Nms:.3g} N m s/rad")
    print(f"wrote {args.out / 'results.json'} and {', '.join(figures)} in {report.meta.wall_seconds} s")
    return 0

