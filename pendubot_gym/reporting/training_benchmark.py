"""The report of ``pendubot benchmark training`` (:mod:`pendubot_gym.training.time_to_success`):
``report.md``, ``results.json``, ``runs.csv`` and one figure per env of success against training
wall time (``success_<EnvName>.png``).

The figure draws each seed's checkpoints as a thin step line and, per recipe, the median over the
seeds with the band from the worst to the best seed, on a common grid of training seconds; a seed
that stopped (at the target, the budget or its steps) holds its last success rate from then on.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from pendubot_gym.reporting import figures
from pendubot_gym.reporting.tables import format_value, markdown_table, write_csv
from pendubot_gym.training.time_to_success import PROFILE_PARTS, SeedRun, summarise

__all__ = ["write_report", "success_curve", "plot_env", "summary_rows", "seed_rows", "profile_rows"]

_PART_NAMES = {"env_step": "env stepping", "inference": "policy inference", "gradient": "gradient updates",
               "evaluation": "evaluation", "overhead": "overhead"}


def success_curve(run: SeedRun, grid: np.ndarray) -> np.ndarray:
    """The seed's success rate (0..1) at each training second of ``grid`` (s): its latest checkpoint's
    rate (0 before the first), held after the last."""
    times = np.array([c.train_s for c in run.checkpoints])
    rates = np.array([c.success for c in run.checkpoints])
    if times.size == 0:
        return np.zeros_like(grid)
    idx = np.searchsorted(times, grid, side="right") - 1
    return np.where(idx >= 0, rates[np.clip(idx, 0, None)], 0.0)


def _groups(runs: Sequence[SeedRun], env: str) -> dict[str, list[SeedRun]]:
    out: dict[str, list[SeedRun]] = {}
    for r in runs:
        if r.env == env:
            out.setdefault(r.recipe, []).append(r)
    return out


def plot_env(runs: Sequence[SeedRun], env: str, path: str | Path, target: float) -> Path:
    """The figure of ``env``: success (%) against training wall time (s), per recipe the seeds'
    step lines, their median and the worst-to-best band, the target as a dashed line."""
    plt = figures.pyplot()
    groups = _groups(runs, env)
    end = max((c.train_s for r in runs if r.env == env for c in r.checkpoints), default=1.0)
    grid = np.linspace(0.0, max(end, 1e-3), 400)
    fig, ax = plt.subplots(figsize=(7.5, 4.6))
    for k, (name, group) in enumerate(groups.items()):
        color = f"C{k}"
        curves = np.stack([success_curve(r, grid) for r in group]) * 100
        for r in group:
            t = [0.0] + [c.train_s for c in r.checkpoints]
            s = [0.0] + [100 * c.success for c in r.checkpoints]
            ax.step(t, s, where="post", color=color, lw=0.6, alpha=0.45)
        ax.fill_between(grid, curves.min(0), curves.max(0), color=color, alpha=0.15, step="post")
        ax.step(grid, np.median(curves, 0), where="post", color=color, lw=2.0,
                label=f"{name}: median of {len(group)} seed{'s' if len(group) > 1 else ''} (band: worst to best)")
    ax.axhline(100 * target, color="k", ls="--", lw=0.8)
    ax.set_xlabel("training wall time (s, evaluations excluded)")
    ax.set_ylabel("success on the evaluation set (%)")
    ax.set_ylim(-2, 102)
    ax.set_xlim(0, grid[-1])
    ax.set_title(env.split("/")[-1])
    # below the axes: the curves jump from 0 to 100 % anywhere in the panel
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16), fontsize=8, ncol=2, frameon=False)
    ax.grid(alpha=0.3)
    return figures.save(fig, path, tight=True)


def summary_rows(runs: Sequence[SeedRun], envs: Sequence[str]) -> list[dict[str, Any]]:
    """One row per env and recipe: :func:`pendubot_gym.training.time_to_success.summarise` of its seeds."""
    rows = []
    for env in envs:
        for name, group in _groups(runs, env).items():
            s = summarise(group)
            rows.append({"env": env.split("/")[-1], "recipe": name, "seeds": len(group),
                         "reached": f"{s['reached']}/{len(group)}", "median_s": s["median_s"], "worst_s": s["worst_s"],
                         "median_cpu_s": s["median_cpu_s"],
                         "never": ", ".join(map(str, s["never"])) or "none", "median_steps": s["median_steps"],
                         "steps_per_s": None if s["steps_per_s"] is None else int(round(s["steps_per_s"])),
                         "eval_s": sum(r.profile.evaluation for r in group),
                         "load": f"{s['load'][0]:.1f}–{s['load'][1]:.1f}"})
    return rows


def seed_rows(runs: Sequence[SeedRun]) -> list[dict[str, Any]]:
    """One row per training: time and steps to the target, last success, training clock, steps, rate, load."""
    return [{"env": r.env.split("/")[-1], "recipe": r.recipe, "seed": r.seed, "reached_s": r.reached_s,
             "reached_cpu_s": r.reached_cpu_s, "reached_steps": r.reached_steps,
             "last_success": r.checkpoints[-1].success if r.checkpoints else None,
             "checkpoints": len(r.checkpoints), "train_s": r.train_s, "steps": r.steps,
             "steps_per_s": int(round(r.steps_per_s)),
             "eval_s": r.profile.evaluation, "load_start": round(r.load[0], 2), "load_end": round(r.load[1], 2)}
            for r in runs]


def profile_rows(runs: Sequence[SeedRun], envs: Sequence[str]) -> list[dict[str, Any]]:
    """One row per env and recipe: each part's share (%) of the trainings' wall time summed over
    the seeds (evaluation included), and that wall time (s)."""
    rows = []
    for env in envs:
        for name, group in _groups(runs, env).items():
            totals = {p: sum(getattr(r.profile, p) for r in group) for p in PROFILE_PARTS}
            wall = sum(totals.values()) or 1.0
            row: dict[str, Any] = {"env": env.split("/")[-1], "recipe": name}
            row |= {_PART_NAMES[p]: 100 * totals[p] / wall for p in PROFILE_PARTS}
            row["env share of training (%)"] = 100 * totals["env_step"] / max(wall - totals["evaluation"], 1e-9)
            row["wall_s"] = wall
            rows.append(row)
    return rows


def _fmt(v: Any) -> str:
    return format_value(v, digits=3)


def write_report(out: str | Path, runs: Sequence[SeedRun], envs: Sequence[str], settings: Mapping[str, Any],
                 load: Mapping[str, Any], command: str | None = None) -> Path:
    """Write the report's files into ``out`` (created); ``settings``: the benchmark's options as
    recorded; ``load``: the load average at the start and end of the run. Returns ``report.md``'s path."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    target = float(settings["target"])
    result = {"command": command, "settings": dict(settings), "load_average": dict(load), "cores": os.cpu_count(),
              "summary": summary_rows(runs, envs), "runs": [r.to_dict() for r in runs]}
    (out / "results.json").write_text(json.dumps(result, indent=2) + "\n")
    write_csv(out / "runs.csv", seed_rows(runs))
    lines = ["# Time to a working policy", ""]
    if command:
        lines += [f"`{command}`", ""]
    lines += [f"Each training is evaluated every {settings['interval']:g} s of its training wall time on "
              f"{settings['episodes']} seeded episodes of the standard env (seeds {settings['eval_seed']}.."
              f"{settings['eval_seed'] + settings['episodes'] - 1}, the env's success rule); the evaluations' own "
              f"time is left out of the training clock and given apart. Target: {100 * target:g} % success; "
              f"budget {settings['budget']:g} s of training time.",
              "",
              f"Load average (1 min) at the start {load['start']:.2f}, at the end {load['end']:.2f}, on "
              f"{os.cpu_count()} cores: on a busy machine every time here is longer than on an idle one; the "
              "env-steps to the target are not.", "",
              "## Time to the target", "",
              markdown_table(summary_rows(runs, envs),
                             ["env", "recipe", "seeds", "reached", ("median_s", "median s"), ("worst_s", "worst s"),
                              ("median_cpu_s", "median CPU s"),
                              ("never", "never reached"), ("median_steps", "median env-steps"),
                              ("steps_per_s", "env-steps/s"), ("eval_s", "evaluation s (apart)"), "load"], fmt=_fmt),
              "",
              "Median and worst over the seeds; a seed that never got there counts as the slowest (no median "
              "when half or more never did, no worst when any never did). CPU s: the training process's CPU time "
              "to the target (evaluations excluded); with one thread it is about what the training clock would "
              "read on an idle machine (a little more: a busy machine's caches are shared).", ""]
    for env in envs:
        name = env.split("/")[-1]
        if any(r.env == env for r in runs):
            plot_env(runs, env, out / f"success_{name}.png", target)
            lines += [f"![success against training time on {name}](success_{name}.png)", ""]
    lines += ["## Per seed", "",
              markdown_table(seed_rows(runs), ["env", "recipe", "seed", ("reached_s", "to target s"),
                                               ("reached_cpu_s", "to target CPU s"),
                                               ("reached_steps", "to target env-steps"),
                                               ("last_success", "last success"), "checkpoints",
                                               ("train_s", "training s"), "steps",
                                               ("steps_per_s", "env-steps/s"), ("eval_s", "evaluation s"),
                                               ("load_start", "load start"), ("load_end", "load end")], fmt=_fmt),
              "", "## Where the time goes", "",
              "Shares (%) of the trainings' wall time summed over the seeds, evaluations included: env stepping "
              "(the vectorised env's `step_wait` and `reset`, timed by a wrapper below the normalisation), policy "
              "inference (the rest of the rollout collection: the policy's forward pass, the buffer, the "
              "normalisation), gradient updates (from the end of a rollout to the start of the next: the "
              "algorithm's `train()` and its logging), evaluation, overhead (the rest of the training clock).", "",
              markdown_table(profile_rows(runs, envs), fmt=lambda v: format_value(v, 1, "f")), ""]
    path = out / "report.md"
    path.write_text("\n".join(lines))
    return path
