"""Identify a pendubot from recordings of a real rig: a model file gym.make loads, and a report.

    pendubot identify tests/data/dfki_c1_excerpt/*.csv --compare dfki_c1_model_1.0 \\
        --out results/sysid_excerpt        # the excerpt a checkout ships (docs/identification.md)
    pendubot identify --benchmark

Fits (pendubot_gym.sysid.identify) on the recordings given (minus --test ones) with the
commanded and the measured torque as the input and writes identified.yaml (commanded: the
env's action) and identified_measured.yaml; --splits also holds each recording out in
turn (fit on the others) and scores every model on it; report.md with figures and
results.json go beside them. --benchmark times the batched replay of 1,000 windows of
0.5 s (synthetic, jittered, torques on both joints) and exits. --compare and --prior take
model files, RealAIGym model_parameters.yml files, or a shipped model's name (dfki_c1_model_1.0).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from pendubot_gym.cli import common as cli
from pendubot_gym.dynamics.params import PRESETS
from pendubot_gym.dynamics.yaml_file import read_yaml
from pendubot_gym.sysid.recordings import find_recordings, resolve_layout

__all__ = ["build_parser", "parse"]


def build_parser() -> argparse.ArgumentParser:
    p = cli.ArgumentParser(prog="pendubot identify", description=__doc__)
    p.add_argument("data", nargs="*", help="recording CSV files, or folders of them (RealAIGym experiment_records: "
                                           "<name>/trajectory.csv)")
    p.add_argument("--test", nargs="*", default=[], help="recordings held out for scoring only")
    p.add_argument("--splits", action="store_true", help="also hold out each recording in turn (fit on the others)")
    p.add_argument("--halves", action="store_true",
                   help="also fit on the first half of every recording and score on the second halves, and back")
    p.add_argument("--layout", default="dfki", help="CSV layout name (pendubot_gym.sysid.recordings.LAYOUTS)")
    p.add_argument("--prior", default="dfki_c1_hw",
                   help="the rig's geometry, g, gear ratios, shoulder rotor and masses: a preset ("
                        + ", ".join(sorted(PRESETS)) + "), a model file or a RealAIGym model_parameters.yml")
    p.add_argument("--torque", choices=["commanded", "measured", "both"], default="both",
                   help="recorded torque used as the input")
    p.add_argument("--compare", nargs="*", default=[],
                   help="models to compare: model files, RealAIGym model_parameters.yml, or preset:NAME")
    p.add_argument("--baseline", default="dfki_c1",
                   help="frictionless preset compared as the rigid body only ('' for none)")
    cli.add_out(p, "results/sysid")
    p.add_argument("--name", default="identified", help="model name (file identified.yaml)")
    p.add_argument("--cutoff", type=cli.positive_float, default=20.0,
                   help="filter cutoff of the angles before differentiating (Hz)")
    p.add_argument("--parallel-cutoff", type=cli.float_above(0.0, inclusive=True), default=8.0,
                   help="second filter on regressors and torques (Hz; 0 for none)")
    p.add_argument("--bootstrap", type=cli.nonnegative_int, default=200,
                   help="block-bootstrap resamples for the uncertainty")
    p.add_argument("--no-refine", action="store_true", help="skip the simulation-error refinement")
    p.add_argument("--refine-horizon", type=cli.positive_float, default=0.5, help="window length of the refinement (s)")
    p.add_argument("--refine-warmup", type=cli.positive_float, nargs="*", default=[0.1, 0.25], metavar="S",
                   help="horizons (s) below --refine-horizon refined first, each fit starting the next "
                        "(none: just --refine-horizon)")
    p.add_argument("--refine-state-cutoff", type=cli.float_above(0.0, inclusive=True), default=8.0,
                   help="filter cutoff (Hz) of the refinement windows' start states, as the scoring's (0: --cutoff)")
    p.add_argument("--max-nfev", type=cli.positive_int, default=20, help="refinement's evaluations at most")
    p.add_argument("--eval-stride", type=cli.positive_float, default=0.1, help="seconds between scored windows")
    p.add_argument("--horizons", type=cli.positive_float, nargs="+", default=[0.1, 0.25, 0.5, 1.0],
                   help="horizons of the rollout error (s); windows are as long as the largest")
    p.add_argument("--fix", nargs="*", default=[], metavar="NAME",
                   help="base parameters taken from the prior instead of fitted (M11 M12 dM22 m2lc2 th4)")
    cli.add_seed(p, help="bootstrap seed")
    p.add_argument("--benchmark", action="store_true", help="time the replay of 1,000 windows of 0.5 s and exit")
    return p


def parse(argv: list[str]) -> argparse.Namespace:
    """The arguments, checked before the fits (none for ``--benchmark``): recordings given and
    found (``train_files``, ``test_files``: the CSV files, those of ``--test`` left out of the
    fit), the layout known, the YAML of ``--prior`` and ``--compare`` files readable, ``--out``
    writable (made later, after every check)."""
    args = build_parser().parse_args(argv)
    if args.benchmark:
        return args
    if not args.data:
        raise cli.UsageError("give recordings (CSV files or folders), or --benchmark")
    with cli.user_errors(ValueError):
        data = find_recordings(args.data)
        args.test_files = find_recordings(args.test) if args.test else []
        resolve_layout(args.layout)
    test_set = {p.resolve() for p in args.test_files}
    args.train_files = [p for p in data if p.resolve() not in test_set]
    if not args.train_files:
        raise cli.UsageError("no recording left to fit on after --test")
    if args.splits and len(args.train_files) < 2:
        raise cli.UsageError(f"--splits holds out each recording in turn: it needs at least two to fit on, "
                             f"got {len(args.train_files)}")
    for flag, values in (("--prior", [args.prior]), ("--compare", args.compare)):
        for value in values:  # a file's YAML read now (presets and shipped names are checked with the models)
            if value and Path(value).is_file():
                with cli.user_errors(ValueError, prefix=f"{flag}: "):
                    read_yaml(value, "model file")
    cli.probe_output_dir(args.out)
    return args
