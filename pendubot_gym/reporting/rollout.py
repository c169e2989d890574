"""The picture of one traced episode (``pendubot rollout``): a strip of rendered frames above the
angles and the torque over time."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pendubot_gym.dynamics.angles import wrap
from pendubot_gym.reporting.figures import pyplot, save
from pendubot_gym.rollout.episode import EpisodeTrace

__all__ = ["save_rollout_figure"]


def save_rollout_figure(trace: EpisodeTrace, title: str, out: str | Path, dpi: int = 90) -> Path:
    """Write the picture of ``trace`` (PNG) to ``out`` (its folder is created); needs matplotlib."""
    plt = pyplot()

    frames = trace.frames
    fig = plt.figure(figsize=(2 * max(1, len(frames)), 6.5))
    grid = fig.add_gridspec(2, max(1, len(frames)), height_ratios=[1.0, 1.1])
    for i, (frame, k) in enumerate(zip(frames, trace.frame_steps, strict=True)):
        ax = fig.add_subplot(grid[0, i])
        ax.imshow(frame)
        ax.set_title(f"t = {trace.times[k]:.2f} s", fontsize=9)
        ax.axis("off")
    ax = fig.add_subplot(grid[1, :])
    wrapped = wrap(trace.states[:, :2])
    ax.plot(trace.times, wrapped[:, 0], label="qa (rad, from horizontal, wrapped)")
    ax.plot(trace.times, wrapped[:, 1], label="qu (rad, relative, wrapped)")
    ax.plot(trace.times, trace.torques, label="torque (N m)", alpha=0.7)
    ax.axhline(np.pi / 2, color="grey", lw=0.8, ls="--", label="qa upright")
    ax.set_xlabel("time (s)")
    ax.legend(loc="upper left", fontsize=8, ncols=4)
    ax.set_title(title, fontsize=10)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    return save(fig, out, dpi=dpi, tight=True)
