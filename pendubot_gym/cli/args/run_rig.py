"""Run a policy on a pendubot rig in real time: a real rig on a CAN bus, or the software rig.

    pendubot run-rig reference:extended@dfki_c1 --software-rig dfki_c1_identified --out results/rig
    pendubot run-rig reference:extended@dfki_c1 --channel can0 --zero --out results/rig       # a real rig
    pendubot run-rig models/ppo_PendubotC1SwingUpFriction-v0 --software-rig dfki_c1_identified --dry-run

Each run writes run_<i>.csv (the control, DFKI's layout: identify and the RealAIGym scorer read
it), run_<i>_stop.csv (the damping after the stop) and run_<i>.json (policy, settings, limits,
timing, stop) in --out, and prints its stop, timing and RealAIGym score. A safety stop (a limit,
the watchdog, the policy raising, Ctrl-C or SIGTERM) damps then disables the motors and keeps the
recording; the command then exits with 1 (Ctrl-C and SIGTERM also cancel the runs left).
Details: docs/hardware.md.
"""

from __future__ import annotations

import argparse

from pendubot_gym.cli import common as cli
from pendubot_gym.hardware.faults import parse_fault
from pendubot_gym.hardware.motors import MOTOR_TYPES
from pendubot_gym.hardware.safety import Limits

__all__ = ["build_parser", "parse"]

_DEFAULTS = Limits()


def _direction(text: str) -> int:
    if text not in ("1", "-1"):
        raise argparse.ArgumentTypeError(f"must be 1 or -1, got {text!r}")
    return int(text)


