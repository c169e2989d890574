r"""Evaluate a policy over N seeded episodes of any id: success rate, return, swing-up time.

  python scripts/evaluate.py models/ppo_PendubotBalanceRandomized-v0 \
      --env pendubot_gym/PendubotBalanceRandomized-v0 --episodes 100 --json out.json
  python scripts/evaluate.py reference --env pendubot_gym/PendubotSwingUpRandomized-v0
  python scripts/evaluate.py hybrid:models/ppo_PendubotSwingUp-v0 --env pendubot_gym/PendubotSwingUpRandomized-v0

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
import sys
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import pendubot_gym  # noqa: E402,F401  (registers the ids)
from pendubot_gym.cli import common as cli  # noqa: E402
from pendubot_gym.rollout.loop import run_lockstep, success_and_time  # noqa: E402


def _load(spec: Any, env_id: str, env_kwargs: dict[str, Any]):
    from pendubot_gym.policies.spec import load_policy

    if not isinstance(spec, str):
        return spec
    env = gym.make(env_id, **env_kwargs)
    try:
        return load_policy(spec, env)
    finally:
        env.close()


def run_episodes(policy, env_id: str, seeds: list[int], env_kwargs: dict[str, Any] | None = None):
    """Lockstep rollouts (:func:`pendubot_gym.rollout.loop.run_lockstep`): ``(Rollout, returns (B,))``."""
    rollout = run_lockstep(env_id, policy, seeds, env_kwargs=env_kwargs, record=("returns",))
    return rollout, rollout.returns


def evaluate(spec: Any, env_id: str, episodes: int = 100, seed: int = 0, env_kwargs: dict[str, Any] | None = None,
             hold: float = 2.0, video: str | None = None, video_episodes: int = 1,
             name: str | None = None) -> dict[str, Any]:
    """The report (a JSON-able dict) of ``spec`` (a policy spec or object; ``name`` for the
    report, default the spec) over ``episodes`` seeded episodes of ``env_id``."""
    env_kwargs = dict(env_kwargs or {})
    policy = _load(spec, env_id, env_kwargs)
    seeds = [seed + i for i in range(episodes)]
    rollout, returns = run_episodes(policy, env_id, seeds, env_kwargs)
    success, t_up = success_and_time(rollout, hold=hold)
    ok = t_up[success]
    report = {
        "policy": name or (spec if isinstance(spec, str) else type(spec).__name__),
        "env_id": env_id,
        "env_kwargs": env_kwargs,
        "episodes": episodes,
        "seeds": [seeds[0], seeds[-1]],
        "hold_s": hold,
        "success_rate": float(success.mean()),
        "successes": int(success.sum()),
        "mean_return": float(returns.mean()),
        "std_return": float(returns.std()),
        "median_swing_up_time_s": float(np.median(ok)) if ok.size else None,
        "mean_swing_up_time_s": float(np.mean(ok)) if ok.size else None,
        "diverged": int(rollout.diverged.sum()),
        "mean_length": float(rollout.length.mean()),
        "failed_seeds": [s for s, good in zip(seeds, success, strict=True) if not good][:20],
    }
    if video:
        report["video"] = record_video(policy, env_id, seeds[:video_episodes], env_kwargs, video)
    return report


def record_video(policy, env_id: str, seeds: list[int], env_kwargs: dict[str, Any], folder: str) -> str:
    """Render ``seeds``' episodes to mp4 files in ``folder`` (needs moviepy and pygame)."""
    from gymnasium.wrappers import RecordVideo

    env = RecordVideo(gym.make(env_id, render_mode="rgb_array", **env_kwargs), folder,
                      episode_trigger=lambda _: True, name_prefix=env_id.split("/")[-1], disable_logger=True)
    try:
        for s in seeds:
            obs, _ = env.reset(seed=s)
            policy.reset()
            state, start, done = None, np.ones(1, dtype=bool), False
            while not done:
                action, state = policy.predict(obs[None], state=state, episode_start=start, deterministic=True)
                start = np.zeros(1, dtype=bool)
                obs, _, terminated, truncated, _ = env.step(np.asarray(action, dtype=np.float32).reshape(1))
                done = terminated or truncated
    finally:
        env.close()
    return folder


