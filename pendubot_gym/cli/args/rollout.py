"""A short rollout of a pendubot env: prints what happened and saves a picture of it.

  pendubot rollout --env pendubot_gym/PendubotSwingUpRandomized-v0 --policy reference --out rollout.png

--policy is anything pendubot_gym.policies.spec.load_policy takes: reference (the paper's controller, the
default), reference:lqr, a model folder such as models/ppo_PendubotSwingUp-v0, or hybrid:<folder>.
The picture holds a strip of rendered frames above the angles and torque over time (needs the
render extra: matplotlib and pygame).
"""

from __future__ import annotations

import argparse
import os

from pendubot_gym.cli import common as cli

__all__ = ["PICTURE_SUFFIXES", "build_parser", "parse"]

#: The picture formats of ``--out`` (matplotlib writes each; checked before the episode runs).
PICTURE_SUFFIXES = (".png", ".pdf", ".svg", ".jpg")


def build_parser() -> argparse.ArgumentParser:
    parser = cli.ArgumentParser(prog="pendubot rollout", description=__doc__)
    parser.add_argument("--env", type=cli.env_id, default="pendubot_gym/PendubotSwingUpRandomized-v0",
                        help="registered env id")
    parser.add_argument("--policy", default="reference",
                        help="reference, reference:lqr, a model folder or hybrid:<folder>")
    parser.add_argument("--seconds", type=cli.positive_float, default=5.0, help="length of the rollout (s)")
    cli.add_seed(parser, help="seed of the episode")
    parser.add_argument("--frames", type=cli.positive_int, default=8, help="frames in the picture's strip")
    cli.add_out(parser, "rollout.png", help=f"the picture: {', '.join(PICTURE_SUFFIXES)}")
    cli.add_models(parser)
    return parser


def parse(argv: list[str]) -> argparse.Namespace:
    """The arguments, checked before the episode: the policy's folder found, the render extra
    installed, the picture writable."""
    args = build_parser().parse_args(argv)
    cli.use_models(args)
    cli.check_policy(args.policy, prefix=f"--policy {args.policy!r}: ")
    os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
    cli.available("pygame", "to render the frames")
    cli.available("matplotlib", "for the picture")
    cli.output_file(args.out, "--out", PICTURE_SUFFIXES)
    return args
