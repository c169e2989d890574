"""``pendubot reproduce-paper``'s work: the paper's experiments (:mod:`pendubot_gym.benchmarks.paper`),
their figures (:mod:`pendubot_gym.reporting.paper`), results.json and the numbers printed. Its
arguments and their checks: :mod:`pendubot_gym.cli.args.reproduce_paper`."""

from __future__ import annotations

import argparse
import json
import sys
import time

from pendubot_gym.benchmarks import paper
from pendubot_gym.cli import common as cli
from pendubot_gym.cli.args import reproduce_paper as command_args
from pendubot_gym.cli.compile_notice import compile_notice
from pendubot_gym.reporting.paper import make_figures

__all__ = ["main", "run"]


def run(args: argparse.Namespace, argv: list[str]) -> int:
    """The experiments of checked ``args`` (:func:`pendubot_gym.cli.args.reproduce_paper.parse`)."""
    t0 = time.perf_counter()

    def log(line: str) -> None:
        cli.clear_status()
        print(f"reproduce-paper: {line}", file=sys.stderr, flush=True)

    with compile_notice():
        results, report = paper.reproduce(quick=args.quick, workers=args.workers, log=log)
    figures = make_figures(results, report, args.out)
    report["meta"]["figures"] = figures
    report["meta"]["wall_seconds"] = round(time.perf_counter() - t0, 1)
    with open(args.out / "results.json", "w") as fh:
        json.dump(report, fh, indent=2, default=cli.json_default)

    h = report["headline"]
    print(f"headline: {h['successes']}/{h['n']} episodes of {paper.RANDOMIZED_ID} at 1 ms succeed "
          f"({100 * h['success_rate']:.0f} %); median time to balance {h['median_time_to_balance']} s, "
          f"median time to the switch {h['median_time_to_switch']} s")
    a1 = report["claim1_lqr_limit_cycle"]["amplitude_rad"]
    c2 = report["claim2_observer_balancing"]
    print(f"claim 1: LQR alone limit cycle amplitude qa {a1['qa']:.2e} rad, qu {a1['qu']:.2e} rad")
    print(f"claim 2: observer-based amplitude qa {c2['amplitude_rad']['qa']:.2e}, qu {c2['amplitude_rad']['qu']:.2e}"
          f" rad; ratio {c2['ratio_max']:.2e} (<= 0.1: {c2['meets_one_tenth']})")
    print("claim 3: swing-up variants (randomised friction):")
    for k, v in report["claim3_swing_up"]["randomized_100"].items():
        print(f"  {k:26s} success {100 * v['success_rate']:5.1f} % of {v['n']}, median switch "
              f"{v['median_time_to_switch']} s, reached region {100 * v['reached_region_rate']:.0f} %, "
              f"diverged {v['diverged']}")
    for k, v in report["claim3_swing_up"]["nominal_friction_seed0"].items():
        print(f"  {k:26s} success {v['success']}, switch at {v['time_to_switch']} s, final Dhat {v['dhat_final']:.3f}")
    for k, v in report["claim4_pulses"].items():
        if k == "pulses":
            continue
        rec = [p["recovery_time"] for p in v["per_pulse"]]
        print(f"claim 4: {k:10s} nominal success {v['nominal_success']}, recovery times {rec} s; "
              f"randomised {100 * v['randomized_success_rate']:.0f} % of {v['randomized_n']}")
    print("control-period sweep (success %, median time to balance s):")
    for design, row in report["control_period_sweep"].items():
        cells = "  ".join(f"{k}: {100 * v['success_rate']:5.1f} % / {v['median_time_to_balance']}"
                          for k, v in row.items())
        print(f"  {design:10s} {cells}")
    print("elbow friction (success %):")
    for kind, row in report["elbow_friction"].items():
        print(f"  {kind:8s} " + "  ".join(f"{k}: {100 * v['success_rate']:.0f} %" for k, v in row.items()))
    print("measured angles only (velocities from the derivative filter (50), zeta = 0.7):")
    for k, v in report["measured_angles"].items():
        print(f"  {k:9s} balance from the paper's start {'ok' if v['balance_from_paper_start_success'] else 'fails'}"
              f"{' (diverged)' if v['balance_diverged'] else ''}; swing-up success "
              f"{100 * v['swing_up_success_rate']:.0f} % of {v['swing_up_n']}")
    print(f"wrote {args.out / 'results.json'} and {', '.join(figures)} in {report['meta']['wall_seconds']} s")
    return 0


def main(argv: list[str]) -> int:
    """``pendubot reproduce-paper ARGV``: parse and check, then run."""
    return run(command_args.parse(argv), argv)
