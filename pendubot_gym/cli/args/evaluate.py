r"""Evaluate a policy over N seeded episodes of any id: success rate, return, swing-up time.

  pendubot evaluate models/ppo_PendubotBalanceRandomized-v0 \
      --env pendubot_gym/PendubotBalanceRandomized-v0 --episodes 100 --json out.json
  pendubot evaluate reference --env pendubot_gym/PendubotSwingUpRandomized-v0
  pendubot evaluate hybrid:models/ppo_PendubotSwingUp-v0 --env pendubot_gym/PendubotSwingUpRandomized-v0

The policy is anything pendubot_gym.policies.spec.load_policy takes: a model folder (<folder>:best for
best_model.zip), reference, reference:lqr, reference:extended (each with @<design> for another
plant's gains, e.g. reference:extended@dfki_c1 on a rig from a model file), hybrid:<folder>,
extended-hybrid:<folder>. Episode i is reset with seed
seed + i; all episodes run in lockstep with one batched predict per step.

Success (the reference controller's definition, pendubot_gym.rollout.loop.success_and_time): the episode
runs its full length without diverging and the true state is in the upright region (the env's
info["upright"], the paper's switching region) at the end and at every step of the last --hold
seconds. Swing-up time: the first time of the final uninterrupted upright stretch of a successful
episode; the median is over successful episodes. Return: the env's reward summed over the episode
(with the env kwargs given, e.g. shaped reward weights).

--video FOLDER records the first --video-episodes episodes with RecordVideo (needs the render
extra: moviepy and pygame).
"""

from __future__ import annotations

import argparse
import json

from pendubot_gym.cli import common as cli
from pendubot_gym.policies.grammar import parse_spec
from pendubot_gym.policies.search import record_file

__all__ = ["build_parser", "parse"]


def build_parser() -> argparse.ArgumentParser:
    p = cli.ArgumentParser(prog="pendubot evaluate", description=__doc__)
    p.add_argument("policy", help="model folder, reference[@design], reference:lqr[@design], "
                                  "reference:extended[@design], hybrid:<model folder> or "
                                  "extended-hybrid:<model folder>")
    p.add_argument("--env", type=cli.env_id, default=None, help="env id (default: the model's record.json env_id)")
    p.add_argument("--env-kwargs", type=cli.yaml_mapping, default=None,
                   help="YAML/JSON mapping passed to gym.make (default: none)")
    cli.add_episodes(p)
    cli.add_seed(p)
    p.add_argument("--hold", type=cli.float_above(0.0, inclusive=True), default=2.0,
                   help="seconds upright at the end for a success")
    p.add_argument("--video", default=None, help="folder for mp4 files of the first episodes (default: no video)")
    p.add_argument("--video-episodes", type=cli.positive_int, default=1, help="episodes recorded with --video")
    cli.add_json(p, help="also write the report to this file")
    cli.add_models(p)
    return p


def _record_env_id(spec: str) -> str:
    """The env id in the record.json of the model folder ``spec`` names (found on the search path)."""
    with cli.user_errors(ValueError):
        parsed = parse_spec(spec)
        record = record_file(parsed)
    if parsed.kind == "reference":
        raise cli.UsageError(f"--env is required: a reference policy ({spec}) does not name the env it runs on")
    if record is None:
        raise cli.UsageError(f"--env is required (no record.json of {spec!r} to read it from)")
    try:
        return cli.env_id(json.loads(record.read_text())["env_id"])
    except (ValueError, KeyError, TypeError, argparse.ArgumentTypeError) as exc:
        raise cli.UsageError(f"{record}: no usable env_id ({cli.one_line(exc)}); give --env") from exc


def parse(argv: list[str]) -> argparse.Namespace:
    """The arguments, checked before the episodes: the policy's folder found, the env id (from the
    model's record.json without ``--env``), the outputs, the extras of ``--video``, the env kwargs
    (the env built once); ``env`` and ``env_kwargs`` filled in."""
    args = build_parser().parse_args(argv)
    cli.use_models(args)
    args.env = args.env or _record_env_id(args.policy)
    cli.check_policy(args.policy)
    args.env_kwargs = args.env_kwargs or {}
    if args.json:
        cli.output_file(args.json, "--json")
    if args.video:
        cli.available("moviepy", "for --video")
        cli.available("pygame", "for --video")
        cli.output_dir(args.video, "--video")
    cli.check_env(args.env, args.env_kwargs)
    return args