def build_parser() -> argparse.ArgumentParser:
    p = cli.ArgumentParser(prog="evaluate.py", description=__doc__)
    p.add_argument("policy", help="model folder, reference[@design], reference:lqr[@design], "
                                  "reference:extended[@design], hybrid:<model folder> or "
                                  "extended-hybrid:<model folder>")
    p.add_argument("--env", type=cli.env_id, default=None, help="env id (default: the model's record.json env_id)")
    p.add_argument("--env-kwargs", type=cli.yaml_mapping, default=None,
                   help="YAML/JSON mapping passed to gym.make (default: none)")
    p.add_argument("--episodes", type=cli.positive_int, default=100, help="seeded episodes")
    p.add_argument("--seed", type=cli.nonnegative_int, default=0, help="episode i uses seed + i")
    p.add_argument("--hold", type=cli.float_above(0.0, inclusive=True), default=2.0,
                   help="seconds upright at the end for a success")
    p.add_argument("--video", default=None, help="folder for mp4 files of the first episodes (default: no video)")
    p.add_argument("--video-episodes", type=cli.positive_int, default=1, help="episodes recorded with --video")
    p.add_argument("--json", default=None, help="also write the report to this file (default: print only)")
    return p


def _record_env_id(spec: str) -> str:
    """The env id of a model folder's record.json (the folder of ``spec``, ``hybrid:``/``:best`` stripped)."""
    body = spec[len("hybrid:"):] if spec.startswith("hybrid:") else spec
    if body.endswith(":best"):
        body = body[: -len(":best")]
    folder = Path(body)
    folder = folder.parent if folder.suffix == ".zip" else folder
    record = folder / "record.json"
    if not record.exists():
        raise cli.UsageError(f"--env is required ({record} does not exist to read it from)")
    try:
        return cli.env_id(json.loads(record.read_text())["env_id"])
    except (ValueError, KeyError, TypeError, argparse.ArgumentTypeError) as exc:
        raise cli.UsageError(f"{record}: no usable env_id ({cli.one_line(exc)}); give --env") from exc


def main(argv: list[str] | None = None) -> dict[str, Any]:
    argv = sys.argv[1:] if argv is None else list(argv)
    args = build_parser().parse_args(argv)
    env_id = args.env or _record_env_id(args.policy)
    env_kwargs = args.env_kwargs or {}
    # every check before the episodes: the env kwargs, the policy (loaded once), the outputs
    cli.check_env(env_id, env_kwargs)
    env = gym.make(env_id, **env_kwargs)
    steps = env.spec.max_episode_steps
    dt = float(env.unwrapped.config.control_dt)
    try:
        with cli.user_errors(FileNotFoundError, ValueError, prefix=f"policy {args.policy!r}: "):
            from pendubot_gym.policies.spec import load_policy

            policy = load_policy(args.policy, env)
    finally:
        env.close()
    if steps is not None and args.hold > steps * dt:
        raise cli.UsageError(f"--hold {args.hold:g} s is longer than the {steps * dt:g} s episodes of {env_id}")
    if args.json:
        cli.output_file(args.json, "--json")
    if args.video:
        cli.require("moviepy", "for --video")
        cli.require("pygame", "for --video")
        cli.output_dir(args.video, "--video")
    import torch

    torch.set_num_threads(1)
    report = evaluate(policy, env_id, args.episodes, args.seed, env_kwargs, args.hold, args.video,
                      args.video_episodes, name=args.policy)
    report["command"] = " ".join(["python", "scripts/evaluate.py", *argv])
    text = json.dumps(report, indent=2)
    print(text)
    if args.json:
        Path(args.json).write_text(text + "\n")
    return report


if __name__ == "__main__":
    sys.exit(cli.run(main, prog="evaluate.py"))
