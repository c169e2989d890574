"""The comparison command (``pendubot compare``, also ``scripts/compare.py`` and ``pendubot-compare``).

    pendubot compare --out results/compare            # defaults: all policies, eom2015
    pendubot compare --plant dfki_c1 --out results/compare_dfki
    pendubot compare --quick --out /tmp/cmp          # a tiny budget (tests)
    pendubot compare --protocol realaigym-v2 --out results/realaigym   # RealAIGym's leaderboards

Writes ``report.md``, ``results.json``, ``summary.csv``, ``robustness.csv``,
``robustness_success.csv``, ``levels.csv`` and PNG plots into ``--out``. The protocol is
``pendubot_gym.benchmarks.comparison`` (every run of a category batched, one ``predict`` per step on
the whole batch: the swing-up categories in one batch, the seven robustness categories in
another); the report is ``pendubot_gym.reporting.comparison``. The arguments and their checks:
:mod:`pendubot_gym.cli.args.compare`.
"""

from __future__ import annotations

import argparse
import sys
import time

from pendubot_gym.benchmarks import comparison as proto
from pendubot_gym.benchmarks.comparison_results import ComparisonResults
from pendubot_gym.benchmarks.comparison_run import ComparisonRun, run_comparison
from pendubot_gym.benchmarks.realaigym import evaluation
from pendubot_gym.benchmarks.realaigym.results import RealAIGymResults
from pendubot_gym.cli import common as pcli
from pendubot_gym.cli.args import compare as command_args
from pendubot_gym.cli.compile_notice import compile_notice
from pendubot_gym.reporting import realaigym as rr
from pendubot_gym.reporting.comparison import write_report

__all__ = ["main", "run", "validate"]


def validate(args: argparse.Namespace) -> list[str]:
    """The checks that need the protocol, after :func:`pendubot_gym.cli.args.compare.check` and
    before any policy runs: the duration against the plant's success rule and each policy built
    once (``--protocol realaigym-v2``: its default policies, kept as ``built_policies``); then the
    output folder is made. Returns the policy specs to run; raises
    :class:`pendubot_gym.cli.common.UsageError` with one line naming the problem."""
    if args.protocol == "realaigym-v2":
        specs = list(args.policies) if args.policies else list(evaluation.DEFAULT_POLICIES)
        pcli.status(f"pendubot compare: loading {len(specs)} policies")
        with pcli.user_errors(FileNotFoundError, ValueError):
            args.built_policies = evaluation.build_policies(specs)
        pcli.output_dir(args.out)
        return specs
    plant = proto.PLANTS[args.plant]
    if args.duration is not None and args.duration <= max(plant.hold, 0.3):
        raise pcli.UsageError(f"--duration must be longer than {max(plant.hold, 0.3):g} s (the success rule holds "
                              f"the last {plant.hold:g} s), got {args.duration:g}")
    for i, (spec, found) in enumerate(zip(args.specs, args.located, strict=True)):
        pcli.status(f"pendubot compare: loading policy {i + 1}/{len(args.specs)}, {spec}")
        with pcli.user_errors(FileNotFoundError, ValueError, prefix=f"policy {spec!r}: "):
            plant.policy(found)
    pcli.output_dir(args.out)
    return list(args.specs)


def _run_realaigym(args: argparse.Namespace, specs: list[str], argv: list[str]) -> RealAIGymResults:
    """``--protocol realaigym-v2``: both leaderboards v2 on every policy, one report beside the
    published rows (``pendubot_gym.reporting.realaigym``)."""
    t0 = time.perf_counter()
    data = evaluation.evaluate(args.built_policies, seed=args.seed, parallel=False, progress=not args.no_progress,
                               sample=2 if args.quick else None,
                               loop_runs=min(args.loop_runs, 6) if args.quick else args.loop_runs)
    total = time.perf_counter() - t0
    for spec, e in data.policies.items():
        overall = float("nan") if e.robustness is None else e.robustness.overall
        print(f"{spec}: simulation v2 {e.simulation.score_v2:.3f}, robustness v2 {overall:.3f}"
              f"{' (sample)' if e.sampled else ''} ({e.wall_s:.1f} s)", flush=True)
    command = pcli.quoted(pcli.command_line("compare", argv))
    path = rr.write_report(data, args.out, command=command)
    print(f"wrote {path} ({total:.1f} s)")
    return data.with_command(command)


def run(args: argparse.Namespace, argv: list[str]) -> ComparisonResults | RealAIGymResults:
    """The comparison (or ``--protocol realaigym-v2``) of checked ``args``
    (:func:`pendubot_gym.cli.args.compare.parse`), :func:`validate`-d first; writes the report and
    returns the results."""
    with compile_notice():
        return _run(args, argv)


def _run(args: argparse.Namespace, argv: list[str]) -> ComparisonResults | RealAIGymResults:
    t0 = time.perf_counter()
    specs = validate(args)
    pcli.clear_status()
    pcli.one_torch_thread()  # two cores here: torch's threads fight the env's for them
    print(f"pendubot compare: {len(specs)} policies loaded in {time.perf_counter() - t0:.0f} s "
          f"({', '.join(specs)}); the {args.protocol} protocol"
          f"{f' on {args.plant}' if args.protocol == 'project' else ''} runs now, the report goes to {args.out}",
          file=sys.stderr, flush=True)
    if args.protocol == "realaigym-v2":
        return _run_realaigym(args, specs, argv)
    setup = ComparisonRun(
        specs=tuple(specs), plant=args.plant, episodes=args.episodes, levels=args.levels, repeats=args.repeats,
        pulse_runs=args.pulse_runs, seed=args.seed, duration=args.duration, loop_runs=args.loop_runs,
        serial=args.serial, progress=not args.no_progress,
        command=pcli.quoted(pcli.command_line("compare", argv)), c1_models=command_args.C1_MODELS)
    data = run_comparison(setup, log=lambda line: print(line, file=sys.stderr, flush=True))  # progress: stderr
    path = write_report(data, args.out)
    print(f"wrote {path} ({data.timing.total_s:.1f} s)")
    return data


def main(argv: list[str] | None = None) -> ComparisonResults | RealAIGymResults:
    """``pendubot compare ARGV`` (default: ``sys.argv[1:]``): parse and check, then run; returns the results."""
    argv = sys.argv[1:] if argv is None else list(argv)
    return run(command_args.parse(argv), argv)