def _fault(text: str):
    try:
        return parse_fault(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def build_parser() -> argparse.ArgumentParser:
    p = cli.ArgumentParser(prog="pendubot run-rig", description=__doc__)
    p.add_argument("policy", nargs="?", default="reference:extended@dfki_c1", help="the policy spec")
    rig = p.add_argument_group("the rig")
    rig.add_argument("--software-rig", metavar="MODEL", default=None,
                     help="run on the software rig simulating this model file (a path or a shipped model's name) "
                          "instead of a CAN bus")
    rig.add_argument("--interface", default="socketcan", help="python-can interface of a real rig")
    rig.add_argument("--channel", default="can0", help="CAN channel of a real rig")
    rig.add_argument("--bitrate", type=cli.positive_int, default=1_000_000, help="CAN bit rate (bit/s)")
    rig.add_argument("--shoulder-id", type=cli.int_at_least(1), default=1, help="CAN id of the shoulder motor")
    rig.add_argument("--elbow-id", type=cli.int_at_least(1), default=2, help="CAN id of the elbow motor")
    rig.add_argument("--motor-type", choices=list(MOTOR_TYPES), default="AK80_6_V1p1", help="both motors' type")
    rig.add_argument("--shoulder-direction", type=_direction, default=1,
                     help="1 if the shoulder motor counts counter-clockwise as the paper draws the arm, else -1")
    rig.add_argument("--elbow-direction", type=_direction, default=1, help="the same for the elbow motor")
    rig.add_argument("--zero", action="store_true", help="zero both motors first (the pendubot hanging at rest)")
    run = p.add_argument_group("the run")
    run.add_argument("--model", default="dfki_c1_identified",
                     help="the plant the policy is built for (a model file or a shipped model's name); its elbow "
                          "friction is the compensation's model")
    run.add_argument("--dt", type=cli.positive_float, default=0.002, help="control period (s)")
    run.add_argument("--duration", type=cli.positive_float, default=10.0, help="seconds of control per run")
    run.add_argument("--runs", type=cli.positive_int, default=1, help="runs, one after the other")
    run.add_argument("--torque-limit", type=cli.positive_float, default=6.0,
                     help="the policy's torque per unit of action (N m), as the env's torque_limit")
    run.add_argument("--elbow-compensation", action="store_true",
                     help="the elbow motor cancels the model's elbow friction (as the env's elbow_compensation)")
    run.add_argument("--compensation-bound", type=cli.positive_float, default=0.5,
                     help="largest compensation torque (N m)")
    run.add_argument("--dry-run", action="store_true",
                     help="motors left disabled: read them, compute and record the commands, send none")
    run.add_argument("--force", action="store_true", help="start even when not hanging at rest")
    run.add_argument("--clock", choices=["real", "stepped"], default="real",
                     help="real time, or (software rig only) simulated time that moves only at the loop's waits")
    cli.add_out(p, "results/rig")
    safety = p.add_argument_group("safety")
    safety.add_argument("--max-torque", type=cli.positive_float, default=None,
                        help="shoulder torque clip (N m); default the torque limit")
    safety.add_argument("--torque-rate", type=cli.positive_float, default=_DEFAULTS.torque_rate,
                        help="largest torque change (N m/s)")
    safety.add_argument("--position-limit", type=cli.positive_float, default=_DEFAULTS.position,
                        help="stop past this angle from hanging, either joint (rad)")
    safety.add_argument("--velocity-limit", type=cli.positive_float, default=_DEFAULTS.velocity,
                        help="stop past this speed, either joint (rad/s)")
    safety.add_argument("--reply-timeout", type=cli.positive_float, default=_DEFAULTS.reply_timeout,
                        help="a reply not in within this is missing (s)")
    safety.add_argument("--missed-replies", type=cli.positive_int, default=_DEFAULTS.missed_replies,
                        help="stop after this many consecutive iterations with a reply missing")
    safety.add_argument("--stale-replies", type=cli.positive_int, default=_DEFAULTS.stale_replies,
                        help="stop after this many unchanged measurements while the shoulder torque exceeds "
                             f"{_DEFAULTS.stale_torque:g} N m")
    safety.add_argument("--max-overruns", type=cli.positive_int, default=_DEFAULTS.max_overruns,
                        help="stop after this many consecutive missed deadlines")
    safety.add_argument("--damping", type=cli.float_above(0.0, inclusive=True), default=_DEFAULTS.damping,
                        help="kd of the stop's damping (N m s/rad)")
    safety.add_argument("--damp-time", type=cli.float_above(0.0, inclusive=True), default=_DEFAULTS.damp_time,
                        help="seconds of damping before the motors are disabled")
    sim = p.add_argument_group("the software rig")
    sim.add_argument("--fault", type=_fault, action="append", default=[], metavar="KIND:MOTOR:START[:DURATION]",
                     help="a fault of the software rig: drop (no reply), stuck (frozen encoder), slow (late "
                          "replies); MOTOR shoulder or elbow; seconds from the start of control (repeatable)")
    sim.add_argument("--start-noise", type=cli.float_above(0.0, inclusive=True), default=0.05,
                     help="the software rig starts at rest with each angle off hanging by up to this (rad, uniform)")
    cli.add_seed(sim, help="seed of the software rig's first start state (run i uses seed + i)")
    sim.add_argument("--latency", type=cli.float_above(0.0, inclusive=True), default=1e-4,
                     help="the software rig's reply latency (s)")
    return p


def parse(argv: list[str]) -> argparse.Namespace:
    """The arguments, checked before the policy and the rig load: the python-can extra installed,
    the motors' ids distinct, the software rig's options only with it, ``--out`` writable."""
    args = build_parser().parse_args(argv)
    cli.available("can", "a rig's bus")
    for flag, value in (("--shoulder-id", args.shoulder_id), ("--elbow-id", args.elbow_id)):
        if value > 127:
            raise cli.UsageError(f"{flag} must be a CAN motor id in 1..127, got {value}")
    if args.shoulder_id == args.elbow_id:
        raise cli.UsageError(f"--shoulder-id and --elbow-id are both {args.shoulder_id}")
    if args.software_rig is None and (args.fault or args.clock == "stepped"):
        raise cli.UsageError("--fault and --clock stepped need --software-rig")
    motor = MOTOR_TYPES[args.motor_type]
    # beyond its range a motor's reply saturates: a limit there would never be seen passed
    if args.velocity_limit >= motor.velocity[1]:
        raise cli.UsageError(f"--velocity-limit {args.velocity_limit:g} must be below the {motor.name}'s "
                             f"velocity range ({motor.velocity[1]:g} rad/s)")
    if args.position_limit >= motor.position[1]:
        raise cli.UsageError(f"--position-limit {args.position_limit:g} must be below the {motor.name}'s "
                             f"position range ({motor.position[1]:g} rad)")
    if args.max_torque is not None and args.max_torque > args.torque_limit:
        raise cli.UsageError(f"--max-torque {args.max_torque:g} exceeds --torque-limit {args.torque_limit:g}")
    cli.check_policy(args.policy)
    cli.probe_output_dir(args.out)
    return args
