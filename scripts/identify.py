"""Identify a pendubot from recordings of a real rig: a model file gym.make loads, and a report.

    python scripts/identify.py ../shared/data/dfki_c1_sysid/*.csv --splits \\
        --compare ../shared/data/dfki_c1_sysid/dfki_model_1.0_parameters.yml --out results/sysid
    python scripts/identify.py --benchmark

Fits (``pendubot_gym.sysid.identify``) on the recordings given (minus ``--test`` ones) with the
commanded and the measured torque as the input and writes ``identified.yaml`` (commanded: the
env's action) and ``identified_measured.yaml``; ``--splits`` also holds each recording out in
turn (fit on the others) and scores every model on it; ``report.md`` with figures and
``results.json`` go beside them. ``--benchmark`` times the batched replay of 1,000 windows of
0.5 s (synthetic, jittered, torques on both joints) and exits.
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from pathlib import Path

import numpy as np

from pendubot_gym.dynamics.params import PRESETS


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter)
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
    p.add_argument("--out", default="results/sysid", help="output folder")
    p.add_argument("--name", default="identified", help="model name (file identified.yaml)")
    p.add_argument("--cutoff", type=float, default=20.0, help="filter cutoff of the angles before differentiating (Hz)")
    p.add_argument("--parallel-cutoff", type=float, default=8.0,
                   help="second filter on regressors and torques (Hz; 0 for none)")
    p.add_argument("--bootstrap", type=int, default=200, help="block-bootstrap resamples for the uncertainty")
    p.add_argument("--no-refine", action="store_true", help="skip the simulation-error refinement")
    p.add_argument("--refine-horizon", type=float, default=0.5, help="window length of the refinement (s)")
    p.add_argument("--refine-warmup", type=float, nargs="*", default=[0.1, 0.25], metavar="S",
                   help="horizons (s) below --refine-horizon refined first, each fit starting the next "
                        "(none: just --refine-horizon)")
    p.add_argument("--refine-state-cutoff", type=float, default=8.0,
                   help="filter cutoff (Hz) of the refinement windows' start states, as the scoring's (0: --cutoff)")
    p.add_argument("--max-nfev", type=int, default=20, help="refinement's evaluations at most")
    p.add_argument("--eval-stride", type=float, default=0.1, help="seconds between scored windows")
    p.add_argument("--horizons", type=float, nargs="+", default=[0.1, 0.25, 0.5, 1.0],
                   help="horizons of the rollout error (s); windows are as long as the largest")
    p.add_argument("--fix", nargs="*", default=[], metavar="NAME",
                   help="base parameters taken from the prior instead of fitted (M11 M12 dM22 m2lc2 th4)")
    p.add_argument("--seed", type=int, default=0, help="bootstrap seed")
    p.add_argument("--benchmark", action="store_true", help="time the replay of 1,000 windows of 0.5 s and exit")
    return p


def benchmark(n_windows: int = 1000, duration: float = 0.5, repeats: int = 3) -> dict[str, float]:
    """Best-of-``repeats`` seconds to replay ``n_windows`` windows of ``duration`` s (2 ms samples
    with jitter, torques on both joints, DFKI's C.1 hardware with friction on both joints), with
    and without a 4 ms actuation delay; the first run (compilation) is not timed."""
    from pendubot_gym.dynamics import kernel
    from pendubot_gym.sysid.replay import simulate

    hw = PRESETS["dfki_c1_hw"]
    p = kernel.model_vector(hw.theta, np.array([[0.05, 100, 10, 0.2, 100, 0.002], [0, 0, 0, 0.15, 60, 0.001]]),
                            hw.rotor)
    rng = np.random.default_rng(0)
    k = int(round(duration / 0.002)) + 1
    dt = 0.002 + rng.choice([0.0, 0.0, 0.0, 0.0015], size=(n_windows, k + 3))
    t = np.cumsum(dt, axis=1) + rng.uniform(0, 10, (n_windows, 1))
    times = t[:, 3:]
    tau = np.stack([0.5 * np.sin(6 * t), 0.4 * np.sin(9 * t + 1)], axis=-1)
    x0 = np.column_stack([rng.uniform(-2.5, -0.5, n_windows), rng.uniform(-1, 1, n_windows),
                          rng.uniform(-3, 3, (n_windows, 2))])
    out = {}
    for delay in (0.0, 0.004):
        simulate(p, x0[:8], times[:8], t[:8], tau[:8], delay=delay)
        best = np.inf
        for _ in range(repeats):
            t0 = time.perf_counter()
            sim = simulate(p, x0, times, t, tau, delay=delay)
            best = min(best, time.perf_counter() - t0)
        assert not sim.diverged.any()
        out[f"delay_{delay * 1e3:g}ms"] = best
    return out


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    if args.benchmark:
        res = benchmark()
        for k, v in res.items():
            print(f"replay 1000 windows x 0.5 s ({k.replace('_', ' ')}): {v:.3f} s  (target <= 1 s)")
        return 0
    from pendubot_gym.reporting.sysid import write_study_report
    from pendubot_gym.sysid.identify import Options
    from pendubot_gym.sysid.workflow import Study, find_recordings, load_compare_model, load_prior, run_study

    try:
        if not args.data:
            raise ValueError("give recordings (CSV files or folders), or --benchmark")
        data = find_recordings(args.data)
        test = find_recordings(args.test) if args.test else []
        test_set = {p.resolve() for p in test}
        train = [p for p in data if p.resolve() not in test_set]
        if not train:
            raise ValueError("no recording left to fit on after --test")
        for spec in args.compare:
            load_compare_model(spec)
        prior = args.prior if args.prior in PRESETS else load_prior(args.prior)
        for name, v in (("--cutoff", args.cutoff), ("--refine-horizon", args.refine_horizon),
                        ("--eval-stride", args.eval_stride)):
            if not v > 0:
                raise ValueError(f"{name} must be > 0, got {v}")
        if args.parallel_cutoff < 0 or args.bootstrap < 0 or args.max_nfev < 1:
            raise ValueError("--parallel-cutoff and --bootstrap must be >= 0, --max-nfev >= 1")
        if not all(h > 0 for h in args.refine_warmup):
            raise ValueError(f"--refine-warmup horizons must be > 0 s, got {args.refine_warmup}")
        if args.refine_state_cutoff < 0:
            raise ValueError(f"--refine-state-cutoff must be >= 0 Hz, got {args.refine_state_cutoff}")
        if not all(h > 0 for h in args.horizons):
            raise ValueError(f"--horizons must be > 0 s, got {args.horizons}")
        from pendubot_gym.sysid.identify import BASE_NAMES

        bad = sorted(set(args.fix) - set(BASE_NAMES))
        if bad:
            raise ValueError(f"--fix: unknown base parameter(s) {bad}; known: {list(BASE_NAMES)}")
        from pendubot_gym.sysid.recordings import resolve_layout

        resolve_layout(args.layout)
        options = Options(cutoff=args.cutoff, parallel_cutoff=args.parallel_cutoff or None, bootstrap=args.bootstrap,
                          refine=not args.no_refine, refine_horizon=args.refine_horizon,
                          refine_warmup=tuple(args.refine_warmup),
                          refine_state_cutoff=args.refine_state_cutoff or None,
                          refine_max_nfev=args.max_nfev, seed=args.seed, fixed=tuple(args.fix))
        torques = ("commanded", "measured") if args.torque == "both" else (args.torque,)
        study = Study(train=train, test=test, layout=args.layout, prior=prior, torques=torques,
                      splits=args.splits, halves=args.halves, compare=list(args.compare),
                      baseline=args.baseline or None,
                      options=options, eval_stride=args.eval_stride, horizons=tuple(sorted(args.horizons)),
                      name=args.name,
                      command="python scripts/identify.py " + " ".join(shlex.quote(a) for a in (argv or sys.argv[1:])))
    except ValueError as exc:
        print(f"identify.py: error: {exc}", file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    try:
        outcome = run_study(study, Path(args.out))
        report = write_study_report(Path(args.out), outcome)
        print(f"wrote {report}, results.json and the figures in {args.out}")
    except ValueError as exc:  # bad data found while reading or fitting
        print(f"identify.py: error: {exc}", file=sys.stderr)
        return 2
    print(f"done in {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
