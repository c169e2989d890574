"""Optimise a swing-up for RealAIGym's simulation leaderboard v2 and ship it as a controller.

    pendubot realaigym-optimize --out models/realaigym_trajopt_tvlqr

1. iLQR (pendubot_gym.training.trajopt.optimize) from a gentle sine warm start
   (--warm-amplitude N m at --warm-frequency Hz over --warm-duration s) to upright without an
   elbow revolution;
2. the horizon extended to --duration s and iLQR again, asking for the tip up from --up-from s
   (the swing-up time in the score);
3. time-varying LQR along the result (weights --Q, --R) and the top's LQR after it (the same
   weights; a stiffer one, --R-strong, beyond --strong-above rad from upright); the reference
   controller takes over for good where an angle is more than --max-deviation rad off the
   trajectory (controllers.FallbackPolicy);
4. evaluated by the exact simulation benchmark and the robustness benchmark (--seeds) and saved
   to --out: controller.yaml, trajectory.npz, record.json (this command, versions, wall time),
   evaluation.json.

The simulation score does not depend on the feedback weights (the nominal run follows the
trajectory); the robustness score does: the defaults were chosen on robustness seeds 0-3.
The steps are pendubot_gym.training.tracker.
"""

from __future__ import annotations

import argparse

from pendubot_gym.cli import common as cli

__all__ = ["build_parser", "parse"]


def build_parser() -> argparse.ArgumentParser:
    ap = cli.ArgumentParser(prog="pendubot realaigym-optimize", description=__doc__)
    pos = cli.positive_float
    cli.add_out(ap, None, required=True)
    ap.add_argument("--warm-duration", type=pos, default=1.8, help="horizon of the first iLQR stage (s)")
    ap.add_argument("--warm-frequency", type=pos, default=0.6, help="warm start: sine frequency (Hz)")
    ap.add_argument("--warm-amplitude", type=pos, default=1.5, help="warm start: sine amplitude (N m)")
    ap.add_argument("--duration", type=pos, default=2.2, help="final horizon of the swing-up trajectory (s)")
    ap.add_argument("--up-from", type=pos, default=1.3, help="ask for the tip up from this time on (s)")
    ap.add_argument("--iterations", type=cli.positive_int, default=120, help="iLQR iterations per stage")
    ap.add_argument("--terminal-weight", type=pos, default=10.0, help="weight of e^T P e at the horizon")
    ap.add_argument("--Q", type=cli.float_above(0.0, inclusive=True), nargs=4, default=[3.0, 10.0, 0.3, 1.0],
                    help="TVLQR and LQR state weights on (qa - pi/2, qu, dqa, dqu)")
    ap.add_argument("--R", type=pos, default=10.0, help="TVLQR and LQR torque weight")
    ap.add_argument("--R-strong", type=pos, default=1.0, help="torque weight of the stiffer LQR at the top")
    ap.add_argument("--strong-above", type=pos, default=0.2, help="angle error (rad) beyond which it acts")
    ap.add_argument("--max-deviation", type=pos, default=1.0,
                    help="angle error from the trajectory (rad) beyond which the reference takes over")
    ap.add_argument("--seeds", type=cli.nonnegative_int, nargs="*", default=[0, 1, 2, 3],
                    help="robustness benchmark seeds")
    return ap


def parse(argv: list[str]) -> argparse.Namespace:
    """The arguments, checked before the optimisation: the horizons in order."""
    args = build_parser().parse_args(argv)
    if args.duration < args.warm_duration or args.up_from >= args.duration:
        raise cli.UsageError(f"need --warm-duration <= --duration and --up-from < --duration, got "
                             f"{args.warm_duration:g}, {args.duration:g}, {args.up_from:g}")
    return args
