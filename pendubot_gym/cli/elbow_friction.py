"""``pendubot elbow-friction``'s work: the elbow-friction study (:mod:`pendubot_gym.benchmarks.elbow_study`),
its figures (:mod:`pendubot_gym.reporting.elbow`), results.json and the numbers printed. Its
arguments and their checks: :mod:`pendubot_gym.cli.args.elbow_friction`."""

from __future__ import annotations

import argparse
import dataclasses
import json
import time

from pendubot_gym.benchmarks import elbow_study as fs
from pendubot_gym.benchmarks.elbow_results import StudyMeta
from pendubot_gym.cli import common as cli
from pendubot_gym.cli.args import elbow_friction as command_args
from pendubot_gym.reporting.elbow import make_figures

__all__ = ["main", "run"]


def run(args: argparse.Namespace, argv: list[str]) -> int:
    """The study of checked ``args`` (:func:`pendubot_gym.cli.args.elbow_friction.parse`)."""
    cli.one_torch_thread()  # the learner of the extended hybrid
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



def main(argv: list[str]) -> int:
    """``pendubot elbow-friction ARGV``: parse and check, then run."""
    return run(command_args.parse(argv), argv)
