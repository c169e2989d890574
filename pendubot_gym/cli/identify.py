"""``pendubot identify``'s work: the study (:mod:`pendubot_gym.sysid.workflow`) fitted, scored and
written with its report (:mod:`pendubot_gym.reporting.sysid`), or the replay benchmark
(:mod:`pendubot_gym.sysid.benchmark`). Its arguments and their checks:
:mod:`pendubot_gym.cli.args.identify`."""

from __future__ import annotations

import argparse
import time

from pendubot_gym.cli import common as cli
from pendubot_gym.cli.args import identify as command_args
from pendubot_gym.dynamics.params import PRESETS
from pendubot_gym.reporting.sysid import write_study_report
from pendubot_gym.sysid.benchmark import replay_benchmark
from pendubot_gym.sysid.identify import BASE_NAMES, Options
from pendubot_gym.sysid.workflow import Study, load_compare_model, load_inputs, load_prior, run_study

__all__ = ["main", "run"]


def _study(args: argparse.Namespace, argv: list[str]) -> Study:
    """The study checked ``args`` ask for, the inputs that need the fitting modules checked too
    (models to compare, the prior, ``--fix``; a :class:`pendubot_gym.cli.common.UsageError` otherwise)."""
    with cli.user_errors(ValueError):
        for spec in args.compare:
            load_compare_model(spec)
        prior = args.prior if args.prior in PRESETS else load_prior(args.prior)
    bad = sorted(set(args.fix) - set(BASE_NAMES))
    if bad:
        raise cli.UsageError(f"--fix: unknown base parameter(s) {bad}; known: {list(BASE_NAMES)}")
    options = Options(cutoff=args.cutoff, parallel_cutoff=args.parallel_cutoff or None, bootstrap=args.bootstrap,
                      refine=not args.no_refine, refine_horizon=args.refine_horizon,
                      refine_warmup=tuple(args.refine_warmup),
                      refine_state_cutoff=args.refine_state_cutoff or None,
                      refine_max_nfev=args.max_nfev, seed=args.seed, fixed=tuple(args.fix))
    torques = ("commanded", "measured") if args.torque == "both" else (args.torque,)
    return Study(train=args.train_files, test=args.test_files, layout=args.layout, prior=prior, torques=torques,
                 splits=args.splits, halves=args.halves, compare=list(args.compare),
                 baseline=args.baseline or None,
                 options=options, eval_stride=args.eval_stride, horizons=tuple(sorted(args.horizons)),
                 name=args.name, command=cli.quoted(cli.command_line("identify", argv)))


def run(args: argparse.Namespace, argv: list[str]) -> int:
    """Identify (or time the replay, ``--benchmark``) on checked ``args``
    (:func:`pendubot_gym.cli.args.identify.parse`)."""
    if args.benchmark:
        for k, v in replay_benchmark().items():
            print(f"replay 1000 windows x 0.5 s ({k.replace('_', ' ')}): {v:.3f} s  (target <= 1 s)")
        return 0
    study = _study(args, argv)
    t0 = time.perf_counter()
    with cli.user_errors(ValueError):  # bad recordings or models, before the output folder is made
        inputs = load_inputs(study)
    cli.output_dir(args.out)
    with cli.user_errors(ValueError):  # bad data found while fitting
        outcome = run_study(study, args.out, inputs=inputs)
        report = write_study_report(args.out, outcome)
    print(f"wrote {report}, results.json and the figures in {args.out}")
    print(f"done in {time.perf_counter() - t0:.1f} s")
    return 0


def main(argv: list[str]) -> int:
    """``pendubot identify ARGV``: parse and check, then run."""
    return run(command_args.parse(argv), argv)
