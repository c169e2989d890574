"""``pendubot run-rig``'s work: the policy built for the model's plant, the runs on a real rig's
bus (:func:`pendubot_gym.hardware.session.run_on_bus`) or on the software rig
(:func:`pendubot_gym.hardware.session.run_on_software_rig`), each saved
(:func:`pendubot_gym.hardware.record.save_run`) and scored by RealAIGym's criteria
(:func:`pendubot_gym.benchmarks.realaigym.scoring.score_csv`). Its arguments and their checks:
:mod:`pendubot_gym.cli.args.run_rig`."""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
from typing import Any

import gymnasium as gym
import numpy as np

from pendubot_gym.benchmarks.realaigym.scoring import score_csv
from pendubot_gym.cli import common as cli
from pendubot_gym.dynamics.model_file import load_model
from pendubot_gym.envs.realism import validate_compensation
from pendubot_gym.hardware.clock import RealClock, SteppedClock
from pendubot_gym.hardware.joints import Joint, Joints
from pendubot_gym.hardware.loop import LoopSettings, NotReadyError, timing_stats
from pendubot_gym.hardware.motors import motor_type
from pendubot_gym.hardware.record import run_metadata, save_run
from pendubot_gym.hardware.rig import RigSettings
from pendubot_gym.hardware.safety import Limits
from pendubot_gym.hardware.session import probe_bus, run_on_bus, run_on_software_rig
from pendubot_gym.policies.spec import load_policy

__all__ = ["POLICY_ENV", "run"]

#: The env the policy is built on (its plant replaced by ``--model``): RealAIGym's C.1 setting.
POLICY_ENV = "pendubot_gym/PendubotC1SwingUpFriction-v0"


def _settings(args: argparse.Namespace) -> tuple[Any, LoopSettings, Joints, Any]:
    """The policy, loop settings, motors and software rig's settings (``None`` on a real rig)."""
    with cli.user_errors(ValueError, prefix="--model: "):
        model = load_model(args.model)
    env = gym.make(POLICY_ENV, model=args.model, params=None, friction=None, randomize=None,
                   control_dt=args.dt, torque_limit=args.torque_limit)
    with cli.user_errors(ValueError, FileNotFoundError):
        policy = load_policy(args.policy, env)
    compensation = None
    if args.elbow_compensation:
        compensation = validate_compensation({"bound": args.compensation_bound}, model.friction[1])[0]
    limits = Limits(torque=args.max_torque or args.torque_limit, torque_rate=args.torque_rate,
                    position=args.position_limit, velocity=args.velocity_limit, reply_timeout=args.reply_timeout,
                    missed_replies=args.missed_replies, stale_replies=args.stale_replies,
                    max_overruns=args.max_overruns, damping=args.damping, damp_time=args.damp_time)
    settings = LoopSettings(dt=args.dt, duration=args.duration, torque_limit=args.torque_limit,
                            max_velocity=env.unwrapped.config.max_velocity, limits=limits,
                            compensation=compensation, dry_run=args.dry_run, force=args.force, zero=args.zero)
    kind = motor_type(args.motor_type)
    joints = Joints(Joint(args.shoulder_id, kind, args.shoulder_direction), Joint(args.elbow_id, kind,
                                                                                   args.elbow_direction))
    rig = None
    if args.software_rig is not None:
        with cli.user_errors(ValueError, prefix="--software-rig: "):
            rig = RigSettings(load_model(args.software_rig), joints=joints, latency=args.latency,
                              faults=tuple(args.fault))
    return policy, settings, joints, rig


def run(args: argparse.Namespace, argv: list[str]) -> int:
    """The runs of checked ``args`` (:func:`pendubot_gym.cli.args.run_rig.parse`); 0 when every
    run completed, 1 after a safety stop."""
    if args.software_rig is None:
        with cli.user_errors(ValueError):  # the bus cannot be opened: said before the policy loads
            probe_bus(args.interface, args.channel, args.bitrate)
    policy, settings, joints, rig = _settings(args)
    out = cli.output_dir(args.out)
    command = cli.quoted(cli.command_line("run-rig", argv))
    stops = 0
    for i in range(args.runs):
        clock = SteppedClock() if args.clock == "stepped" else RealClock()
        name = f"run_{i:03d}"
        try:
            if rig is None:
                result = run_on_bus(policy, settings, clock, args.interface, args.channel, args.bitrate, joints, name)
            else:
                rng = np.random.default_rng(args.seed + i)
                qa, qu = rng.uniform(-args.start_noise, args.start_noise, 2)
                start = dataclasses.replace(rig, x0=(-math.pi / 2 + qa, qu, 0.0, 0.0))
                result, _ = run_on_software_rig(policy, settings, start, clock, name)
        except NotReadyError as exc:
            raise cli.UsageError(f"run {i}: {exc}") from None
        extra = {"policy": args.policy, "model": args.model, "command": command, "clock": args.clock,
                 "rig": {"software": args.software_rig, "interface": None if rig else args.interface,
                         "channel": None if rig else args.channel,
                         "faults": [f.__dict__ for f in args.fault], "latency": args.latency if rig else None,
                         "seed": args.seed + i if rig else None, "start_noise": args.start_noise if rig else None}}
        meta = run_metadata(result, settings, joints, extra)
        csv = out / f"{name}.csv"
        if result.recording is not None:
            save_run(result, csv, meta)
            score = score_csv(csv)
            meta["realaigym"] = {k: score[k] for k in ("success", "swingup_time", "score_v2_real_hardware",
                                                       "score_v2_simulation")}
        save_run(result, csv, meta)
        timing = timing_stats(result, settings.dt)
        stops += not result.completed
        line = (f"{name}: {result.reason} after {result.stop_time:.2f} s; latency median "
                f"{timing.get('latency_median_ms', 0):.3f} ms, 99.9 % {timing.get('latency_p999_ms', 0):.3f} ms, "
                f"{timing['missed_deadlines']} missed deadlines, {timing['cpu_ms_per_iteration']:.3f} ms CPU an "
                "iteration")
        if "realaigym" in meta:
            r = meta["realaigym"]
            line += (f"; RealAIGym success {bool(r['success'])}, swing-up {r['swingup_time']:.2f} s, "
                     f"score v2 (real hardware) {r['score_v2_real_hardware']:.3f}")
        print(line, flush=True)
        if result.reason in ("SIGINT", "SIGTERM"):
            print(f"{result.reason}: the remaining runs are cancelled", flush=True)
            break
    done = i + 1
    summary = {"runs": done, "completed": done - stops, "command": command}
    (out / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
    print(f"{done - stops}/{done} runs completed; wrote {out}")
    return 1 if stops else 0
